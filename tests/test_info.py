"""`mulebot info`: which clock a recording's times are on, and printing commands read through a pipe that closed."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mulebot.cli import SIGPIPE_EXIT
from mulebot.schemas.state import SimClock
from mulebot.services.recorder.info import SIM, WALL, as_json, as_text, describe
from mulebot.services.recorder.provenance import provenance
from mulebot.services.recorder.writer import RecordingWriter
from tests.zenoh_fixtures import REPO, python_env

CLOCK = "mulebot/mule1/clock"
MS = 1_000_000


def _write(path: Path, first_log_ns: int, n: int = 50) -> Path:
    """``n`` clock messages 1 ms apart, logged from ``first_log_ns``, published at their sim stamps."""
    writer = RecordingWriter(path, provenance(["mulebot", "record"], "mule1"), first_log_ns)
    try:
        for i in range(n):
            stamp = i * 4 * MS
            payload = SimClock(stamp_ns=stamp, step=i, real_time_factor=1.0).model_dump_json().encode()
            writer.write(CLOCK, payload, first_log_ns + i * MS, stamp)
    finally:
        writer.close()
    return path


def test_recorder_files_are_labelled_wall_clock(tmp_path: Path) -> None:
    """A file logged at wall-clock times says so, with its start in UTC, and that publish times are sim stamps."""
    start_ns = time.time_ns()
    info = describe(_write(tmp_path / "wall.mcap", start_ns))
    assert info.log_clock == WALL and as_json(info)["log_clock"] == WALL
    text = as_text(info)
    assert "log time:    recorder wall clock" in text
    assert time.strftime("%Y-%m-%d %H:%M", time.gmtime(start_ns // 1_000_000_000)) in text and "UTC" in text
    assert "publish:     the messages' stamp_ns (sim time" in text


def test_in_process_files_are_labelled_sim_time(tmp_path: Path) -> None:
    """A file logged at sim time since the world's reset (as `mulebot deliver --record` writes) says sim time."""
    info = describe(_write(tmp_path / "sim.mcap", 0))
    assert info.log_clock == SIM
    text = as_text(info)
    assert "log time:    sim time" in text and "UTC" not in text


def _closed_pipe_run(*args: str) -> subprocess.CompletedProcess[str]:
    """Run ``mulebot ARGS`` with stdout a pipe whose reader has already gone, as ``| head`` does once satisfied."""
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run(
            [sys.executable, "-m", "mulebot.cli", *args],
            cwd=REPO,
            env=python_env(),
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            timeout=120,
            check=False,
        )
    finally:
        os.close(write_end)


@pytest.mark.parametrize("command", ["info", "schemas", "urdf"])
def test_a_closed_pipe_ends_quietly(tmp_path: Path, command: str) -> None:
    """`mulebot info FILE | head` and the other printing commands end with SIGPIPE's status and no traceback."""
    args = {
        "info": ["info", str(_write(tmp_path / "r.mcap", time.time_ns()))],
        "schemas": ["schemas", str(tmp_path / "schemas")],
        "urdf": ["urdf"],
    }[command]
    result = _closed_pipe_run(*args)
    assert result.returncode == SIGPIPE_EXIT
    assert "Traceback" not in result.stderr and "BrokenPipeError" not in result.stderr
