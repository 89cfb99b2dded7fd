"""``mulebot drive``: drive the robot of a running stack (``mulebot up``) for a while, from a script or a shell.

A bus client, like ``mulebot record``: it connects to the router (``--connect``, default
``tcp/127.0.0.1:7447``), waits for the gait service's liveliness token, a subscriber on ``cmd/gait`` and a first
``state/base``, then sends ``cmd/gait`` once (the gait latches it) and ``cmd/velocity`` every
:data:`VELOCITY_EVERY_S` seconds: the gait service counts a velocity older than its ``--command-timeout``
(1 s of sim time by default) as zero, a dead man's switch, so the robot stops by itself when this client goes
quiet. After ``--for`` seconds of wall time, or on SIGINT (Ctrl-C) or SIGTERM, it sends velocity 0, then the
gait ``stand``, also when anything fails, and checks that the gait service answers a query sent after them.

stderr shows a live line (commanded against measured speed, from ``state/base``); stdout gets one JSON object
at the end: the command, how the drive ended, and the walk-analysis summary of the drive (after its first
:data:`SETTLE_S` seconds of sim time, as ``mulebot walk`` reports it). Every field and its unit is in
:class:`mulebot.services.analysis.report.DriveReport` (``mulebot schemas DIR`` writes ``DriveReport.json``).
"""

from __future__ import annotations

import argparse
import json
import math
import queue
import signal
import threading
import time
from dataclasses import dataclass
from types import FrameType
from typing import Any

import zenoh
from pydantic import BaseModel

from mulebot.bus import add_service_flags, open_session, query_json
from mulebot.bus.context import JSON
from mulebot.bus.log import StatusLine
from mulebot.errors import ConfigError, ServiceError
from mulebot.schemas.commands import GaitCommand, GaitName, VelocityCommand
from mulebot.schemas.registry import (
    ALIVE,
    CMD_GAIT,
    CMD_VELOCITY,
    SIM_CONTROL,
    STATE_BASE,
    STATE_CONTACTS,
    STATE_JOINTS,
    key_for,
)  # fmt: skip
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import BaseState
from mulebot.services.analysis.report import DriveReport
from mulebot.services.analysis.summary import WalkAnalyzer, drained
from mulebot.services.analysis.window import SpeedWindow
from mulebot.services.gait.gaits import GAITS, canonical_gait_name

NS_PER_S = 1_000_000_000
POLL_S = 0.02
VELOCITY_EVERY_S = 0.2
"""How often the velocity is re-sent (wall time): well inside the gait's 1 s dead man's timeout."""
STATUS_EVERY_S = 0.25
SETTLE_S = 1.0
"""Sim seconds after the gait command that the summary leaves out (the gait starts and accelerates)."""
STALE_S = 5.0
"""Wall seconds without a ``state/base`` after which the drive gives up (the sim is gone)."""
ACK_TIMEOUT_S = 2.0


@dataclass(frozen=True)
class DriveCommand:
    """What to drive: a gait, forward speed (m/s), turn rate (rad/s), for how long (s, wall clock)."""

    gait: GaitName
    speed_m_s: float
    yaw_rate_rad_s: float
    for_s: float


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot drive``: the service flags (``--connect``, ``--robot``, ...) and the command."""
    gaits = list(GAITS)
    parser.add_argument(
        "--gait", type=canonical_gait_name, choices=gaits, default="trot", metavar="GAIT",
        help=f"{', '.join(gaits)}; crawl is another name for walk (default: trot)",
    )  # fmt: skip
    parser.add_argument("--speed", type=float, default=0.25, metavar="V", help="forward speed, m/s (default: 0.25)")
    parser.add_argument(
        "--yaw-rate", type=float, default=0.0, metavar="W", help="turn rate, rad/s, + to the left (default: 0)"
    )
    parser.add_argument(
        "--for", dest="for_s", type=float, default=10.0, metavar="S",
        help="seconds of driving, wall clock; Ctrl-C stops earlier (default: 10)",
    )  # fmt: skip
    parser.add_argument(
        "--reset", action="store_true",
        help="first stand the robot back up at its start (the sim's reset), e.g. after a fall",
    )  # fmt: skip
    parser.add_argument(
        "--ready-timeout", type=float, default=30.0, metavar="S",
        help="seconds to wait for the gait service and the sim's state (default: 30)",
    )  # fmt: skip
    add_service_flags(parser)


def _command(args: argparse.Namespace) -> DriveCommand:
    values = (args.speed, args.yaw_rate, args.for_s)
    if not all(math.isfinite(v) for v in values) or args.for_s <= 0.0:
        raise ConfigError("--speed and --yaw-rate must be finite, --for > 0", speed=args.speed, for_s=args.for_s)
    return DriveCommand(args.gait, args.speed, args.yaw_rate, args.for_s)


class Drive:
    """One drive over an open session: the state subscribers, the command publishers and the analysis."""

    def __init__(self, session: zenoh.Session, robot: str, command: DriveCommand, status: StatusLine) -> None:
        self.session = session
        self.robot = robot
        self.command = command
        self.status = status
        self.stop = threading.Event()
        self.stopped_by = "time"
        self.inbox: queue.Queue[tuple[str, bytes]] = queue.Queue()
        self.base: BaseState | None = None
        self.base_at_s = time.monotonic()
        self.window = SpeedWindow()
        self.analyzer: WalkAnalyzer | None = None
        self.published_before_reset_ns: int | None = None
        self.publishers = {
            pattern: session.declare_publisher(
                key_for(pattern, robot=robot), encoding=JSON, congestion_control=zenoh.CongestionControl.BLOCK
            )
            for pattern in (CMD_GAIT, CMD_VELOCITY)
        }
        self.subscribers = [
            session.declare_subscriber(key_for(pattern, robot=robot), self._on_sample)
            for pattern in (STATE_BASE, STATE_CONTACTS, STATE_JOINTS)
        ]

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self.inbox.put((str(sample.key_expr), sample.payload.to_bytes()))

    def _drain(self) -> None:
        for key, message in drained(self.inbox):
            stamp = getattr(message, "stamp_ns", None)
            if isinstance(stamp, int) and self.published_before_reset_ns is not None:
                if stamp >= self.published_before_reset_ns:
                    continue  # on its way before the reset; the sim's time starts again from 0
                self.published_before_reset_ns = None
            if isinstance(message, BaseState):
                self.base, self.base_at_s = message, time.monotonic()
                self.window.feed(message)
            if self.analyzer is not None and isinstance(stamp, int):
                self.analyzer.feed(key, message, stamp)

    def wait_ready(self, timeout_s: float) -> BaseState:
        """Block until the gait service is live and subscribed to ``cmd/gait`` and a base state has come."""
        deadline = time.monotonic() + timeout_s
        token = key_for(ALIVE, robot=self.robot, service="gait")
        gait_live = False
        while not (gait_live and self.base is not None and self.publishers[CMD_GAIT].matching_status.matching):  # type: ignore[attr-defined]
            if self.stop.is_set():
                raise ServiceError("stopped before the stack was ready")
            if time.monotonic() > deadline:
                what = "the gait service's token" if not gait_live else "cmd/gait's subscriber or state/base"
                raise ServiceError(f"no {what} within {timeout_s:g} s: is `mulebot up` running?", robot=self.robot)
            if not gait_live:
                gait_live = any(r.ok is not None for r in self.session.liveliness().get(token, timeout=1.0))
            self._drain()
            time.sleep(POLL_S)
        assert self.base is not None
        return self.base

    def reset_sim(self, timeout_s: float) -> BaseState:
        """Reset the sim (the robot stands at its start again) and wait for its first base state after that."""
        self._drain()
        before = self._stamp()  # a sim less than a second old is told apart from its own reset by nothing; skip none
        self.published_before_reset_ns = before if before > NS_PER_S else None
        query_json(self.session, key_for(SIM_CONTROL, robot=self.robot), SimControlRequest(op="reset"),
                   timeout_s=timeout_s, reply_model=SimControlReply)  # fmt: skip
        self.base, self.window = None, SpeedWindow()
        return self.wait_ready(timeout_s)

    def _publish(self, pattern: str, message: BaseModel) -> None:
        self.publishers[pattern].put(message.model_dump_json())

    def _stamp(self) -> int:
        return 0 if self.base is None else self.base.stamp_ns

    def run(self, start: BaseState) -> None:
        """Send the gait, then the velocity every :data:`VELOCITY_EVERY_S`, until ``for_s`` or :attr:`stop`."""
        command = self.command
        self.analyzer = WalkAnalyzer(start_s=start.stamp_ns / NS_PER_S + SETTLE_S)
        gait = GaitCommand(stamp_ns=start.stamp_ns, gait=command.gait)
        self._publish(CMD_GAIT, gait)
        self.analyzer.feed(key_for(CMD_GAIT, robot=self.robot), gait, gait.stamp_ns)
        started = time.monotonic()
        next_velocity = next_status = started
        while not self.stop.is_set():
            now = time.monotonic()
            if now - started >= command.for_s:
                break
            if now - self.base_at_s > STALE_S:
                raise ServiceError(f"no state/base for {STALE_S:g} s: is the sim still running?", robot=self.robot)
            if now >= next_velocity:
                velocity = VelocityCommand(
                    stamp_ns=self._stamp(), vx_m_s=command.speed_m_s, yaw_rate_rad_s=command.yaw_rate_rad_s
                )
                self._publish(CMD_VELOCITY, velocity)
                self.analyzer.feed(key_for(CMD_VELOCITY, robot=self.robot), velocity, velocity.stamp_ns)
                next_velocity = now + VELOCITY_EVERY_S
            if now >= next_status:
                self.status.show(self.status_text(start, now - started))
                next_status = now + STATUS_EVERY_S
            self.stop.wait(POLL_S)
            self._drain()
        if self.stop.is_set():
            self.stopped_by = "signal"

    def status_text(self, start: BaseState, elapsed_s: float) -> str:
        """The live line: time, commanded and measured speed and turn rate, position, attitude."""
        base = self.base or start
        speed, yaw_rate = self.window.speeds()
        x, y, _ = base.position_m
        c = self.command
        return (
            f"drive {c.gait} {elapsed_s:4.1f}/{c.for_s:g} s | speed {speed:+.2f} m/s (cmd {c.speed_m_s:+.2f})"
            f" | turn {yaw_rate:+.2f} rad/s (cmd {c.yaw_rate_rad_s:+.2f}) | x {x:+.2f} y {y:+.2f} m"
            f" | roll {math.degrees(base.roll_rad):+.1f} pitch {math.degrees(base.pitch_rad):+.1f} deg"
        )

    def halt(self) -> bool:
        """Send velocity 0, then the gait ``stand``; True if the gait service answered a query sent after them
        (same session, same route: the commands went first)."""
        self._publish(CMD_VELOCITY, VelocityCommand(stamp_ns=self._stamp(), vx_m_s=0.0, yaw_rate_rad_s=0.0))
        self._publish(CMD_GAIT, GaitCommand(stamp_ns=self._stamp(), gait="stand"))
        token = key_for(ALIVE, robot=self.robot, service="gait")
        return any(r.ok is not None for r in self.session.get(token, timeout=ACK_TIMEOUT_S))

    def close(self) -> None:
        """Undeclare the subscribers and publishers."""
        for subscriber in self.subscribers:
            subscriber.undeclare()  # type: ignore[no-untyped-call]
        for publisher in self.publishers.values():
            publisher.undeclare()  # type: ignore[no-untyped-call]


def drive(
    session: zenoh.Session, robot: str, command: DriveCommand, ready_timeout_s: float, reset: bool = False
) -> dict[str, Any]:
    """Drive as ``mulebot drive`` does, over ``session`` (after a sim reset if ``reset``); the JSON summary.
    SIGINT and SIGTERM end the drive early (with the stop commands), when called from the main thread."""
    status = StatusLine()
    runner = Drive(session, robot, command, status)

    def on_signal(_signum: int, _frame: FrameType | None) -> None:
        runner.stop.set()

    main_thread = threading.current_thread() is threading.main_thread()
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)} if main_thread else {}
    started = time.monotonic()
    acknowledged = False
    start: BaseState | None = None
    try:
        start = runner.wait_ready(ready_timeout_s)
        if reset:
            start = runner.reset_sim(ready_timeout_s)
        try:
            runner.run(start)
        finally:
            acknowledged = runner.halt()
            status.end()
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        runner.close()
    assert runner.analyzer is not None and runner.base is not None
    summary = runner.analyzer.summary().to_dict()
    return {
        "command": {
            "gait": command.gait,
            "speed_m_s": command.speed_m_s,
            "yaw_rate_rad_s": command.yaw_rate_rad_s,
            "for_s": command.for_s,
            "robot": robot,
        },
        "stopped_by": runner.stopped_by,
        "stop_acknowledged": acknowledged,
        "wall_time_s": round(time.monotonic() - started, 3),
        "sim_time_s": round((runner.base.stamp_ns - start.stamp_ns) / NS_PER_S, 3),
        "start_position_m": list(start.position_m),
        "end_position_m": list(runner.base.position_m),
        **summary,
    }


def run(args: argparse.Namespace) -> int:
    """Drive, then print the summary (one JSON object) on stdout."""
    command = _command(args)
    with open_session(args) as session:
        result = drive(session, args.robot, command, args.ready_timeout, reset=args.reset)
    DriveReport.model_validate(result)  # what it prints is what the exported schema says
    print(json.dumps(result), flush=True)
    return 0
