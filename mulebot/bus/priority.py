"""A service process's CPU priority, from its catalog entry: its niceness, and for the control loop's processes
the real-time scheduling policy (``SCHED_FIFO``) where the system grants it.

Niceness only weighs CPU shares: a control process that a state wakes can still wait behind an observer that
the same state woke on the same core. A real-time policy preempts every normal task at once, as a robot's
control loop runs. Taking it needs ``CAP_SYS_NICE`` (root, or a container given the capability and a real-time
budget) or an ``RLIMIT_RTPRIO`` at least the priority; refused, the process keeps the normal policy and its
niceness, and says so once at start (:class:`Priority`). Threads inherit the policy of the thread that starts
them, so it is taken before the Zenoh session opens, and Zenoh's threads run under it too. A thread that turns
to batch work (the sim's loop, run free or in lock-step) gives it up for itself with :func:`pace_this_thread`.

:data:`REALTIME_PRIORITY_ENV` set to ``0`` turns the real-time policy off (niceness still applies): for a machine
that runs several stacks side by side, whose control loops would otherwise keep its cores from every normal
process (the test suite does so, ``tests/conftest.py``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Final

from mulebot.schemas.catalog import ServiceInfo

REALTIME_PRIORITY_ENV: Final = "MULEBOT_REALTIME_PRIORITY"
"""The environment variable that turns the real-time policy off when ``0``."""

_granted_priority = 0
"""The real-time priority this process was granted at start (0: none), for :func:`pace_this_thread`."""


@dataclass(frozen=True)
class Priority:
    """What a process took at start: its niceness, the real-time priority asked and granted, and why not."""

    niceness: int
    asked: int
    granted: bool
    refused: str = ""

    @property
    def policy(self) -> str:
        """``fifo`` (the real-time policy) or ``normal``."""
        return "fifo" if self.granted else "normal"


def take_priority(info: ServiceInfo) -> Priority:
    """Take ``info``'s niceness, then its real-time priority if it has one and :data:`REALTIME_PRIORITY_ENV` does
    not turn it off; never raises for a refusal."""
    global _granted_priority
    if info.niceness:
        os.nice(info.niceness)
    if not info.realtime_priority or os.environ.get(REALTIME_PRIORITY_ENV) == "0":
        return Priority(info.niceness, 0, False)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(info.realtime_priority))
    except OSError as exc:
        return Priority(info.niceness, info.realtime_priority, False, f"{type(exc).__name__}: {exc.strerror}")
    _granted_priority = info.realtime_priority
    return Priority(info.niceness, info.realtime_priority, True)


def pace_this_thread(real_time: bool) -> None:
    """Run the calling thread under the process's real-time priority (``real_time``) or the normal policy: a
    loop that stops pacing to the wall clock (and runs as fast as it can) must not starve the machine's normal
    tasks. Does nothing in a process that was granted no real-time priority."""
    if not _granted_priority:
        return
    if real_time:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(_granted_priority))
    else:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
