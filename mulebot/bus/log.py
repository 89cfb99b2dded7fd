"""Structured service logs: one JSON object per line on stderr.

Each line holds ``ts_ns`` (wall clock), ``level``, ``service``, ``robot``, ``msg`` and any extra fields
given as keyword arguments, e.g. ``log.warning("invalid sample", key=k, count=3)``.
"""

from __future__ import annotations

import json
import logging
import sys
import time
import traceback
from typing import Any

_FIELDS = "mulebot_fields"
_TS = "mulebot_ts_ns"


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


class ServiceLogger:
    """A logger whose keyword arguments become JSON fields of the line."""

    def __init__(self, service: str, robot: str, level: str = "info") -> None:
        self._logger = logging.Logger(f"mulebot.{service}", level.upper())  # own instance, not the global tree
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(JsonLineFormatter(service, robot))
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
