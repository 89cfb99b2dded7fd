"""``mulebot up``: a Zenoh router in this process, then every service as a supervised child process.

Readiness is each child's liveliness token ``mulebot/<robot>/alive/<service>``. A child that dies is
restarted (see :mod:`.policy`); the status table is printed on stdout whenever a state
changes. SIGINT or SIGTERM stops the children (SIGTERM, SIGKILL after a grace period, by pid) and the router.
"""

from __future__ import annotations

import argparse
import os
import queue
import threading
import time
from pathlib import Path

import zenoh

from mulebot.bus import DEFAULT_ROUTER, ServiceLogger, SignalStop, router_config
from mulebot.bus.config import CONFIG_ENV, LOG_LEVELS
from mulebot.errors import ConfigError, ServiceError
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.registry import liveliness_selector
from mulebot.services.supervisor.catalog import CATALOG, default_services, entry, select
from mulebot.services.supervisor.children import Child, stop_all
from mulebot.services.supervisor.policy import ChildState, RestartPolicy, status_table

POLL_S = 0.1
"""How often the supervisor checks its children: a dead child is restarted well within 2 s."""
READY_TIMEOUT_S = 60.0


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot up``."""
    parser.add_argument(
        "--listen", action="append", default=[], metavar="ENDPOINT", help=f"router endpoint (default: {DEFAULT_ROUTER})"
    )
    parser.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="another router to mesh with, repeatable (retried forever while it does not answer)",
    )
    parser.add_argument("--config", type=Path, default=None, metavar="FILE", help="Zenoh JSON5 config of the router")
    parser.add_argument(
        "--robot", default=DEFAULT_ROBOT, help=f"robot id passed to every service (default: {DEFAULT_ROBOT})"
    )
    parser.add_argument(
        "--services",
        type=lambda text: [s for s in text.split(",") if s],
        default=None,
        metavar="A,B,...",
        help=f"services to start, comma-separated, from {list(CATALOG)} (default: every installed one)",
    )
    parser.add_argument(
        "--ready-timeout",
        type=float,
        default=READY_TIMEOUT_S,
        metavar="S",
        help=f"seconds to wait for every liveliness token (default: {READY_TIMEOUT_S:g})",
    )
    parser.add_argument(
        "--record",
        action="store_true",
        help="also run the recorder, as one of the services: mulebot/** into recordings/<robot>-<UTC time>.mcap "
        "under the working directory, a new file each time it starts",
    )
    parser.add_argument("--log-level", choices=LOG_LEVELS, default="info", help="log level of every service")


PEER_LISTEN = "tcp/127.0.0.1:0"


def child_flags(connect: str, robot: str, log_level: str, peers: bool = True) -> list[str]:
    """The flags every child gets: the router to connect to, the robot and the log level; and, unless the
    environment names a Zenoh config file (``ZENOH_CONFIG``: then the file decides) or ``peers`` is false,
    peer mode on a loopback port.

    As peers the children learn of each other through the router's gossip and exchange samples over direct
    links: a sample crosses one hop instead of two, and the router forwards none of the stack's own traffic
    (about a fifth of a core at 250 Hz). Outside clients still connect to the router, which forwards for them.
    """
    flags = ["--connect", connect, "--robot", robot, "--log-level", log_level]
    if peers and not os.environ.get(CONFIG_ENV):
        flags += ["--mode", "peer", "--listen", PEER_LISTEN]
    return flags


def connect_endpoint(listen: str) -> str:
    """Where the children connect for a router listening on ``listen`` (a wildcard host becomes 127.0.0.1)."""
    proto, _, address = listen.partition("/")
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit() or port == "0":
        raise ConfigError(f"--listen {listen!r}: give a fixed port, e.g. tcp/127.0.0.1:7447", endpoint=listen)
    if host in ("0.0.0.0", "[::]"):
        host = "127.0.0.1"
    return f"{proto}/{host}:{port}"


class Supervisor:
    """Starts, watches and restarts the children; all of it runs on the calling thread except token events."""

    def __init__(self, session: zenoh.Session, children: list[Child], robot: str, log: ServiceLogger) -> None:
        self.children = {c.entry.name: c for c in children}
        self.robot = robot
        self.log = log
        self.policy = RestartPolicy()
        self.stop = threading.Event()
        self._events: queue.Queue[tuple[str, bool]] = queue.Queue()
        self._tokens = session.liveliness().declare_subscriber(liveliness_selector(robot), self._on_token, history=True)

    def _on_token(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        self._events.put((name, sample.kind == zenoh.SampleKind.PUT))

    def _print(self) -> None:
        print(status_table([c.status for c in self.children.values()]), end="\n\n", flush=True)

    def step(self, now_s: float) -> bool:
        """Apply token events, restart what is due; True if any state changed."""
        changed = False
        while not self._events.empty():
            name, alive = self._events.get()
            if name in self.children:
                before = self.children[name].status.state
                self.children[name].status.token(alive)
                changed |= self.children[name].status.state is not before
        for child in self.children.values():
            code = child.exit_code()
            if code is not None:
                delay = child.status.exited(code, now_s, self.policy)
                self.log.warning("child exited", service=child.entry.name, exit_code=code, restart_in_s=delay)
                changed = True
            if child.status.restart_due(now_s):
                child.start(now_s)
                self.log.info("child restarted", service=child.entry.name, pid=child.status.pid)
                changed = True
        return changed

    def run(self, ready_timeout_s: float) -> None:
        """Start every child, wait for all tokens, then supervise until ``stop`` is set."""
        start = time.monotonic()
        for child in self.children.values():
            child.start(start)
        all_ready = False
        while not self.stop.wait(POLL_S):
            now = time.monotonic()
            changed = self.step(now)
            ready = all(c.status.state is ChildState.READY for c in self.children.values())
            if ready and not all_ready:
                self.log.info("all services ready", seconds=round(now - start, 3))
            if not all_ready and not ready and now - start > ready_timeout_s:
                missing = [n for n, c in self.children.items() if c.status.state is not ChildState.READY]
                raise ServiceError(
                    f"no liveliness token from {missing} within {ready_timeout_s:g} s "
                    f"(expected mulebot/{self.robot}/alive/<service>)",
                    missing=missing,
                )
            all_ready |= ready
            if changed and all_ready:
                self._print()

    def close(self) -> None:
        """Stop every child and undeclare the token subscriber."""
        stop_all(list(self.children.values()))
        self._tokens.undeclare()  # type: ignore[no-untyped-call]


def run(args: argparse.Namespace) -> int:
    """Run the router and the services until SIGINT or SIGTERM."""
    listen = args.listen or [DEFAULT_ROUTER]
    connect = connect_endpoint(listen[0])
    entries = select(args.services if args.services is not None else default_services())
    if args.record:  # a peer among the others: the router forwards nothing for it
        entries.append(entry("recorder"))
    log = ServiceLogger("supervisor", args.robot, args.log_level)
    flags = child_flags(connect, args.robot, args.log_level)
    try:
        session = zenoh.open(router_config(listen, args.config, args.connect))
    except Exception as exc:  # zenoh raises a bare ZError, e.g. when the port is taken
        raise ConfigError(f"cannot start the router on {listen}: {exc}", endpoints=listen) from exc
    with session:
        supervisor = Supervisor(session, [Child(e, flags) for e in entries], args.robot, log)

        signals = SignalStop(lambda _signum: supervisor.stop.set())
        try:
            log.info("router up", listen=listen, connect=args.connect, services=[e.name for e in entries])
            supervisor.run(args.ready_timeout)
            log.info("stopping")
        finally:
            supervisor.close()
            signals.restore()
            log.close()
    return 0
