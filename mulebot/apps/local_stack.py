"""A stack of service processes started by a one-shot command (``mulebot walk``, ``mulebot deliver``): the
router inside the command's own session, each service a supervised child, ready when every liveliness token is
up; stopped by pid at the end."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import zenoh

from mulebot.bus import ServiceLogger
from mulebot.errors import ServiceError
from mulebot.services.supervisor.catalog import ServiceEntry
from mulebot.services.supervisor.children import Child
from mulebot.services.supervisor.policy import ChildState
from mulebot.services.supervisor.up import Supervisor, child_flags

POLL_S = 0.05


@dataclass(frozen=True)
class Site:
    """Where a stack runs: the router's endpoint (the command's session listens there) and the robot id; its
    services as peers (direct links between them), or with ``peers=False`` as clients of the router, which then
    carries every sample, so each node takes its samples in the order they were caused (a lock-step walk needs
    that)."""

    listen: str
    robot: str
    peers: bool = True


class LocalStack:
    """The services of ``entries`` at ``site``, on the command's session, which is the router."""

    def __init__(self, session: zenoh.Session, entries: Sequence[ServiceEntry], site: Site, log: ServiceLogger) -> None:
        connect = site.listen.replace("0.0.0.0", "127.0.0.1")
        flags = child_flags(connect, site.robot, "warning", site.peers)
        self.supervisor = Supervisor(session, [Child(entry, flags) for entry in entries], site.robot, log)

    def start(self, ready_timeout_s: float) -> None:
        """Start the children and wait for all their liveliness tokens (ServiceError after the timeout)."""
        now = time.monotonic()
        children = self.supervisor.children
        for child in children.values():
            child.start(now)
        deadline = now + ready_timeout_s
        while not all(c.status.state is ChildState.READY for c in children.values()):
            if time.monotonic() > deadline:
                missing = [n for n, c in children.items() if c.status.state is not ChildState.READY]
                raise ServiceError(f"no liveliness token from {missing} within {ready_timeout_s:g} s")
            self.supervisor.step(time.monotonic())
            time.sleep(POLL_S)

    def step(self) -> None:
        """Let the supervisor restart what died."""
        self.supervisor.step(time.monotonic())

    def close(self) -> None:
        """Stop the children (by pid)."""
        self.supervisor.close()
