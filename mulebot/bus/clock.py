"""Service time: the sim clock while one is being published, else the wall clock (as ROS's use_sim_time).

Pure: the caller passes the wall time in, so the rule is testable without a bus.
"""

from __future__ import annotations

import threading

CLOCK_STALE_NS = 2_000_000_000
"""After this much wall time without a clock sample, the sim counts as gone and wall time is used again.

Long enough to ride over a paused or busy sim (it publishes at least every step), short enough that a
service whose sim stopped does not stamp with a frozen time for long.
"""


class ServiceClock:
    """Follows the latest ``SimClock.stamp_ns`` seen; falls back to wall time when it goes stale."""

    def __init__(self, stale_ns: int = CLOCK_STALE_NS) -> None:
        self.stale_ns = stale_ns
        self._lock = threading.Lock()
        self._sim_ns: int | None = None
        self._seen_wall_ns = 0

    def observe(self, sim_stamp_ns: int, wall_ns: int) -> None:
        """Record a sim clock sample ``sim_stamp_ns`` received at wall time ``wall_ns``."""
        with self._lock:
            self._sim_ns = sim_stamp_ns
            self._seen_wall_ns = wall_ns

    def following_sim(self, wall_ns: int) -> bool:
        """True while a sim clock sample arrived within ``stale_ns`` of ``wall_ns``."""
        with self._lock:
            return self._sim_ns is not None and wall_ns - self._seen_wall_ns <= self.stale_ns

    def now_ns(self, wall_ns: int) -> int:
        """The latest sim stamp while the sim clock is live, else ``wall_ns``."""
        with self._lock:
            if self._sim_ns is not None and wall_ns - self._seen_wall_ns <= self.stale_ns:
                return self._sim_ns
            return wall_ns
