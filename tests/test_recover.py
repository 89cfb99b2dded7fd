"""Crash safety: a SIGKILLed recorder keeps what it flushed, ``mulebot recover`` re-indexes the file, and
SIGTERM finishes it. Real recorder subprocesses on a router in the test process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import zenoh
from mcap.reader import make_reader

from mulebot.bus import query_json
from mulebot.errors import RecordingError
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.schemas.state import SimClock
from mulebot.services.recorder.provenance import provenance
from mulebot.services.recorder.reader import extent, iter_messages
from mulebot.services.recorder.recover import recover
from mulebot.services.recorder.writer import RecordingWriter, WriterPolicy
from tests.zenoh_fixtures import REPO, TokenWatch, poll_until, python_env, service_process

pytestmark = pytest.mark.integration

PERIOD_S = 0.005
STEP_NS = 5_000_000
WAIT_S = 20.0


class SteadyPublisher:
    """Publishes SimClock at 200 Hz on a thread (stamp = index * 5 ms); counts what went out."""

    def __init__(self, session: zenoh.Session, robot: str, count: int | None = None) -> None:
        key = f"mulebot/{robot}/clock"
        self._publisher = session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
        self.sent = 0
        self.count = count
        self.stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        start = time.monotonic()
        i = 0
        while not self.stop.is_set() and (self.count is None or i < self.count):
            self.stop.wait(max(0.0, start + i * PERIOD_S - time.monotonic()))
            payload = SimClock(stamp_ns=i * STEP_NS, step=i, real_time_factor=1.0).model_dump_json()
            self._publisher.put(payload)
            self.sent += 1
            i += 1

    def close(self) -> None:
        self.stop.set()
        self._thread.join()
        self._publisher.undeclare()  # type: ignore[no-untyped-call]


@contextmanager
def steady(session: zenoh.Session, robot: str, count: int | None = None) -> Iterator[SteadyPublisher]:
    publisher = SteadyPublisher(session, robot, count)
    try:
        yield publisher
    finally:
        publisher.close()


def _steps(path: Path) -> list[int]:
    return [SimClock.model_validate_json(m.payload).step for m in iter_messages(path)]


def _wait_until(predicate: Callable[[], bool], timeout_s: float = WAIT_S) -> None:
    if not poll_until(predicate, timeout_s):
        raise TimeoutError("condition not met in time")


def _on_disk(path: Path) -> int:
    """How many messages the (unfinished) file holds in the chunks flushed so far."""
    try:
        return sum(1 for _ in iter_messages(path))
    except RecordingError:  # nothing flushed yet, or a chunk being written
        return 0


def test_sigkill_keeps_every_flushed_message_and_recover_reindexes(
    tmp_path: Path, router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """Kill -9 mid-recording, after two flushes were seen on disk: the file holds an unbroken run of at least
    every message flushed before the kill, and recover keeps them all. (How much a kill may lose, one flush
    interval, is the writer's rule, tested on its own clock in test_recorder_writer.py.)"""
    path = tmp_path / "crash.mcap"
    with (
        steady(zenoh_client, "crash") as publisher,
        service_process("recorder", router, tokens, ["--out", str(path)], robot="crash") as recorder,
    ):
        _wait_until(lambda: _on_disk(path) > 0)
        first_flush = _on_disk(path)
        _wait_until(lambda: _on_disk(path) > first_flush)  # it goes on flushing while it records
        flushed = _on_disk(path)
        os.kill(recorder.pid, signal.SIGKILL)
        recorder.wait(WAIT_S)
        sent = publisher.sent
    steps = _steps(path)
    assert steps == list(range(steps[0], steps[-1] + 1)), "no message missing inside the recording"
    assert len(steps) >= flushed
    print(f"\nSIGKILL: {len(steps)} messages in the file, {flushed} seen flushed before the kill, {sent} sent")
    with path.open("rb") as file, pytest.raises(Exception):  # noqa: B017 - no footer: mcap fails variously
        list(make_reader(file).iter_messages())

    _recovers_every_message(path, tmp_path / "fixed.mcap", len(steps))


def _recovers_every_message(path: Path, out: Path, count: int) -> None:
    """``mulebot recover`` rewrites the cut file into an indexed one holding its ``count`` messages."""
    command = [sys.executable, "-m", "mulebot.cli", "recover", str(path), "--out", str(out)]
    done = subprocess.run(command, cwd=REPO, env=python_env(), capture_output=True, text=True, timeout=60, check=True)
    assert f"kept {count} messages on 1 channels" in done.stdout
    with out.open("rb") as file:
        reader = make_reader(file)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == count
        recovered = [m.data for _, _, m in reader.iter_messages()]
        assert {m.name for m in reader.iter_metadata()} == {"robot_spec", "software", "command_line"}
        assert [a.name for a in reader.iter_attachments()] == ["mulebot.urdf"]
    assert recovered == [m.payload for m in iter_messages(path)]


def test_sigterm_finishes_the_file(
    tmp_path: Path, router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """SIGTERM after 200 messages: exit code 0 and a finished, indexed file holding exactly those 200."""
    path = tmp_path / "term.mcap"
    status = RecorderControlRequest(op="status")
    with service_process("recorder", router, tokens, ["--out", str(path)], robot="term") as rec:
        with steady(zenoh_client, "term", count=200):
            control = "mulebot/term/recorder/control"
            _wait_until(lambda: query_json(zenoh_client, control, status, reply_model=RecorderStatus).messages == 200)
        os.kill(rec.pid, signal.SIGTERM)
        assert rec.wait(WAIT_S) == 0
    assert extent(path).finished
    with path.open("rb") as file:
        summary = make_reader(file).get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == 200


def test_recover_of_a_cut_file_and_its_refusals(tmp_path: Path) -> None:
    """A file cut mid-chunk recovers to an indexed file with every complete message; bad inputs are refused."""
    path = tmp_path / "cut-src.mcap"
    writer = RecordingWriter(path, provenance(["t"], "mule1"), 0, WriterPolicy(flush_interval_ns=10_000_000))
    for i in range(500):
        writer.write(
            "mulebot/mule1/clock",
            SimClock(stamp_ns=i, step=i, real_time_factor=1.0).model_dump_json().encode(),
            i * 10**6,
            i,
        )
    writer.close()
    cut = tmp_path / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    report = recover(cut)
    assert report.target == tmp_path / "cut-recovered.mcap" and not report.finished and report.lost_bytes > 0
    kept = [m.payload for m in iter_messages(cut)]
    assert 0 < report.messages == len(kept) < 500
    with report.target.open("rb") as file:
        assert [m.data for _, _, m in make_reader(file).iter_messages()] == kept
    with pytest.raises(RecordingError, match="exists"):
        recover(cut)
    with pytest.raises(RecordingError, match="other than the source"):
        recover(cut, cut)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(RecordingError, match="no complete record"):
        recover(junk, tmp_path / "junk-out.mcap")
    assert not (tmp_path / "junk-out.mcap").exists()
