"""The terminal side of teleop: keys unbuffered and unechoed (cbreak mode), restored on the way out."""

from __future__ import annotations

import os
import select
import termios
import tty
from types import TracebackType
from typing import Any, TextIO

from mulebot.apps.live.keys import parse_keys
from mulebot.errors import ConfigError

CLEAR_LINE = "\r\x1b[K"


class KeyTerminal:
    """A terminal in cbreak mode (keys one by one, no echo; Ctrl-C still raises SIGINT) for a ``with`` block."""

    def __init__(self, keys_in: TextIO, screen: TextIO) -> None:
        if not keys_in.isatty():
            raise ConfigError("mulebot teleop reads keys from a terminal; stdin is not one")
        self.fd = keys_in.fileno()
        self.screen = screen
        self._saved: list[Any] | None = None
        self._pending = b""

    def __enter__(self) -> KeyTerminal:
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd, termios.TCSANOW)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
        self.screen.write("\n")
        self.screen.flush()

    def read_keys(self, timeout_s: float) -> list[str]:
        """The keys that arrive within ``timeout_s`` (none when it passes); ``["ctrl-d"]`` at end of input."""
        ready, _, _ = select.select([self.fd], [], [], max(0.0, timeout_s))
        if not ready:
            keys, self._pending = parse_keys(self._pending, final=True)
            return keys
        data = os.read(self.fd, 1024)
        if not data:
            return ["ctrl-d"]
        keys, self._pending = parse_keys(self._pending + data)
        return keys

    def show(self, line: str) -> None:
        """Replace the status line with ``line``."""
        self.screen.write(CLEAR_LINE + line)
        self.screen.flush()
