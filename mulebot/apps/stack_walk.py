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
"""

from __future__ import annotations

import argparse
import json
import math
import queue
import time
from pathlib import Path
from typing import Any

import zenoh
from pydantic import BaseModel

from mulebot.apps.local_stack import LocalStack
from mulebot.bus import ServiceLogger, free_loopback_endpoint, query_json, router_config
from mulebot.bus.log import StatusLine
from mulebot.errors import ConfigError, ServiceError
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.commands import GaitCommand, GaitName, VelocityCommand
from mulebot.schemas.registry import CMD_GAIT, CMD_VELOCITY, SIM_CONTROL, key_for
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import BaseState
from mulebot.services.analysis.report import WalkReport
from mulebot.services.analysis.summary import USED_SUFFIXES, WalkAnalyzer, drained
from mulebot.services.analysis.window import SpeedWindow
from mulebot.services.gait.gaits import GAITS, canonical_gait_name
from mulebot.services.supervisor.catalog import entry
from mulebot.terrain import parse_terrain

NS_PER_S = 1_000_000_000
POLL_S = 0.05
VELOCITY_EVERY_S = 0.2
STATUS_EVERY_S = 0.25
SETTLE_S = 1.0
"""Sim seconds after the first command that the summary leaves out (the gait starts and accelerates)."""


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
        "--sim-mode", choices=("realtime", "free"), default="realtime", help="the sim's pace (default: realtime)"
    )
    parser.add_argument(
        "--sync-wait-ms", type=float, default=0.0, metavar="MS",
        help="let the sim wait up to MS in all for late leg commands: repeatable, but not real time (default: 0)",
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


class Walk:
    """One walk: the router session, the supervised children, the stream into the analysis core."""

    def __init__(self, session: zenoh.Session, args: argparse.Namespace, log: ServiceLogger) -> None:
        self.session = session
        self.args = args
        self.robot = args.robot
        self.inbox: queue.Queue[tuple[str, bytes]] = queue.Queue()
        self.subscriber = session.declare_subscriber(f"mulebot/{args.robot}/**", self._on_sample)
        sim = entry(
            "sim", "--terrain", args.terrain, "--seed", str(args.seed), "--sim-mode", args.sim_mode,
            "--sync-wait-ms", str(args.sync_wait_ms),
        )  # fmt: skip
        entries = [sim, entry("ik"), entry("gait")]
        if args.record is not None:
            entries += [
                entry("fk"),
                entry("viz", "--terrain", args.terrain),
                entry("recorder", "--out", str(args.record)),
            ]
        self.stack = LocalStack(session, entries, args.listen, args.robot, log)
        self.base: BaseState | None = None
        self.window = SpeedWindow()
        self.status_line = StatusLine()
        self.analyzer: WalkAnalyzer | None = None
        self.pacing: dict[str, Any] = {}

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key.endswith(USED_SUFFIXES):
            self.inbox.put((key, sample.payload.to_bytes()))

    def _drain(self) -> None:
        for key, message in drained(self.inbox):
            if isinstance(message, BaseState):
                self.base = message
                self.window.feed(message)
            stamp = getattr(message, "stamp_ns", None)
            if self.analyzer is not None and isinstance(stamp, int):
                self.analyzer.feed(key, message, stamp)

    def _publish(self, pattern: str, message: BaseModel) -> None:
        self.session.put(key_for(pattern, robot=self.robot), message.model_dump_json(), encoding="application/json")

    def start(self) -> None:
        """Start the children and wait for all their liveliness tokens."""
        self.stack.start(self.args.ready_timeout)

    def walk(self) -> WalkAnalyzer:
        """Command the gait and collect until ``--duration`` of sim time has passed; the analyzer. It also
        notes the walk's real-time factor and the sim's deadline record (:attr:`pacing`)."""
        args = self.args
        wall_deadline = time.monotonic() + args.ready_timeout + 20.0 * args.duration
        base = self._first_base(wall_deadline)
        t0 = base.stamp_ns
        walk_started_s = time.monotonic()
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
                self._command_velocity(analyzer)
                next_velocity = now + VELOCITY_EVERY_S
            if now >= next_status:
                self._status(t0)
                next_status = now + STATUS_EVERY_S
            self.stack.step()
            time.sleep(POLL_S)
            self._drain()
        self.status_line.end()
        self.pacing = self._pacing(t0, walk_started_s)
        return analyzer

    def _first_base(self, wall_deadline: float) -> BaseState:
        while self.base is None:
            self._drain()
            if time.monotonic() > wall_deadline:
                raise ServiceError("no state/base from the sim")
            time.sleep(POLL_S)
        return self.base

    def _sim_s(self, t0_ns: int) -> float:
        return 0.0 if self.base is None else (self.base.stamp_ns - t0_ns) / NS_PER_S

    def _command_velocity(self, analyzer: WalkAnalyzer) -> None:
        assert self.base is not None
        velocity = VelocityCommand(
            stamp_ns=self.base.stamp_ns, vx_m_s=self.args.speed, yaw_rate_rad_s=self.args.yaw_rate
        )
        self._publish(CMD_VELOCITY, velocity)
        analyzer.feed(key_for(CMD_VELOCITY, robot=self.robot), velocity, velocity.stamp_ns)

    def _pacing(self, t0_ns: int, walk_started_s: float) -> dict[str, Any]:
        """Sim time over wall time across the walk, and the sim's deadline record (from ``sim/control``)."""
        assert self.base is not None
        wall_s = time.monotonic() - walk_started_s
        status = query_json(self.session, key_for(SIM_CONTROL, robot=self.robot), SimControlRequest(op="status"),
                            reply_model=SimControlReply)  # fmt: skip
        timing = status.timing
        return {
            "real_time": self.args.sim_mode == "realtime" and self.args.sync_wait_ms <= 0.0,
            "real_time_factor": round((self.base.stamp_ns - t0_ns) / NS_PER_S / wall_s, 3),
            "deadline_misses": timing.deadline_misses,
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
        """End the status line; stop the children (by pid) and the subscriber."""
        self.status_line.end()
        self.stack.close()
        self.subscriber.undeclare()  # type: ignore[no-untyped-call]


def walk_once(args: argparse.Namespace) -> tuple[dict[str, Any], WalkAnalyzer]:
    """Run one walk as ``mulebot walk`` does; the result (command and summary) and the analyzer."""
    _check(args)
    args.listen = args.listen or free_loopback_endpoint()
    log = ServiceLogger("walk", args.robot, "warning")
    started = time.monotonic()
    try:
        with zenoh.open(router_config([args.listen])) as session:
            walk = Walk(session, args, log)
            try:
                walk.start()
                analyzer = walk.walk()
                pacing = walk.pacing
            finally:
                walk.close()
    finally:
        log.close()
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
