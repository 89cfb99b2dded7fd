"""``mulebot walk``: walk the robot in the sim through the whole stack and summarise the walk.

A Zenoh router runs in this process (a free port on 127.0.0.1 unless ``--listen``), and the supervisor of
``mulebot up`` starts the sim (with ``--terrain``, ``--seed``, ``--sim-mode``), the IK and the gait services
as child processes. Once every liveliness token is up, this command sends the gait and (every 0.2 s, for
the gait's dead man's switch) the velocity, feeds the state stream into the analysis core, shows a live status
line on stderr (commanded against measured speed; redrawn in place in a terminal, a line a second otherwise),
and after ``--duration`` seconds of sim time stops everything. With
``--json`` stdout carries exactly one JSON object: the command, the pacing (real time or not, the
real-time factor over the walk, the sim's deadline misses and sense → act latency) and the summary; every
field and its unit is in :class:`mulebot.services.analysis.report.WalkReport` (``mulebot schemas DIR`` writes
its JSON Schema, ``WalkReport.json``).
The sim runs in true real time unless ``--sync-wait-ms`` lets it wait for late commands.

Two lock-step runs give the same walk: ``--sim-mode lockstep`` steps the stack's sim over the bus one state at a
time (``sim/control`` step requests; each waits for the leg command answering the state before, and every
session goes through the router, so each node takes its messages in the order they were caused), and
``--in-process`` runs the same sim, gait and IK node code in this process on an in-memory bus
(:mod:`mulebot.apps.lockstep`). Both send the gait after the first state and the velocity every
:data:`VELOCITY_EVERY_S` of sim time, and feed the analysis core the stream in stamp order, so at the same
seed their summaries agree to the last digit.
"""

from __future__ import annotations

import argparse
import json
import math
import queue
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh
from pydantic import BaseModel

from mulebot.apps.local_stack import LocalStack, Site
from mulebot.apps.lockstep import WALK, LockstepStack, StackOptions
from mulebot.apps.simloop import VELOCITY_EVERY_S, CommandSchedule, in_stamp_order
from mulebot.bus import ServiceLogger, free_loopback_endpoint, query_json, router_config
from mulebot.bus.log import StatusLine
from mulebot.errors import ConfigError, ServiceError
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.commands import FootTargets, GaitCommand, GaitName, VelocityCommand
from mulebot.schemas.registry import CMD_GAIT, CMD_VELOCITY, SIM_CONTROL, key_for
from mulebot.schemas.sim import SimControlReply, SimControlRequest, SimTiming
from mulebot.schemas.state import BaseState
from mulebot.services.analysis.report import WalkReport
from mulebot.services.analysis.summary import USED_SUFFIXES, WalkAnalyzer, decode, drained
from mulebot.services.analysis.window import SpeedWindow
from mulebot.services.gait.gaits import GAITS, canonical_gait_name
from mulebot.services.gait.planner import Command
from mulebot.services.sim.node import DEFAULT_PUBLISH_HZ, publish_every
from mulebot.services.supervisor.catalog import ServiceEntry, entry
from mulebot.terrain import parse_terrain

NS_PER_S = 1_000_000_000
POLL_S = 0.05
STATUS_EVERY_S = 0.25
SETTLE_S = 1.0
"""Sim seconds after the first command that the summary leaves out (the gait starts and accelerates)."""
LOCKSTEP_SYNC_WAIT_MS = 2000.0
"""``--sim-mode lockstep`` without ``--sync-wait-ms``: how long in all a step may wait for its leg command."""
ANSWER_TIMEOUT_S = 10.0
"""How long a lock-step walk through the stack waits for the answer to its last state, wall s."""


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot walk``."""
    gaits = [g for g in GAITS if g != "stand"]
    parser.add_argument(
        "--gait", type=canonical_gait_name, choices=gaits, default="trot", metavar="GAIT",
        help=f"{', '.join(gaits)}; crawl is another name for the report's walk (default: trot)",
    )  # fmt: skip
    parser.add_argument("--speed", type=float, default=0.25, metavar="V", help="forward speed, m/s (default: 0.25)")
    parser.add_argument("--yaw-rate", type=float, default=0.0, metavar="W", help="turn rate, rad/s (default: 0)")
    parser.add_argument("--duration", type=float, default=10.0, metavar="S", help="sim seconds (default: 10)")
    parser.add_argument("--terrain", default="flat", help="flat | slope:DEG | steps:H | rough:A[:SEED] (default: flat)")
    parser.add_argument("--seed", type=int, default=0, help="world seed (default: 0)")
    parser.add_argument(
        "--sim-mode", choices=("realtime", "free", "lockstep"), default="realtime",
        help="the sim's pace: realtime, free (as fast as it steps), or lockstep (this command steps it over the "
        "bus, one state at a time, each after the chain's answer) (default: realtime)",
    )  # fmt: skip
    parser.add_argument(
        "--sync-wait-ms", type=float, default=None, metavar="MS",
        help="let the sim wait up to MS in all for late leg commands: repeatable, but not real time "
        f"(default: 0; {LOCKSTEP_SYNC_WAIT_MS:g} with --sim-mode lockstep)",
    )  # fmt: skip
    parser.add_argument(
        "--in-process", action="store_true",
        help="run the sim, gait and IK nodes in this process on an in-memory bus, lock-step (no router, no "
        "processes): the same walk as --sim-mode lockstep",
    )  # fmt: skip
    parser.add_argument(
        "--json", action="store_true",
        help="print one JSON object (command, pacing, summary) on stdout; every field and its unit: "
        "WalkReport.json, written by `mulebot schemas DIR`",
    )  # fmt: skip
    parser.add_argument("--plots", type=Path, default=None, metavar="DIR", help="also write the walk's PNG plots")
    parser.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="FILE",
        help="also run the fk and viz services and record mulebot/** into this MCAP file",
    )
    parser.add_argument("--robot", default=DEFAULT_ROBOT, help=f"robot id (default: {DEFAULT_ROBOT})")
    parser.add_argument("--listen", default=None, metavar="ENDPOINT", help="router endpoint (default: a free port)")
    parser.add_argument("--ready-timeout", type=float, default=60.0, metavar="S", help="seconds (default: 60)")


def _check(args: argparse.Namespace) -> None:
    values = (args.speed, args.yaw_rate, args.duration)
    if not all(math.isfinite(v) for v in values) or args.duration <= 0.0:
        raise ConfigError("--speed, --yaw-rate must be finite and --duration > 0", speed=args.speed)
    parse_terrain(args.terrain)
    if args.in_process and (args.sim_mode != "realtime" or args.sync_wait_ms is not None or args.listen):
        raise ConfigError("--in-process runs lock-step in this process: no --sim-mode, --sync-wait-ms or --listen")
    if args.sync_wait_ms is None:
        args.sync_wait_ms = LOCKSTEP_SYNC_WAIT_MS if args.sim_mode == "lockstep" else 0.0
    if args.sim_mode == "lockstep" and args.sync_wait_ms <= 0.0:
        raise ConfigError("--sim-mode lockstep needs a sync wait: each step waits for its leg command")


class Walk:
    """One walk's client on ``session`` (the router's Zenoh session, or the in-memory bus): the stream into the
    analysis core, the commands, the status line."""

    def __init__(self, session: zenoh.Session, args: argparse.Namespace) -> None:
        self.session = session
        self.args = args
        self.robot = args.robot
        self.inbox: queue.Queue[tuple[str, bytes]] = queue.Queue()
        self.subscriber = session.declare_subscriber(f"mulebot/{args.robot}/**", self._on_sample)
        self.base: BaseState | None = None
        self.window = SpeedWindow()
        self.status_line = StatusLine()
        self.analyzer: WalkAnalyzer | None = None
        self.collect = False
        """Lock-step: keep the stream (:attr:`stream`) for the analysis core at the end."""
        self.stream: list[tuple[str, BaseModel]] = []
        self.feet_ns = -1
        """The stamp of the newest foot targets received."""
        self.walk_started_s = 0.0

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key.endswith(USED_SUFFIXES):
            self.inbox.put((key, sample.payload.to_bytes()))

    def _drain(self) -> None:
        for key, message in drained(self.inbox):
            self._take(key, message)

    def _take(self, key: str, message: BaseModel) -> None:
        if isinstance(message, BaseState):
            self.base = message
            self.window.feed(message)
        elif isinstance(message, FootTargets):
            self.feet_ns = max(self.feet_ns, message.stamp_ns)
        stamp = getattr(message, "stamp_ns", None)
        if self.collect:
            self.stream.append((key, message))
        elif self.analyzer is not None and isinstance(stamp, int):
            self.analyzer.feed(key, message, stamp)

    def _publish(self, pattern: str, message: BaseModel) -> None:
        self.session.put(key_for(pattern, robot=self.robot), message.model_dump_json(), encoding="application/json")

    def walk(self, tend: Callable[[], None]) -> WalkAnalyzer:
        """On the wall clock: command the gait, then the velocity every :data:`VELOCITY_EVERY_S`, and collect until
        ``--duration`` of sim time has passed; ``tend`` runs every poll (the supervisor's restarts). The
        analyzer."""
        args = self.args
        wall_deadline = time.monotonic() + args.ready_timeout + 20.0 * args.duration
        base = self._first_base(wall_deadline)
        t0 = base.stamp_ns
        self.walk_started_s = time.monotonic()
        analyzer = self.analyzer = WalkAnalyzer(start_s=t0 / NS_PER_S + SETTLE_S)
        gait: GaitName = args.gait
        self._publish(CMD_GAIT, GaitCommand(stamp_ns=t0, gait=gait))
        analyzer.feed(key_for(CMD_GAIT, robot=self.robot), GaitCommand(stamp_ns=t0, gait=gait), t0)
        next_velocity = next_status = 0.0
        while self._sim_s(t0) < args.duration:
            now = time.monotonic()
            if now > wall_deadline:
                raise ServiceError("the walk took too long in wall time; is the sim running?")
            if now >= next_velocity:
                self._command_velocity(self.base.stamp_ns if self.base is not None else t0, analyzer)
                next_velocity = now + VELOCITY_EVERY_S
            if now >= next_status:
                self._status(t0)
                next_status = now + STATUS_EVERY_S
            tend()
            time.sleep(POLL_S)
            self._drain()
        self.status_line.end()
        return analyzer

    def walk_ticks(self, step: Callable[[], int], settle: Callable[[int], None]) -> WalkAnalyzer:
        """Lock-step: ``step()`` advances the sim to its next state (its stamp, ns) once the chain has answered
        the one before; the commands go out by :class:`mulebot.apps.simloop.CommandSchedule`, the gait after the
        first state. ``settle(stamp)`` returns once the chain's answer to the last state is in. The analyzer, fed
        the whole stream in stamp order."""
        args = self.args
        self.collect = True
        self.walk_started_s = time.monotonic()
        command = Command(gait=args.gait, vx_m_s=args.speed, yaw_rate_rad_s=args.yaw_rate)
        schedule = CommandSchedule()
        t0 = now = step()
        next_status = 0.0
        end_ns = t0 + round(args.duration * NS_PER_S)
        while now < end_ns:
            for pattern, message in schedule.due(command, now):
                self._publish(pattern, message)
            now = step()
            if time.monotonic() >= next_status:
                self._drain()
                self._status(t0)
                next_status = time.monotonic() + STATUS_EVERY_S
        settle(now)
        self._drain()
        self.status_line.end()
        analyzer = self.analyzer = WalkAnalyzer(start_s=t0 / NS_PER_S + SETTLE_S)
        analyzer.feed_all(in_stamp_order(self.stream))
        self.collect = False
        return analyzer

    def feet_answered(self, stamp_ns: int, timeout_s: float) -> bool:
        """Wait (bounded, on the inbox) until the gait's foot targets for the state stamped ``stamp_ns`` are in."""
        deadline = time.monotonic() + timeout_s
        self._drain()
        while self.feet_ns < stamp_ns:
            try:
                key, payload = self.inbox.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                return False
            self._take(key, decode(key, payload))
        return True

    def _first_base(self, wall_deadline: float) -> BaseState:
        while self.base is None:
            self._drain()
            if time.monotonic() > wall_deadline:
                raise ServiceError("no state/base from the sim")
            time.sleep(POLL_S)
        return self.base

    def _sim_s(self, t0_ns: int) -> float:
        return 0.0 if self.base is None else (self.base.stamp_ns - t0_ns) / NS_PER_S

    def _command_velocity(self, stamp_ns: int, analyzer: WalkAnalyzer) -> None:
        velocity = VelocityCommand(stamp_ns=stamp_ns, vx_m_s=self.args.speed, yaw_rate_rad_s=self.args.yaw_rate)
        self._publish(CMD_VELOCITY, velocity)
        analyzer.feed(key_for(CMD_VELOCITY, robot=self.robot), velocity, velocity.stamp_ns)

    def pacing(self, timing: SimTiming, real_time: bool, lockstep: bool) -> dict[str, Any]:
        """Sim time over wall time across the walk, and the sim's deadline record."""
        end = self.base.stamp_ns if self.base is not None else 0
        start = self.analyzer.start_s - SETTLE_S if self.analyzer is not None else end / NS_PER_S
        wall_s = max(time.monotonic() - self.walk_started_s, 1e-9)
        return {
            "real_time": real_time,
            "lockstep": lockstep,
            "real_time_factor": round((end / NS_PER_S - start) / wall_s, 3),
            "deadline_misses": timing.deadline_misses,
            "acted_next_tick": timing.acted_next_tick,
            "ticks": timing.ticks,
            "latency_p50_ms": timing.latency_p50_ms,
            "latency_p99_ms": timing.latency_p99_ms,
            "latency_max_ms": timing.latency_max_ms,
        }

    def _status(self, t0_ns: int) -> None:
        base = self.base
        if base is None:
            return
        x, y, z = base.position_m
        speed, yaw_rate = self.window.speeds()
        args = self.args
        self.status_line.show(
            f"walk {args.gait} {(base.stamp_ns - t0_ns) / NS_PER_S:4.1f}/{args.duration:g} s sim"
            f" | speed {speed:+.2f} m/s (cmd {args.speed:+.2f}) | turn {yaw_rate:+.2f} rad/s (cmd {args.yaw_rate:+.2f})"
            f" | x {x:+.2f} y {y:+.2f} z {z:.3f} m | roll {math.degrees(base.roll_rad):+.1f}"
            f" pitch {math.degrees(base.pitch_rad):+.1f} deg"
        )

    def close(self) -> None:
        """End the status line and undeclare the subscriber."""
        self.status_line.end()
        self.subscriber.undeclare()  # type: ignore[no-untyped-call]


def _entries(args: argparse.Namespace) -> list[ServiceEntry]:
    sim = entry(
        "sim", "--terrain", args.terrain, "--seed", str(args.seed), "--sim-mode", args.sim_mode,
        "--sync-wait-ms", str(args.sync_wait_ms),
    )  # fmt: skip
    entries = [sim, entry("ik"), entry("gait")]
    if args.record is not None:
        entries += [entry("fk"), entry("viz", "--terrain", args.terrain), entry("recorder", "--out", str(args.record))]
    return entries


class _BusSteps:
    """A lock-step walk's steps through the stack: ``sim/control`` step requests, one state each."""

    def __init__(self, session: zenoh.Session, robot: str, walk: Walk) -> None:
        self.session = session
        self.key = key_for(SIM_CONTROL, robot=robot)
        self.walk = walk
        self.request = SimControlRequest(op="step", steps=publish_every(DEFAULT_PUBLISH_HZ))

    def step(self) -> int:
        """One step to the next state (the sim first waits for the answer to the last); its stamp, ns."""
        reply = query_json(self.session, self.key, self.request, reply_model=SimControlReply)
        if not reply.ok:
            raise ServiceError(f"the sim refused a step: {reply.message}", **reply.model_dump())
        return reply.stamp_ns

    def settle(self, stamp_ns: int) -> None:
        """Wait for the gait's answer to the last state, so the stream holds what the in-process run's does."""
        if not self.walk.feet_answered(stamp_ns, ANSWER_TIMEOUT_S):
            raise ServiceError("no foot targets answered the walk's last state", stamp_ns=stamp_ns)


def _through_the_stack(args: argparse.Namespace) -> tuple[WalkAnalyzer, dict[str, Any]]:
    """The walk on a router in this process and the services as children; the analyzer and the pacing."""
    args.listen = args.listen or free_loopback_endpoint()
    log = ServiceLogger("walk", args.robot, "warning")
    lockstep = args.sim_mode == "lockstep"
    try:
        with zenoh.open(router_config([args.listen])) as session:
            stack = LocalStack(session, _entries(args), Site(args.listen, args.robot, peers=not lockstep), log)
            walk = Walk(session, args)
            try:
                stack.start(args.ready_timeout)
                if lockstep:
                    steps = _BusSteps(session, args.robot, walk)
                    analyzer = walk.walk_ticks(steps.step, steps.settle)
                else:
                    analyzer = walk.walk(stack.step)
                control = key_for(SIM_CONTROL, robot=args.robot)
                status = query_json(session, control, SimControlRequest(op="status"), reply_model=SimControlReply)
                real_time = args.sim_mode == "realtime" and args.sync_wait_ms <= 0.0
                pacing = walk.pacing(status.timing, real_time, lockstep)
            finally:
                walk.close()
                stack.close()
    finally:
        log.close()
    return analyzer, pacing


def _in_process(args: argparse.Namespace) -> tuple[WalkAnalyzer, dict[str, Any]]:
    """The walk on the in-process stack (sim, gait, IK nodes on the in-memory bus); the analyzer and the pacing."""
    options = StackOptions(seed=args.seed, terrain=args.terrain, services=WALK, record=args.record)
    with LockstepStack(args.robot, options) as stack:
        walk = Walk(stack.session, args)
        try:
            analyzer = walk.walk_ticks(stack.tick, lambda _stamp: None)  # every answer is in when tick returns
            timing = stack.runner.execute(SimControlRequest(op="status")).timing
            pacing = walk.pacing(timing, real_time=False, lockstep=True)
        finally:
            walk.close()
    return analyzer, pacing


def walk_once(args: argparse.Namespace) -> tuple[dict[str, Any], WalkAnalyzer]:
    """Run one walk as ``mulebot walk`` does; the result (command and summary) and the analyzer."""
    _check(args)
    started = time.monotonic()
    analyzer, pacing = _in_process(args) if args.in_process else _through_the_stack(args)
    result: dict[str, Any] = {
        "command": {
            "gait": args.gait,
            "speed_m_s": args.speed,
            "yaw_rate_rad_s": args.yaw_rate,
            "duration_s": args.duration,
            "terrain": args.terrain,
            "seed": args.seed,
            "sim_mode": args.sim_mode,
            "sync_wait_ms": args.sync_wait_ms,
            "in_process": args.in_process,
        },
        "wall_time_s": round(time.monotonic() - started, 3),
        "pacing": pacing,
        **analyzer.summary().to_dict(),
    }
    if args.record is not None:
        result["recording"] = str(args.record)
    if args.plots is not None:
        from mulebot.services.analysis.plot import write_plots

        result["plots"] = [str(p) for p in write_plots(analyzer, args.plots)]
    return result, analyzer


def run(args: argparse.Namespace) -> int:
    """Run the walk; prints the summary (one JSON object with ``--json``, as :class:`WalkReport` documents it)."""
    result, _ = walk_once(args)
    WalkReport.model_validate(result)  # what it prints is what the exported schema says
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")
    return 0
