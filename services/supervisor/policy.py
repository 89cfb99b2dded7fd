"""The supervisor's pure core: each child's state, when to restart it, and the status table.

A child that dies is restarted at once the first time; if it keeps dying soon after each start, the delay
doubles (``base_delay_s``, 2×, ... up to ``max_delay_s``), so a broken service does not spin a core. A child
that stayed up ``stable_after_s`` counts as healthy again. Times are ``time.monotonic()`` seconds, passed in.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class ChildState(Enum):
    """Where a child is in its life."""

    STARTING = "starting"  # process running, liveliness token not seen yet
    READY = "ready"  # token present
    BACKOFF = "backoff"  # exited; waiting for its restart time
    STOPPED = "stopped"  # stopped by the supervisor


@dataclass(frozen=True)
class RestartPolicy:
    """Restart delays: 0 for the first quick failure, then base × 2^(n-2), capped."""

    base_delay_s: float = 0.5
    max_delay_s: float = 10.0
    stable_after_s: float = 10.0

    def delay_s(self, quick_failures: int) -> float:
        """Delay before restarting a child that has failed ``quick_failures`` times in a row (≥ 1)."""
        if quick_failures <= 1:
            return 0.0
        return float(min(self.max_delay_s, self.base_delay_s * 2 ** (quick_failures - 2)))


@dataclass
class ChildStatus:
    """The supervisor's record of one child."""

    name: str
    pid: int | None = None
    state: ChildState = ChildState.STARTING
    restarts: int = 0
    started_at_s: float = 0.0
    quick_failures: int = 0
    restart_at_s: float = 0.0
    last_exit_code: int | None = None

    def started(self, pid: int, now_s: float) -> None:
        """A (re)started process ``pid``."""
        if self.pid is not None:
            self.restarts += 1
        self.pid, self.state, self.started_at_s = pid, ChildState.STARTING, now_s

    def exited(self, exit_code: int, now_s: float, policy: RestartPolicy) -> float:
        """The process ended with ``exit_code``; schedules the restart and returns its delay (s)."""
        quick = now_s - self.started_at_s < policy.stable_after_s
        self.quick_failures = self.quick_failures + 1 if quick else 1
        delay = policy.delay_s(self.quick_failures)
        self.state, self.last_exit_code, self.restart_at_s = ChildState.BACKOFF, exit_code, now_s + delay
        return delay

    def restart_due(self, now_s: float) -> bool:
        """True when the child is waiting to restart and its time has come."""
        return self.state is ChildState.BACKOFF and now_s >= self.restart_at_s

    def token(self, alive: bool) -> None:
        """The child's liveliness token appeared (``alive``) or went away."""
        if alive and self.state is ChildState.STARTING:
            self.state = ChildState.READY
        elif not alive and self.state is ChildState.READY:
            self.state = ChildState.STARTING


HEADER = ("service", "pid", "state", "restarts", "last exit")


def status_table(children: list[ChildStatus]) -> str:
    """A fixed-width table of ``children``: service, pid, state, restarts, last exit code."""
    rows = [HEADER] + [
        (
            c.name,
            "-" if c.pid is None else str(c.pid),
            c.state.value,
            str(c.restarts),
            "-" if c.last_exit_code is None else str(c.last_exit_code),
        )
        for c in children
    ]
    widths = [max(len(row[i]) for row in rows) for i in range(len(HEADER))]
    return "\n".join("  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in rows)
