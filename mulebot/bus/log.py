"""Service logs on stderr: readable text in a terminal, one JSON object per line for pipes and files.

A JSON line holds ``ts_ns`` (wall clock), ``level``, ``service``, ``robot``, ``msg`` and any extra fields
given as keyword arguments, e.g. ``log.warning("invalid sample", key=k, count=3)``. A text line holds the
same: ``08:12:03.120 WARNING sim/mule1: invalid sample key=... count=3`` (UTC time of day).

The format follows where stderr goes (``isatty``): a person reads a terminal, a program reads a pipe or a
file. ``MULEBOT_LOG_FORMAT=text|json`` (or ``mulebot --log-format``, which sets it for the command and every
child it starts) forces one; ``auto``, or unset, picks by the terminal.

In a terminal, a command may keep a live status line on stderr (:class:`StatusLine`, redrawn in place with a
carriage return). Each text log line starts by clearing the terminal's current line, so a log line from any
process writing to the same terminal replaces the half-drawn status instead of running into it, and the
status is redrawn below the log line at its next update.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
import traceback
from typing import Any, Literal, TextIO

from mulebot.errors import ConfigError

_FIELDS = "mulebot_fields"
_TS = "mulebot_ts_ns"

LOG_FORMAT_ENV = "MULEBOT_LOG_FORMAT"
LOG_FORMATS = ("auto", "text", "json")
CLEAR_LINE = "\r\x1b[K"
"""Carriage return, then erase to the end of the line (ANSI): the terminal's current line is blank again."""

LogFormat = Literal["text", "json"]


def log_format(stream: TextIO) -> LogFormat:
    """The format of log lines written to ``stream``: ``$MULEBOT_LOG_FORMAT`` if it names one, else text for a
    terminal and JSON for anything else."""
    chosen = os.environ.get(LOG_FORMAT_ENV, "auto").strip().lower() or "auto"
    if chosen not in LOG_FORMATS:
        raise ConfigError(f"{LOG_FORMAT_ENV}={chosen!r} is not one of {list(LOG_FORMATS)}", value=chosen)
    if chosen == "auto":
        return "text" if _is_terminal(stream) else "json"
    return "text" if chosen == "text" else "json"


def _is_terminal(stream: TextIO) -> bool:
    isatty = getattr(stream, "isatty", None)
    return bool(isatty is not None and isatty())


class JsonLineFormatter(logging.Formatter):
    """Formats a record as one JSON line with the service, robot and the record's extra fields."""

    def __init__(self, service: str, robot: str) -> None:
        super().__init__()
        self.service = service
        self.robot = robot

    def format(self, record: logging.LogRecord) -> str:
        line: dict[str, Any] = {
            "ts_ns": getattr(record, _TS, int(record.created * 1e9)),
            "level": record.levelname.lower(),
            "service": self.service,
            "robot": self.robot,
            "msg": record.getMessage(),
        }
        line.update(getattr(record, _FIELDS, {}))
        if record.exc_info and record.exc_info[0] is not None:
            line["traceback"] = "".join(traceback.format_exception(*record.exc_info))
        return json.dumps(line, default=repr)


class TextLineFormatter(logging.Formatter):
    """Formats a record as one readable line: UTC time, level, service/robot, message, ``key=value`` fields.

    ``clear_line`` (for a terminal) starts the line with :data:`CLEAR_LINE`, over any live status line."""

    def __init__(self, service: str, robot: str, clear_line: bool = False) -> None:
        super().__init__()
        self.service = service
        self.robot = robot
        self.prefix = CLEAR_LINE if clear_line else ""

    def format(self, record: logging.LogRecord) -> str:
        ts_ns: int = getattr(record, _TS, int(record.created * 1e9))
        seconds, ns = divmod(ts_ns, 1_000_000_000)
        clock = f"{time.strftime('%H:%M:%S', time.gmtime(seconds))}.{ns // 1_000_000:03d}"
        fields = " ".join(f"{k}={_text_value(v)}" for k, v in getattr(record, _FIELDS, {}).items())
        line = f"{self.prefix}{clock} {record.levelname:<7} {self.service}/{self.robot}: {record.getMessage()}"
        if fields:
            line += f"  {fields}"
        if record.exc_info and record.exc_info[0] is not None:
            line += "\n" + "".join(traceback.format_exception(*record.exc_info)).rstrip("\n")
        return line


def _text_value(value: Any) -> str:
    """A field's value as text: strings bare unless they hold spaces, everything else as JSON."""
    if isinstance(value, str) and value and " " not in value and "=" not in value:
        return value
    return json.dumps(value, default=repr)


def line_formatter(service: str, robot: str, stream: TextIO) -> logging.Formatter:
    """The formatter for log lines of ``service`` written to ``stream`` (see :func:`log_format`)."""
    if log_format(stream) == "text":
        return TextLineFormatter(service, robot, clear_line=_is_terminal(stream))
    return JsonLineFormatter(service, robot)


class StatusLine:
    """A live status line on ``stream`` (stderr by default).

    In a terminal each :meth:`show` redraws the line in place, cut to the terminal's width (a line that wrapped
    could not be redrawn: the carriage return goes back to its last row only), and :meth:`end` moves past it.
    Anywhere else
    (a pipe, a file) the line is a log: each :meth:`show` writes a whole line, at most one each ``file_every_s``
    seconds (the last text shown is written by :meth:`end` if it was skipped)."""

    def __init__(self, stream: TextIO | None = None, file_every_s: float = 1.0) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.live = _is_terminal(self.stream)
        self.file_every_s = file_every_s
        self._shown = False
        self._pending: str | None = None
        self._last_line_s: float | None = None

    def show(self, text: str) -> None:
        """Show ``text`` as the current status."""
        if self.live:
            columns = self._columns()
            self.stream.write(CLEAR_LINE + (text[: columns - 1] if columns > 1 else text))
            self._shown = True
        else:
            now = time.monotonic()
            if self._last_line_s is not None and now - self._last_line_s < self.file_every_s:
                self._pending = text
                return
            self.stream.write(text + "\n")
            self._last_line_s, self._pending = now, None
        self.stream.flush()

    def _columns(self) -> int:
        """The terminal's width, 0 if it does not say."""
        try:
            return os.get_terminal_size(self.stream.fileno()).columns
        except (OSError, ValueError):
            return 0

    def end(self) -> None:
        """Leave the status as the last line shown (a terminal's cursor moves to the next line)."""
        if self.live and self._shown:
            self.stream.write("\n")
            self._shown = False
        elif self._pending is not None:
            self.stream.write(self._pending + "\n")
            self._pending = None
        self.stream.flush()


class ServiceLogger:
    """A logger whose keyword arguments become fields of the line (JSON fields, or ``key=value`` in text)."""

    def __init__(self, service: str, robot: str, level: str = "info", stream: TextIO | None = None) -> None:
        self._logger = logging.Logger(f"mulebot.{service}", level.upper())  # own instance, not the global tree
        out = sys.stderr if stream is None else stream
        handler = logging.StreamHandler(out)
        handler.setFormatter(line_formatter(service, robot, out))
        self._logger.addHandler(handler)

    def _log(self, level: int, msg: str, fields: dict[str, Any], exc_info: bool = False) -> None:
        self._logger.log(level, msg, extra={_FIELDS: fields, _TS: time.time_ns()}, exc_info=exc_info)

    def debug(self, msg: str, **fields: Any) -> None:
        """Log at debug level."""
        self._log(logging.DEBUG, msg, fields)

    def info(self, msg: str, **fields: Any) -> None:
        """Log at info level."""
        self._log(logging.INFO, msg, fields)

    def warning(self, msg: str, **fields: Any) -> None:
        """Log at warning level."""
        self._log(logging.WARNING, msg, fields)

    def error(self, msg: str, **fields: Any) -> None:
        """Log at error level."""
        self._log(logging.ERROR, msg, fields)

    def exception(self, msg: str, **fields: Any) -> None:
        """Log at error level with the current exception's traceback."""
        self._log(logging.ERROR, msg, fields, exc_info=True)

    def close(self) -> None:
        """Detach the stderr handler."""
        for handler in list(self._logger.handlers):
            self._logger.removeHandler(handler)
            handler.close()
