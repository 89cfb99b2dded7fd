"""Host-side checks of ``make compose-test`` (deploy/ci/compose_test.sh) against the stack that compose runs.

Each check is a subcommand that talks to the stack as any outside client does, through the router's
published port, prints what it saw, and exits 1 with ``FAILED <why>`` when the check fails:

    python deploy/ci/stack_checks.py --connect tcp/127.0.0.1:7447 trot
    python deploy/ci/stack_checks.py recording FILE.mcap
    python deploy/ci/stack_checks.py --connect tcp/127.0.0.1:7447 flow --sim-seconds 3
    python deploy/ci/stack_checks.py live ws://127.0.0.1:8765
    python deploy/ci/stack_checks.py --config VIEWER.json5 --connect tls/127.0.0.1:7447 forge-legs --expect still
    python deploy/ci/stack_checks.py --config VIEWER.json5 --connect tls/127.0.0.1:7447 refused --strip-password

Every wait is bounded in wall time; the trot prints its progress once a second.
"""

from __future__ import annotations

import argparse
import json
import math
import queue
import struct
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from pydantic import BaseModel
from websockets.exceptions import WebSocketException
from websockets.sync.client import connect
from websockets.sync.connection import Connection
from websockets.typing import Subprotocol

from mulebot.bus import query_json
from mulebot.robot.names import GROUP_JOINTS
from mulebot.schemas.commands import GaitCommand, JointCommand, VelocityCommand
from mulebot.schemas.registry import CMD_GAIT, CMD_JOINTS, CMD_VELOCITY, SIM_CONTROL, STATE_BASE, STATE_JOINTS, key_for
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import BaseState
from mulebot.sim.world import CARRY_S

NS_PER_S = 1_000_000_000
VELOCITY_EVERY_S = 0.15
"""The host repeats cmd/velocity this often: the gait counts a command older than 1 s of sim time as zero."""
FALLEN_TILT_RAD = 0.8
STANDING_TILT_RAD = 0.2
"""A trot starts only from a stand tilted less than this, 1 s of sim time after the reset."""
STAND_RESETS = 3
TROT_ATTEMPTS = 3
STALL_MS = 1000.0 * CARRY_S
"""A leg command later than this (the sim's record of a trot, ``latency_max_ms``) is a stall of the controller:
past the time the sim carries each joint along its last command's velocity, the legs freeze mid-stride, which
a trot does not ride out (decisions/compose-trot-retry.md). A trot that falls after such a stall is tried again
from a reset; one that falls without one fails at once."""
FORGE_EVERY_S = 0.002
"""Forged leg commands go out faster than IK's own (one per sim tick), so that an accepted one would show."""


class CheckFailedError(Exception):
    """A check saw something other than what it checks for; the message says what."""


def _session(args: argparse.Namespace) -> zenoh.Session:
    if args.config is not None:
        conf = zenoh.Config.from_file(str(args.config))
    else:
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps("client"))
        conf.insert_json5("scouting/multicast/enabled", "false")
    if args.connect:
        conf.insert_json5("connect/endpoints", json.dumps(args.connect))
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises a bare ZError when no router answers or it refuses the session
        raise CheckFailedError(f"cannot open a Zenoh session to {args.connect or args.config}: {exc}") from exc


def _put(session: zenoh.Session, key: str, message: BaseModel) -> None:
    session.put(key, message.model_dump_json(), encoding="application/json")


class Inbox:
    """Every payload on one key, from a subscriber, for the calling thread to drain."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self.payloads: queue.Queue[bytes] = queue.Queue()
        self._sub = session.declare_subscriber(key, lambda sample: self.payloads.put(sample.payload.to_bytes()))

    def drain(self) -> list[bytes]:
        out = []
        while not self.payloads.empty():
            out.append(self.payloads.get())
        return out

    def close(self) -> None:
        self._sub.undeclare()  # type: ignore[no-untyped-call]


# --- trot --------------------------------------------------------------------------------------------------


@dataclass
class Walk:
    """Where the trot started and where the base is now."""

    start: BaseState
    base: BaseState
    samples: int = 0

    @property
    def sim_s(self) -> float:
        return (self.base.stamp_ns - self.start.stamp_ns) / NS_PER_S

    @property
    def advance_m(self) -> float:
        """How far the base moved along its heading at the start."""
        dx = self.base.position_m[0] - self.start.position_m[0]
        dy = self.base.position_m[1] - self.start.position_m[1]
        return dx * math.cos(self.start.yaw_rad) + dy * math.sin(self.start.yaw_rad)

    @property
    def tilt_rad(self) -> float:
        return max(abs(self.base.roll_rad), abs(self.base.pitch_rad))

    def status(self) -> str:
        return (
            f"trot: sim t=+{self.sim_s:5.2f} s  advance {self.advance_m:+.3f} m  "
            f"height {self.base.position_m[2]:.3f} m  tilt {self.tilt_rad:.2f} rad"
        )


def _settled_base(inbox: Inbox, timeout_s: float, settle_s: float) -> BaseState:
    """The first state/base at least ``settle_s`` of sim time after the first one seen."""
    deadline = time.monotonic() + timeout_s
    first: BaseState | None = None
    while time.monotonic() < deadline:
        payloads = inbox.drain()
        if payloads:
            base = BaseState.model_validate_json(payloads[-1])
            first = first or base
            if base.stamp_ns - first.stamp_ns >= settle_s * NS_PER_S:
                return base
        time.sleep(0.05)
    raise CheckFailedError(f"trot: no settled state/base within {timeout_s:g} s: is the sim publishing?")


def _reset_sim(session: zenoh.Session, inbox: Inbox, robot: str) -> None:
    """``sim/control`` op reset (an operator's request): the robot back at its spawn point, standing."""
    reply = query_json(
        session, key_for(SIM_CONTROL, robot=robot), SimControlRequest(op="reset"), 10.0, reply_model=SimControlReply
    )
    if not reply.ok:
        raise CheckFailedError(f"trot: sim/control reset refused: {reply.model_dump_json()}")
    inbox.drain()
    print("trot: sim reset to the spawn point (sim/control op reset)", flush=True)


def _sim_timing(session: zenoh.Session, robot: str) -> dict[str, Any]:
    """The sim's real-time record since its last reset (``sim/control`` op status): ticks, deadline misses and
    the sense-to-act latency, to read a fall against."""
    reply = query_json(
        session, key_for(SIM_CONTROL, robot=robot), SimControlRequest(op="status"), 10.0, reply_model=SimControlReply
    )
    timing = reply.timing
    return {
        "ticks": timing.ticks,
        "deadline_misses": timing.deadline_misses,
        "latency_p50_ms": timing.latency_p50_ms,
        "latency_p99_ms": timing.latency_p99_ms,
        "latency_max_ms": timing.latency_max_ms,
    }


def _drive(session: zenoh.Session, inbox: Inbox, walk: Walk, args: argparse.Namespace) -> None:
    """Repeat cmd/velocity until ``--sim-seconds`` of sim time have passed, within ``--wall-timeout-s``."""
    velocity_key = key_for(CMD_VELOCITY, robot=args.robot)
    wall_deadline = time.monotonic() + args.wall_timeout_s
    next_velocity = next_status = 0.0
    while walk.sim_s < args.sim_seconds:
        now = time.monotonic()
        if now > wall_deadline:
            raise CheckFailedError(
                f"trot: only {walk.sim_s:.2f} s of sim time in {args.wall_timeout_s:g} s of wall time"
            )
        if now >= next_velocity:
            _put(
                session, velocity_key, VelocityCommand(stamp_ns=walk.base.stamp_ns, vx_m_s=args.speed, yaw_rate_rad_s=0)
            )
            next_velocity = now + VELOCITY_EVERY_S
        if now >= next_status:
            print(walk.status(), flush=True)
            next_status = now + 1.0
        time.sleep(0.02)
        payloads = inbox.drain()
        if payloads:
            walk.base = BaseState.model_validate_json(payloads[-1])
            walk.samples += len(payloads)


def _standing_start(session: zenoh.Session, inbox: Inbox, args: argparse.Namespace) -> BaseState:
    """The base 1 s of sim time after a ``sim/control`` reset, upright. A reset can leave the robot fallen: the
    stack's leg commands from before it (a fall, a restarted gait) reach the new stand and throw it over within
    that second; then it is reset again, up to ``STAND_RESETS`` times, and the check fails if it never stands.
    The sim drops leg commands from before a reset, so this is a guard, not a workaround."""
    base = None
    for attempt in range(1, STAND_RESETS + 1):
        _reset_sim(session, inbox, args.robot)
        base = _settled_base(inbox, args.wait_s, settle_s=1.0)
        tilt_rad = max(abs(base.roll_rad), abs(base.pitch_rad))
        if tilt_rad < STANDING_TILT_RAD:
            return base
        print(
            f"trot: WARNING reset {attempt} left the robot fallen (tilt {tilt_rad:.2f} rad, "
            f"x={base.position_m[0]:.3f} m 1 s after it): resetting again",
            flush=True,
        )
    raise CheckFailedError(f"trot: {STAND_RESETS} sim resets and the robot never stood (last: {base})")


def _trot_once(args: argparse.Namespace) -> tuple[Walk, dict[str, Any]]:
    with _session(args) as session:
        inbox = Inbox(session, key_for(STATE_BASE, robot=args.robot))
        start = _standing_start(session, inbox, args) if args.reset else _settled_base(inbox, args.wait_s, 0.0)
        walk = Walk(start=start, base=start)
        _put(session, key_for(CMD_GAIT, robot=args.robot), GaitCommand(stamp_ns=start.stamp_ns, gait="trot"))
        print(
            f"trot: commanded at sim t={start.stamp_ns / NS_PER_S:.2f} s from x={start.position_m[0]:.3f} m", flush=True
        )
        try:
            _drive(session, inbox, walk, args)
        finally:
            stamp = walk.base.stamp_ns
            _put(
                session,
                key_for(CMD_VELOCITY, robot=args.robot),
                VelocityCommand(stamp_ns=stamp, vx_m_s=0, yaw_rate_rad_s=0),
            )
            _put(session, key_for(CMD_GAIT, robot=args.robot), GaitCommand(stamp_ns=stamp, gait="stand"))
            inbox.close()
        timing = _sim_timing(session, args.robot)
    result = {
        "sim_s": round(walk.sim_s, 3),
        "advance_m": round(walk.advance_m, 4),
        "mean_speed_m_s": round(walk.advance_m / walk.sim_s, 4) if walk.sim_s > 0 else 0.0,
        "tilt_rad": round(walk.tilt_rad, 3),
        "height_m": round(walk.base.position_m[2], 4),
        "base_samples": walk.samples,
        "sim_timing": timing,
    }
    print(f"trot: {json.dumps(result)}", flush=True)
    return walk, timing


def trot(args: argparse.Namespace) -> None:
    """Command a trot (cmd/gait, then cmd/velocity every 0.15 s), then stand; state/base must move forward by
    ``--min-advance-m`` and the robot stay upright. With ``--reset`` (the default) the sim is reset first, so
    every trot starts from the same stand. A trot that falls after a stall of the controller (a leg command at
    least ``STALL_MS`` late in the sim's record: the machine was short of CPU for a real-time stack, docs/deploy.md)
    is tried again from a reset, up to ``TROT_ATTEMPTS`` trots in all; a fall without such a stall fails at once.
    A robot that does not move fails at once: that is what a broken command path looks like."""
    for attempt in range(1, TROT_ATTEMPTS + 1):
        walk, timing = _trot_once(args)
        if walk.tilt_rad <= FALLEN_TILT_RAD:
            break
        late_ms = timing["latency_max_ms"] or 0.0
        fell = f"the robot fell (tilt {walk.tilt_rad:.2f} rad > {FALLEN_TILT_RAD} rad) after {walk.advance_m:.3f} m"
        if late_ms < STALL_MS:
            raise CheckFailedError(
                f"trot: {fell}, with no stall of the controller (leg commands at most {late_ms:.0f} ms late)"
            )
        if not args.reset or attempt == TROT_ATTEMPTS:
            raise CheckFailedError(f"trot: {fell} in {attempt} trot(s), each after a stall of the controller")
        print(
            f"trot: WARNING {fell}, after a stall of the controller (a leg command {late_ms:.0f} ms late, "
            f">= {STALL_MS:.0f} ms); trying again from a reset ({attempt + 1} of {TROT_ATTEMPTS})",
            flush=True,
        )
    if walk.advance_m < args.min_advance_m:
        raise CheckFailedError(
            f"trot: state/base moved {walk.advance_m:.3f} m forward in {walk.sim_s:.1f} s of sim time; "
            f"the check wants at least {args.min_advance_m} m"
        )


# --- recording ---------------------------------------------------------------------------------------------


def _channel_counts(info: dict[str, Any]) -> dict[str, int]:
    """Key -> message count, from ``mulebot info --json``."""
    channels = info.get("channels")
    if not isinstance(channels, list):
        raise CheckFailedError(f"recording: mulebot info --json has no channel list: {sorted(info)}")
    return {str(c["key"]): int(c["messages"]) for c in channels}


def recording(args: argparse.Namespace) -> None:
    """``mulebot info --json FILE`` reads the recording; it is finished and holds the stack's state and commands."""
    mulebot = Path(sys.executable).parent / "mulebot"
    done = subprocess.run([str(mulebot), "info", "--json", str(args.file)], capture_output=True, text=True, timeout=120)
    if done.returncode != 0:
        raise CheckFailedError(f"recording: mulebot info exited {done.returncode}: {done.stderr.strip()[-2000:]}")
    info = json.loads(done.stdout)
    counts = _channel_counts(info)
    print(
        f"recording: {args.file.name}: {len(counts)} channels, {sum(counts.values())} messages in "
        f"{info.get('duration_s', 0):.1f} s, finished: {info.get('finished')}",
        flush=True,
    )
    for key, count in sorted(counts.items()):
        print(f"recording:   {key}  {count}", flush=True)
    expect = args.expect or [STATE_BASE, STATE_JOINTS, CMD_GAIT, CMD_VELOCITY]
    missing = [key_for(k, robot=args.robot) for k in expect if counts.get(key_for(k, robot=args.robot), 0) == 0]
    if missing:
        raise CheckFailedError(f"recording: no messages on {missing} in {args.file}")
    if info.get("finished") is not True:
        raise CheckFailedError(f"recording: {args.file} is not finished (the recorder did not close it on SIGTERM)")


# --- the operator layout: state across the mesh ------------------------------------------------------------


def flow(args: argparse.Namespace) -> None:
    """state/base through the router this session connects to: samples spanning ``--sim-seconds`` of sim time
    within ``--wall-timeout-s`` (on the operator router, they crossed the mesh from the robot's)."""
    with _session(args) as session:
        inbox = Inbox(session, key_for(STATE_BASE, robot=args.robot))
        try:
            first = _settled_base(inbox, args.wall_timeout_s, settle_s=0.0)
            deadline = time.monotonic() + args.wall_timeout_s
            last, samples = first, 1
            while (last.stamp_ns - first.stamp_ns) / NS_PER_S < args.sim_seconds:
                if time.monotonic() > deadline:
                    raise CheckFailedError(
                        f"flow: state/base covered only {(last.stamp_ns - first.stamp_ns) / NS_PER_S:.2f} s of sim "
                        f"time in {args.wall_timeout_s:g} s of wall time"
                    )
                time.sleep(0.05)
                payloads = inbox.drain()
                if payloads:
                    last = BaseState.model_validate_json(payloads[-1])
                    samples += len(payloads)
        finally:
            inbox.close()
    span_s = (last.stamp_ns - first.stamp_ns) / NS_PER_S
    print(f"flow: {samples} state/base samples over {span_s:.2f} s of sim time through {args.connect}", flush=True)


# --- the live tools: the Foxglove bridge from the host -------------------------------------------------------

FOXGLOVE_SUBPROTOCOL = Subprotocol("foxglove.sdk.v1")
FOXGLOVE_MESSAGE_DATA = 1
"""The opcode of a server's binary message-data frame: opcode u8, subscription id u32, log time u64, payload."""


def _foxglove_json(ws: Connection) -> dict[str, Any]:
    message = ws.recv(timeout=5.0)
    return json.loads(message) if isinstance(message, str) else {"op": f"binary{message[0]}"}


def _advertised(ws: Connection, topic: str, deadline: float) -> dict[str, int]:
    """Topic -> channel id of every channel the server advertises, read until ``topic`` is among them."""
    channels: dict[str, int] = {}
    while topic not in channels:
        if time.monotonic() > deadline:
            raise CheckFailedError(f"live: no {topic} channel advertised; channels: {sorted(channels)}")
        message = _foxglove_json(ws)
        if message.get("op") == "advertise":
            channels.update({c["topic"]: c["id"] for c in message["channels"]})
    return channels


def _first_message(ws: Connection, subscription: int, deadline: float) -> bytes:
    """The payload of the first message-data frame of ``subscription``."""
    while time.monotonic() < deadline:
        frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(frame, str) or frame[0] != FOXGLOVE_MESSAGE_DATA:
            continue
        if struct.unpack_from("<I", frame, 1)[0] == subscription:
            return frame[13:]
    raise CheckFailedError("live: no message on the subscription before the wall timeout")


def live(args: argparse.Namespace) -> None:
    """A WebSocket handshake with the bridge at ``url`` (the Foxglove subprotocol), its serverInfo for this robot,
    the ``/base`` channel advertised, and, once subscribed, a ``/base`` message that is a valid BaseState: the
    bus reaches the host through the bridge's published port."""
    deadline = time.monotonic() + args.wall_timeout_s
    try:
        with connect(args.url, subprotocols=[FOXGLOVE_SUBPROTOCOL], open_timeout=10.0, max_size=None) as ws:
            info = _foxglove_json(ws)
            if info.get("op") != "serverInfo" or info.get("name") != f"mulebot {args.robot}":
                raise CheckFailedError(f"live: the first message is not the serverInfo of this robot: {info}")
            print(f"live: handshake on {args.url} (subprotocol {ws.subprotocol}): serverInfo {info['name']!r}")
            channels = _advertised(ws, "/base", deadline)
            print(f"live: {len(channels)} channels advertised: {' '.join(sorted(channels))}", flush=True)
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": channels["/base"]}]}))
            base = BaseState.model_validate_json(_first_message(ws, 1, deadline))
    except (OSError, TimeoutError, WebSocketException) as exc:
        raise CheckFailedError(f"live: {args.url}: {exc!r}") from exc
    print(f"live: /base from the bridge: sim t={base.stamp_ns / NS_PER_S:.2f} s, z={base.position_m[2]:.3f} m")


# --- the secured layout ------------------------------------------------------------------------------------

LEG_JOINTS = list(GROUP_JOINTS["legs"])


def _legs(payload: bytes) -> list[float]:
    positions = json.loads(payload).get("position_rad", {})
    return [float(positions.get(name, 0.0)) for name in LEG_JOINTS]


def _window(inbox: Inbox, seconds: float) -> list[list[float]]:
    samples: list[list[float]] = []
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        time.sleep(0.05)
        samples.extend(_legs(p) for p in inbox.drain())
    if not samples:
        raise CheckFailedError(f"forge-legs: no state/joints within {seconds:g} s, so the check would prove nothing")
    return samples


def _rest_pose(inbox: Inbox, seconds: float, still_rad: float, settle_s: float = 30.0) -> list[float]:
    """The mean leg joint positions over the first ``seconds`` window in which no leg joint moved more than
    ``still_rad`` (a robot still settling from a walk into its stand is not at rest), within ``settle_s``."""
    deadline = time.monotonic() + settle_s
    while True:
        samples = _window(inbox, seconds)
        columns = list(zip(*samples, strict=True))
        if max(max(c) - min(c) for c in columns) <= still_rad or time.monotonic() > deadline:
            return [sum(column) / len(column) for column in columns]


def _forge(session: zenoh.Session, inbox: Inbox, rest: list[float], args: argparse.Namespace) -> tuple[float, int, int]:
    """Publish the crouch for ``--seconds``; the largest move of any leg joint from ``rest``, states seen, sent."""
    crouch = {name: (0.9 if name.endswith("knee") else -0.9) for name in LEG_JOINTS}
    key = key_for(CMD_JOINTS["legs"], robot=args.robot)
    moved, seen, sent, stamp_ns = 0.0, 0, 0, 0
    deadline = time.monotonic() + args.seconds
    while time.monotonic() < deadline:  # stamped with the newest state seen, as a controller's answer is
        _put(session, key, JointCommand(stamp_ns=stamp_ns, group="legs", position_rad=crouch, source="forged"))
        sent += 1
        time.sleep(FORGE_EVERY_S)
        for payload in inbox.drain():
            seen += 1
            stamp_ns = max(stamp_ns, int(json.loads(payload)["stamp_ns"]))
            moved = max(moved, *(abs(a - b) for a, b in zip(_legs(payload), rest, strict=True)))
    return moved, seen, sent


def forge_legs(args: argparse.Namespace) -> None:
    """Publish leg joint targets (a crouch) as the configured user and measure how far the sim's leg joints
    move from where they stood the second before. ``--expect still``: the router must drop them (the joints
    move less than ``--still-rad``); ``--expect moved``: the control, as a user allowed to publish them
    (``ik``), where the joints must move more than ``--moved-rad``, so the check can tell the two apart."""
    with _session(args) as session:
        inbox = Inbox(session, key_for(STATE_JOINTS, robot=args.robot))
        try:
            rest = _rest_pose(inbox, 1.0, 0.5 * args.still_rad)
            moved, seen, sent = _forge(session, inbox, rest, args)
        finally:
            inbox.close()
    print(
        f"forge-legs: {sent} forged leg commands in {args.seconds:g} s; {seen} joint states meanwhile; "
        f"largest leg joint move from rest: {moved:.3f} rad",
        flush=True,
    )
    if seen == 0:
        raise CheckFailedError("forge-legs: no state/joints while forging, so the check proves nothing")
    if args.expect == "still" and moved > args.still_rad:
        raise CheckFailedError(f"forge-legs: the legs moved {moved:.3f} rad (> {args.still_rad}) on forged commands")
    if args.expect == "moved" and moved < args.moved_rad:
        raise CheckFailedError(f"forge-legs: the control moved the legs only {moved:.3f} rad (< {args.moved_rad})")


def refused(args: argparse.Namespace) -> None:
    """A session that the router must refuse: opening it has to fail. ``--strip-password``: the configured
    user's config with its user name and password taken out (TLS and the CA kept)."""
    if args.strip_password:
        if args.config is None:
            raise CheckFailedError("refused: --strip-password needs --config")
        text = args.config.read_text()
        body = json.loads(text[text.index("{") :])
        body["transport"]["auth"]["usrpwd"].update(user=None, password=None)
        stripped = Path(args.workdir) / f"{args.config.stem}-no-password.json5"
        stripped.write_text(json.dumps(body))
        args.config = stripped
    try:
        session = _session(args)
    except CheckFailedError as exc:
        print(f"refused: as it should be: {exc}", flush=True)
        return
    with session:
        routers = [str(z) for z in session.info.routers_zid()]
    raise CheckFailedError(f"refused: the session opened (routers {routers}); the router should have refused it")


# --- command line ------------------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--connect", action="append", default=[], metavar="ENDPOINT")
    parser.add_argument("--config", type=Path, default=None, metavar="FILE", help="a Zenoh JSON5 client config")
    parser.add_argument("--robot", default="mule1")
    sub = parser.add_subparsers(dest="check", required=True)
    p = sub.add_parser("trot", help="a commanded trot moves state/base")
    p.add_argument("--speed", type=float, default=0.2, help="commanded vx, m/s")
    p.add_argument("--no-reset", dest="reset", action="store_false", help="trot from wherever the robot is")
    p.add_argument("--sim-seconds", type=float, default=6.0)
    p.add_argument("--min-advance-m", type=float, default=0.3)
    p.add_argument("--wait-s", type=float, default=20.0, help="wall seconds to wait for the first state/base")
    p.add_argument("--wall-timeout-s", type=float, default=60.0)
    p.set_defaults(run=trot)
    p = sub.add_parser("recording", help="mulebot info reads the recording and it holds the expected keys")
    p.add_argument("file", type=Path)
    p.add_argument("--expect", action="append", default=[], metavar="PATTERN", help="a key that must have messages")
    p.set_defaults(run=recording)
    _secured_parsers(sub)
    _mesh_and_live_parsers(sub)
    return parser


def _secured_parsers(sub: Any) -> None:
    p = sub.add_parser("forge-legs", help="leg joint targets published as the configured user")
    p.add_argument("--expect", choices=("still", "moved"), required=True)
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--still-rad", type=float, default=0.05)
    p.add_argument("--moved-rad", type=float, default=0.2)
    p.set_defaults(run=forge_legs)
    p = sub.add_parser("refused", help="the router refuses this session")
    p.add_argument("--strip-password", action="store_true")
    p.add_argument("--workdir", type=Path, default=Path("/tmp"))
    p.set_defaults(run=refused)


def _mesh_and_live_parsers(sub: Any) -> None:
    p = sub.add_parser("flow", help="state/base reaches this session through its router")
    p.add_argument("--sim-seconds", type=float, default=3.0)
    p.add_argument("--wall-timeout-s", type=float, default=60.0)
    p.set_defaults(run=flow)
    p = sub.add_parser("live", help="the Foxglove bridge at URL serves this robot's /base")
    p.add_argument("url", help="e.g. ws://127.0.0.1:8765")
    p.add_argument("--wall-timeout-s", type=float, default=30.0)
    p.set_defaults(run=live)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        args.run(args)
    except CheckFailedError as exc:
        print(f"FAILED {exc}", flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
