"""Wall-clock pacing of the real-time mode and the sim-time/wall-time factor that SimClock reports.

The rate limiter keeps an absolute schedule (start + k·period): each sleep lasts until the next tick, so
the sleeps' own overshoot never accumulates, and it never busy-waits. ``slack_ns`` tells how early the
caller came to the last tick (negative: late). A caller more than one period late re-anchors the schedule
at now instead of bursting to catch up, and ``late_ticks`` counts those ticks.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Final

from mulebot.errors import ConfigError

RTF_WINDOW_NS: Final = 1_000_000_000
"""The real-time factor is measured over the last second of wall time."""


class RateLimiter:
    """Sleep until the next tick of a fixed-period schedule; report how early or late each tick was."""

    def __init__(
        self,
        period_ns: int,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        sleep_s: Callable[[float], None] = time.sleep,
    ) -> None:
        if period_ns <= 0:
            raise ConfigError(f"rate limiter period must be positive, got {period_ns} ns", period_ns=period_ns)
        self.period_ns = period_ns
        self._clock_ns = clock_ns
        self._sleep_s = sleep_s
        self.slack_ns = 0
        self.late_ticks = 0
        self._next_ns = clock_ns() + period_ns

    @property
    def next_tick_ns(self) -> int:
        """The clock time of the next tick: what the next :meth:`sleep` sleeps to, unless it comes late."""
        return self._next_ns

    def reset(self) -> None:
        """Start the schedule again from now (after a pause or a mode switch)."""
        self._next_ns = self._clock_ns() + self.period_ns

    def sleep(self) -> None:
        """Sleep until the next tick; when more than a period late, skip the missed ticks instead."""
        now_ns = self._clock_ns()
        self.slack_ns = self._next_ns - now_ns
        if self.slack_ns > 0:
            self._sleep_s(self.slack_ns * 1e-9)
        elif -self.slack_ns > self.period_ns:
            self.late_ticks += 1
            self._next_ns = now_ns
        self._next_ns += self.period_ns


class RealTimeFactor:
    """Sim time advanced per wall time elapsed, over the last ``window_ns`` of wall time."""

    def __init__(self, window_ns: int = RTF_WINDOW_NS) -> None:
        self.window_ns = window_ns
        self._samples: deque[tuple[int, int]] = deque()

    def clear(self) -> None:
        """Forget the history (after a reset, when sim time jumps back to zero)."""
        self._samples.clear()

    def update(self, wall_ns: int, sim_ns: int) -> float:
        """Add a (wall, sim) sample and return the factor over the window (0 until two samples differ in wall time)."""
        self._samples.append((wall_ns, sim_ns))
        while len(self._samples) > 2 and wall_ns - self._samples[1][0] >= self.window_ns:
            self._samples.popleft()
        wall0_ns, sim0_ns = self._samples[0]
        if wall_ns <= wall0_ns:
            return 0.0
        return max(0.0, (sim_ns - sim0_ns) / (wall_ns - wall0_ns))
