"""The command watchdog: after ``timeout_ns`` of sim time without a joint command, hold the safe stand.

Pure: the caller passes sim time in. It arms on the first command (before any command the sim holds
the stand anyway), trips once when commands stop, and clears on the next command.
"""

from __future__ import annotations

from typing import Final

from mulebot.errors import ConfigError

COMMAND_TIMEOUT_NS: Final = 250_000_000
"""0.25 s of sim time: a 4 Hz command stream is the slowest that keeps the watchdog quiet."""


class CommandWatchdog:
    """Tracks the sim time of the last joint command; ``holding`` while commands have stopped."""

    def __init__(self, timeout_ns: int = COMMAND_TIMEOUT_NS) -> None:
        if timeout_ns <= 0:
            raise ConfigError(f"watchdog timeout must be positive, got {timeout_ns} ns", timeout_ns=timeout_ns)
        self.timeout_ns = timeout_ns
        self._last_command_ns: int | None = None
        self.holding = False

    def command(self, now_ns: int) -> bool:
        """Record a command at ``now_ns``; True when this ends a hold (commands are followed again)."""
        self._last_command_ns = now_ns
        resumed = self.holding
        self.holding = False
        return resumed

    def check(self, now_ns: int) -> bool:
        """True exactly once per silence: at the first check ``timeout_ns`` or more after the last command."""
        if self.holding or self._last_command_ns is None or now_ns - self._last_command_ns < self.timeout_ns:
            return False
        self.holding = True
        return True

    def reset(self) -> None:
        """Forget every command: disarmed, not holding."""
        self._last_command_ns = None
        self.holding = False
