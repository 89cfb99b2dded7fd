"""The sim node: :class:`mulebot.sim.runner.SimRunner` on Zenoh.

Subscribes ``mulebot/<robot>/cmd/joints/{legs,arms,grippers}`` (JointCommand); publishes
``state/joints``, ``state/base``, ``state/contacts`` (BLOCK), ``state/objects`` while it tracks objects, and
``clock`` (DROP: the frame's rule for keys outside cmd/ and state/) every ``physics_hz / publish_hz`` steps,
and ``state/snapshot`` (all of the state in one message, for the observers) at ``--snapshot-hz`` while some
subscriber takes it, each publisher declared at setup; serves ``sim/control``
(SimControlRequest → SimControlReply). The physics runs on one thread of its own; on SIGINT/SIGTERM the
loop ends, the robot is left in the safe stand, then the world and the session close. An exception in
the loop is logged, leaves the safe stand and stops the service with exit code 1.

``--sim-mode`` picks realtime/free/lockstep: the shared ``--mode`` flag is Zenoh's (client/peer/router).
"""

from __future__ import annotations

import argparse
import threading
from collections.abc import Callable
from typing import Final, TypeVar, get_args

import zenoh
from pydantic import BaseModel, ValidationError

from mulebot.bus import Service, ServiceContext, add_service_flags, declare_json_queryable
from mulebot.bus.context import should_log
from mulebot.bus.priority import pace_this_thread
from mulebot.bus.rate import StampRate
from mulebot.errors import ConfigError
from mulebot.robot.names import JOINT_GROUPS, JointGroup
from mulebot.schemas.commands import JointCommand
from mulebot.schemas.registry import (
    CLOCK,
    CMD_JOINTS,
    SIM_CONTROL,
    STATE_BASE,
    STATE_CONTACTS,
    STATE_JOINTS,
    STATE_OBJECTS,
    STATE_SNAPSHOT,
)
from mulebot.schemas.sim import SimControlRequest, SimMode
from mulebot.schemas.state import StateSnapshot
from mulebot.sim.extrapolation import caught_up
from mulebot.sim.messages import (
    base_state_message,
    clock_message,
    contacts_message,
    joint_state_message,
    objects_message,
)
from mulebot.sim.readouts import SimState
from mulebot.sim.runner import RunnerConfig, SimIO, SimRunner, SystemClock, Targets
from mulebot.sim.world import DEFAULT_PHYSICS_HZ, SimWorld
from mulebot.terrain import Terrain, parse_terrain

T = TypeVar("T")
N = TypeVar("N", int, float)
NAME: Final = "sim"
DEFAULT_PUBLISH_HZ = 250
DEFAULT_SNAPSHOT_HZ = 50.0
"""The observers' rate (``state/snapshot``): FK's frames and the viz's drawings need no more (a Foxglove view
draws at 30-60 Hz)."""
DEFAULT_SYNC_WAIT_MS = 0.0
"""Real time by default: the loop never waits for a leg command (``mulebot.sim.runner``); a wait trades real
time for repeatability, and a run that asks for one says so in its log."""
STOP_CHECK_S = 0.05
"""How often a sync wait looks at the stop event while no command arrives."""
JOIN_TIMEOUT_S = 10.0


def publish_every(publish_hz: int, physics_hz: int = DEFAULT_PHYSICS_HZ) -> int:
    """Physics steps per published state; ``publish_hz`` must divide ``physics_hz``."""
    if not 1 <= publish_hz <= physics_hz or physics_hz % publish_hz:
        raise ConfigError(
            f"--publish-hz must divide the physics rate {physics_hz} Hz (e.g. 250, 500, 1000), got {publish_hz}",
            publish_hz=publish_hz,
            physics_hz=physics_hz,
        )
    return physics_hz // publish_hz


class _Loop:
    """The physics thread, kept by the context so that closing it joins the thread before the publishers go."""

    def __init__(self, ctx: ServiceContext, runner: SimRunner) -> None:
        self.ctx = ctx
        self.runner = runner
        self.thread = threading.Thread(target=self._run, name="sim-physics", daemon=True)

    def _run(self) -> None:
        try:
            self.runner.run(self.ctx.stop)
        except Exception:
            self.ctx.log.exception("sim loop failed; the robot is left in the safe stand")
            self.ctx.shutdown(1)

    def undeclare(self) -> None:
        """Stop and join the physics thread, then close the world (left open if the thread will not end)."""
        self.ctx.stop.set()
        self.thread.join(JOIN_TIMEOUT_S)
        if self.thread.is_alive():
            self.ctx.log.error("the physics thread did not stop; leaving the world open", timeout_s=JOIN_TIMEOUT_S)
            return
        self.runner.world.close()


def build_setup(args: argparse.Namespace) -> Callable[[ServiceContext], None]:
    """The service's setup for ``args``: the world, the runner, the publishers, subscribers and queryable, the
    thread."""
    terrain = args.terrain if isinstance(args.terrain, Terrain) else parse_terrain(args.terrain)

    def setup(ctx: ServiceContext) -> None:
        runner = build_runner(ctx, args, terrain)
        declare_json_queryable(ctx, SIM_CONTROL, SimControlRequest, runner.control)
        loop = _Loop(ctx, runner)
        ctx.keep(loop)
        loop.thread.start()
        ctx.log.info("sim world ready", terrain=str(terrain), seed=args.seed, mode=args.sim_mode,
                     publish_every=runner.publish_every)  # fmt: skip
        if runner.sync_wait_s > 0.0 and runner.mode == "realtime":
            ctx.log.warning("not real time: the loop waits for late leg commands", sync_wait_ms=args.sync_wait_ms)

    return setup


def build_runner(ctx: ServiceContext, args: argparse.Namespace, terrain: Terrain) -> SimRunner:
    """The world and its runner for ``args``, with the node's outputs and command inbox on ``ctx``: the service's,
    and the in-process stack's (which drives it from one thread instead of the loop)."""
    world = SimWorld(terrain=terrain, seed=args.seed, gui=args.gui, on_watchdog=_watchdog_log(ctx))
    clock = SystemClock()
    inbox = CommandInbox(ctx, clock.monotonic_ns, lambda: world.time_ns)
    every = publish_every(args.publish_hz)
    config = RunnerConfig(mode=args.sim_mode, publish_every=every, sync_wait_s=args.sync_wait_ms / 1000.0)
    outputs = Outputs(ctx, args.snapshot_hz)
    return SimRunner(world, SimIO(outputs, inbox.pending, inbox, pace_this_thread), ctx.log, config, clock)


class Outputs:
    """The state keys, the clock and the snapshot, their publishers declared at setup; called with each state to
    publish. The snapshot goes with the first state of each slot of its rate (:class:`StampRate`, by the stamps
    alone), and only while some subscriber takes it."""

    def __init__(self, ctx: ServiceContext, snapshot_hz: float) -> None:
        self.ctx = ctx
        patterns = (STATE_JOINTS, STATE_BASE, STATE_CONTACTS, STATE_OBJECTS, CLOCK, STATE_SNAPSHOT)
        self.keys = {p: ctx.key(p) for p in patterns}
        self.snapshots = StampRate(snapshot_hz)
        for key in self.keys.values():
            ctx.publisher(key)

    def __call__(self, state: SimState, real_time_factor: float) -> int:
        """Publish ``state`` in one burst (:meth:`ServiceContext.publish_all`): the contacts and the base the gait
        ticks on first, the contacts before the base (the gait takes the contacts queued when the base comes),
        then the joints, the clock, and the tracked objects if there are any. Returns the monotonic time at
        which the burst left (before its first put, its messages built)."""
        keys, stamp_ns = self.keys, state.clock.stamp_ns
        contacts, base = contacts_message(state.contacts), base_state_message(state.base)
        joints = joint_state_message(state.joints)
        messages: list[tuple[str, BaseModel]] = [
            (keys[STATE_CONTACTS], contacts),
            (keys[STATE_BASE], base),
            (keys[STATE_JOINTS], joints),
            (keys[CLOCK], clock_message(state.clock, real_time_factor)),
        ]
        objects = objects_message(stamp_ns, state.objects) if state.objects else None
        if objects is not None:
            messages.append((keys[STATE_OBJECTS], objects))
        if self.snapshots.would(stamp_ns) and self.ctx.matched(keys[STATE_SNAPSHOT]):
            self.snapshots.due(stamp_ns)
            snapshot = StateSnapshot(stamp_ns=stamp_ns, base=base, joints=joints, contacts=contacts, objects=objects)
            messages.append((keys[STATE_SNAPSHOT], snapshot))
        return self.ctx.publish_all(messages)


def _watchdog_log(ctx: ServiceContext) -> Callable[[bool, int], None]:
    """The world's watchdog callback: log when the sim starts and stops holding the safe stand."""

    def on_watchdog(holding: bool, stamp_ns: int) -> None:
        if holding:
            ctx.log.warning("no joint command for 0.25 s of sim time: holding the safe stand", stamp_ns=stamp_ns)
        else:
            ctx.log.info("joint commands resumed", stamp_ns=stamp_ns)

    return on_watchdog


class CommandInbox:
    """The three ``cmd/joints/<group>`` subscribers, drained by the physics thread; the leg stream is its
    :class:`~mulebot.sim.runner.LegFeed`.

    A leg command is stamped with the sim time of the state it answers, so one stamped after the sim's time
    (``sim_time_ns``) belongs to the timeline before a reset (an answer that was in flight when the sim was
    reset, or a controller not yet restarted): it is dropped, counted and logged, never applied to the new
    stand. :meth:`restart` forgets the commands that came before a reset.

    Arms and grippers come on rings of the newest few (:meth:`ServiceContext.declare_ring`: a paused or lock-step
    sim that is not stepped drains nothing, and a full FIFO channel would stop the link, and with it the
    control query that would resume it); legs on a callback run directly on Zenoh's receive thread (not
    indirect), which parses each command, notes its arrival time and wakes a loop waiting for it. Both are
    filled on the receive thread in arrival order, before it hands a later query to the queryable's own
    thread, so when a control request is carried out every command sent before it is in the inbox.
    """

    def __init__(self, ctx: ServiceContext, clock_ns: Callable[[], int], sim_time_ns: Callable[[], int]) -> None:
        self.ctx = ctx
        self._clock_ns = clock_ns
        self._sim_time_ns = sim_time_ns
        self._arrived = threading.Condition()
        self._legs: list[JointCommand] = []
        self._arrivals: list[tuple[int, int]] = []
        self._newest_leg_ns: int | None = None
        self.subscribers = {g: ctx.declare_ring(CMD_JOINTS[g]) for g in JOINT_GROUPS if g != "legs"}
        ctx.declare_subscriber(CMD_JOINTS["legs"], zenoh.handlers.Callback(self._on_legs, indirect=False))

    def _on_legs(self, sample: zenoh.Sample) -> None:
        command = self._parse("legs", sample.payload.to_bytes())
        if command is None:
            return
        with self._arrived:  # the stamp is judged under the lock that a reset's restart() takes
            ahead = command.stamp_ns > self._sim_time_ns()
            if not ahead:
                self._legs.append(command)
                self._arrivals.append((command.stamp_ns, self._clock_ns()))
                self._newest_leg_ns = max(command.stamp_ns, self._newest_leg_ns or 0)
                self._arrived.notify_all()
        if ahead:
            self._warn("ahead:legs", "leg command stamped after the sim's time (from before a reset): dropped",
                       stamp_ns=command.stamp_ns, source=command.source)  # fmt: skip

    def restart(self) -> None:
        """Forget every leg command received so far, applied or not: the sim was reset."""
        with self._arrived:
            self._legs, self._arrivals, self._newest_leg_ns = [], [], None

    def newest_stamp_ns(self) -> int | None:
        """The stamp of the newest valid leg command received (None before the first)."""
        return self._newest_leg_ns

    def wait_for_stamp(self, stamp_ns: int, timeout_s: float, stop: threading.Event) -> bool:
        """Block until a leg command stamped at least ``stamp_ns`` arrives; False after ``timeout_s`` or a stop."""
        deadline_ns = self._clock_ns() + int(timeout_s * 1e9)
        with self._arrived:
            while (self._newest_leg_ns or -1) < stamp_ns:
                left_s = (deadline_ns - self._clock_ns()) * 1e-9
                if left_s <= 0.0 or stop.is_set():
                    return False
                self._arrived.wait(min(left_s, STOP_CHECK_S))
        return True

    def arrivals(self) -> list[tuple[int, int]]:
        """(stamp, arrival ns) of each leg command since the last call."""
        with self._arrived:
            arrived, self._arrivals = self._arrivals, []
        return arrived

    def pending(self, now_ns: int) -> list[Targets]:
        """The targets (and velocities) of every valid command received since the last call, bad ones logged and
        dropped; a command with velocities caught up with sim time ``now_ns`` (:mod:`mulebot.sim.extrapolation`)."""
        with self._arrived:
            legs, self._legs = self._legs, []
        commands = list(legs)
        for group, subscriber in self.subscribers.items():
            while (sample := subscriber.try_recv()) is not None:
                command = self._parse(group, sample.payload.to_bytes())
                if command is not None:
                    commands.append(command)
        return [_targets(command, now_ns) for command in commands]

    def _parse(self, group: JointGroup, payload: bytes) -> JointCommand | None:
        try:
            command = JointCommand.model_validate_json(payload)
        except ValidationError as exc:
            errors = exc.errors(include_url=False, include_input=False, include_context=False)[:3]
            self._warn(f"invalid:{group}", "invalid joint command", group=group, errors=errors)
            return None
        if command.group != group:
            self._warn(f"wrong_group:{group}", "joint command of another group", key_group=group, group=command.group)
            return None
        return command

    def _warn(self, counter: str, msg: str, **fields: object) -> None:
        n = self.ctx.count(counter)
        if should_log(n):
            self.ctx.log.warning(msg, count=n, **fields)


def _targets(command: JointCommand, now_ns: int) -> Targets:
    if not command.velocity_rad_s:
        return dict(command.position_rad), None
    positions = caught_up(command.position_rad, command.velocity_rad_s, command.stamp_ns, now_ns)
    return positions, dict(command.velocity_rad_s)


def configure(parser: argparse.ArgumentParser) -> None:
    """The sim's flags: the shared service flags plus the world's and the loop's."""
    add_service_flags(parser)
    group = parser.add_argument_group("simulator")
    group.add_argument("--gui", action="store_true", help="open the pybullet GUI (default: headless DIRECT)")
    group.add_argument(
        "--terrain", type=_checked(parse_terrain), default=Terrain("flat"),
        help="flat | slope:DEG | steps:HEIGHT_M | rough:AMPLITUDE_M[:SEED] (default: flat)",
    )  # fmt: skip
    group.add_argument("--seed", type=int, default=0, help="world seed: a rough terrain's noise (default: 0)")
    group.add_argument(
        "--sim-mode", choices=get_args(SimMode), default="realtime",
        help="realtime: paced to the wall clock; free: as fast as possible; lockstep: steps only on sim/control "
        "step requests (default: realtime)",
    )  # fmt: skip
    group.add_argument(
        "--sync-wait-ms", type=float, default=DEFAULT_SYNC_WAIT_MS,
        help="realtime and free: after each tick (lockstep: before each step request), wait for the leg command "
        "answering the last state, at most this long in all while no new leg command comes; not real time then "
        f"(default: {DEFAULT_SYNC_WAIT_MS:g}, never wait)",
    )  # fmt: skip
    group.add_argument(
        "--publish-hz", type=_checked(_number("--publish-hz", int, "an integer", publish_every)),
        default=DEFAULT_PUBLISH_HZ,
        help=f"state publish rate in sim time, dividing the {DEFAULT_PHYSICS_HZ} Hz physics (default: 250)",
    )  # fmt: skip
    group.add_argument(
        "--snapshot-hz", type=_checked(_number("--snapshot-hz", float, "a number", StampRate)),
        default=DEFAULT_SNAPSHOT_HZ,
        help="state/snapshot rate in sim time, for the observers (FK, viz), while subscribed; 0: with every "
        f"published state (default: {DEFAULT_SNAPSHOT_HZ:g})",
    )  # fmt: skip


def _number(flag: str, convert: Callable[[str], N], kind: str, check: Callable[[N], object]) -> Callable[[str], N]:
    """A flag's parser: ``convert`` the text (a ConfigError naming ``flag`` and ``kind`` if it cannot), then
    ``check`` the value (which raises ConfigError if it is out of range)."""

    def parse(text: str) -> N:
        try:
            value = convert(text)
        except ValueError:
            raise ConfigError(f"{flag} must be {kind}, got {text!r}") from None
        check(value)
        return value

    return parse


def _checked(parse: Callable[[str], T]) -> Callable[[str], T]:
    """An argparse ``type`` that turns the parser's ConfigError into argparse's usage error."""

    def convert(text: str) -> T:
        try:
            return parse(text)
        except ConfigError as exc:
            raise argparse.ArgumentTypeError(exc.message) from None

    return convert


def service(args: argparse.Namespace) -> Service:
    """The sim service; it publishes the clock, so it follows none. Bad ``--terrain`` or ``--publish-hz`` raise
    ConfigError here."""
    return Service(NAME, args, build_setup(args), follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Run the sim service until stopped."""
    return service(args).run()
