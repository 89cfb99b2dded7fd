"""Service logs: text on a terminal (a real pseudo-terminal here), JSON lines on a pipe, forced by the environment,
and a live status line that log lines clear instead of running into."""

from __future__ import annotations

import fcntl
import io
import json
import os
import struct
import termios
from collections.abc import Iterator
from contextlib import contextmanager
from typing import TextIO

import pytest

from mulebot.bus.log import CLEAR_LINE, LOG_FORMAT_ENV, ServiceLogger, StatusLine, log_format
from mulebot.cli import main
from mulebot.errors import ConfigError


@contextmanager
def _terminal() -> Iterator[tuple[TextIO, int]]:
    """A pseudo-terminal: the writer's end as a text stream, and the fd the terminal's output is read from."""
    controller, device = os.openpty()
    stream = os.fdopen(device, "w", encoding="utf-8")
    try:
        yield stream, controller
    finally:
        stream.close()
        os.close(controller)


def _read(fd: int) -> str:
    return os.read(fd, 65536).decode()


def test_a_terminal_gets_text_and_a_pipe_json(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without the environment variable, a terminal's log line is readable text, a pipe's one JSON object."""
    monkeypatch.delenv(LOG_FORMAT_ENV, raising=False)
    with _terminal() as (stream, controller):
        log = ServiceLogger("sim", "mule1", stream=stream)
        log.warning("real time: behind the wall clock", behind_ms=12.5, note="two words")
        log.close()
        shown = _read(controller)
    assert shown.startswith(CLEAR_LINE)
    assert 'WARNING sim/mule1: real time: behind the wall clock  behind_ms=12.5 note="two words"' in shown
    pipe = io.StringIO()
    log = ServiceLogger("sim", "mule1", stream=pipe)
    log.warning("real time: behind the wall clock", behind_ms=12.5)
    line = json.loads(pipe.getvalue())
    assert (line["level"], line["service"], line["msg"], line["behind_ms"]) == (
        "warning",
        "sim",
        "real time: behind the wall clock",
        12.5,
    )


def test_the_environment_forces_a_format(monkeypatch: pytest.MonkeyPatch) -> None:
    """MULEBOT_LOG_FORMAT=json gives a terminal JSON, =text gives a pipe text; any other word is refused."""
    with _terminal() as (stream, _):
        monkeypatch.setenv(LOG_FORMAT_ENV, "json")
        assert log_format(stream) == "json"
    monkeypatch.setenv(LOG_FORMAT_ENV, "text")
    pipe = io.StringIO()
    log = ServiceLogger("gait", "mule2", stream=pipe)
    log.info("gait", gait="trot")
    assert pipe.getvalue().rstrip("\n").endswith("INFO    gait/mule2: gait  gait=trot")
    assert not pipe.getvalue().startswith(CLEAR_LINE)  # no terminal, nothing to clear
    monkeypatch.setenv(LOG_FORMAT_ENV, "yaml")
    with pytest.raises(ConfigError, match="MULEBOT_LOG_FORMAT"):
        log_format(pipe)


def test_text_keeps_the_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    """log.exception in text gives the line, then the traceback."""
    monkeypatch.setenv(LOG_FORMAT_ENV, "text")
    pipe = io.StringIO()
    log = ServiceLogger("ik", "mule1", stream=pipe)
    try:
        raise ValueError("bad foot")
    except ValueError:
        log.exception("service failed", error="ValueError")
    first, *rest = pipe.getvalue().splitlines()
    assert first.endswith("ERROR   ik/mule1: service failed  error=ValueError")
    assert rest[0] == "Traceback (most recent call last):" and rest[-1] == "ValueError: bad foot"


def test_a_log_line_clears_the_live_status(monkeypatch: pytest.MonkeyPatch) -> None:
    """On a terminal the status is redrawn in place and a log line starts by erasing it; `end` leaves it shown."""
    monkeypatch.delenv(LOG_FORMAT_ENV, raising=False)
    with _terminal() as (stream, controller):
        status = StatusLine(stream)
        log = ServiceLogger("sim", "mule1", stream=stream)
        status.show("drive trot: t=1.0 s")
        log.warning("late")
        status.show("drive trot: t=2.0 s")
        status.end()
        log.close()
        shown = _read(controller)
    status_1, logged, status_2 = shown.split(CLEAR_LINE)[1:]
    assert status_1 == "drive trot: t=1.0 s" and "WARNING sim/mule1: late" in logged
    assert status_2.rstrip("\r\n") == "drive trot: t=2.0 s" and status_2.endswith("\n")


def test_the_status_is_cut_to_the_terminal_width(monkeypatch: pytest.MonkeyPatch) -> None:
    """A status longer than the terminal is wide is cut short of the last column, so it never wraps."""
    with _terminal() as (stream, controller):
        fcntl.ioctl(stream.fileno(), termios.TIOCSWINSZ, struct.pack("HHHH", 24, 40, 0, 0))
        status = StatusLine(stream)
        status.show("x" * 100)
        shown = _read(controller)
    assert shown == CLEAR_LINE + "x" * 39


def test_off_a_terminal_the_status_is_whole_lines() -> None:
    """Off a terminal each status is a line of its own, at most one a second, and the last one is kept."""
    pipe = io.StringIO()
    status = StatusLine(pipe, file_every_s=3600.0)
    for i in range(5):
        status.show(f"t={i}")
    status.end()
    assert pipe.getvalue().splitlines() == ["t=0", "t=4"]


def test_the_log_format_flag_sets_the_environment(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mulebot --log-format text COMMAND` runs COMMAND with MULEBOT_LOG_FORMAT=text, which every process it
    starts inherits; the flag's value is not taken for the command's name."""
    monkeypatch.setenv(LOG_FORMAT_ENV, "auto")  # so that monkeypatch restores the variable afterwards
    assert main(["--log-format", "text", "urdf"]) == 0
    assert os.environ[LOG_FORMAT_ENV] == "text" and capsys.readouterr().out.startswith("<?xml")
