"""The arm-control node: ``cmd/arms/goal`` in; ``cmd/joints/{arms,grippers}`` and ``state/arms/status`` out.

It keeps the latest ``state/joints``, plans each goal with :class:`.controller.ArmController`
from the targets it last sent (the measured joints for the others; local closed-form IK,
``mulebot.robot.kinematics``), and streams the trajectory's targets at ``--control-hz`` of sim time: it
ticks on the sim's clock samples (each 4 ms tick of the sim carries one), so a target is computed for the sim
time it is meant for however the process is scheduled, and each arm command carries the trajectory's velocity
there, so the sim carries the target on between commands; without a clock it ticks on the wall clock. Between
goals it re-sends the last targets every ``--hold-every`` ticks, so the sim's command watchdog stays quiet while
the arms hold still. A goal that cannot
be planned, or a clamped parcel that slips, is reported as a ``failed`` status with the error's code.
"""

from __future__ import annotations

import argparse
import threading
import time
from typing import Final

from mulebot.bus import Service, ServiceContext, add_service_flags
from mulebot.bus.context import Latest
from mulebot.bus.service import Setup
from mulebot.schemas.arms import ArmGoal
from mulebot.schemas.commands import JointCommand
from mulebot.schemas.registry import CLOCK, CMD_ARM_GOAL, CMD_JOINTS, STATE_ARM_STATUS, STATE_JOINTS
from mulebot.schemas.state import JointState, SimClock
from mulebot.services.arms.controller import ArmController

NAME: Final = "arms"
SOURCE = "arms"


def setup_with(control_hz: float, hold_every: int) -> Setup:
    """The node's setup for ``run_service``: its publishers, its subscriptions and the control thread."""

    def setup(ctx: ServiceContext) -> None:
        node = _ArmsNode(ctx, control_hz, hold_every, ctx.latest(STATE_JOINTS, JointState))
        for key in (STATE_ARM_STATUS, CMD_JOINTS["arms"], CMD_JOINTS["grippers"]):
            ctx.publisher(key)
        ctx.subscribe(CMD_ARM_GOAL, ArmGoal, node.on_goal)
        ctx.subscribe(CLOCK, SimClock, node.on_clock)
        thread = threading.Thread(target=node.loop, name="arms-control", daemon=True)
        thread.start()
        ctx.keep(_Joiner(thread))

    return setup


class _ArmsNode:
    """The controller, between the callbacks and the control thread (``lock``); the measured joints are the
    latest joint state, read when a tick or a goal needs them (:meth:`ServiceContext.latest`: the 250 Hz
    stream wakes nothing here)."""

    def __init__(self, ctx: ServiceContext, control_hz: float, hold_every: int, joints: Latest[JointState]) -> None:
        self.ctx = ctx
        self.joints = joints
        self.period_s = 1.0 / control_hz
        self.period_ns = round(1e9 / control_hz)
        self.next_tick_ns = 0
        self.hold_every = hold_every
        self.controller = ArmController()
        self.lock = threading.Lock()
        self.last: dict[str, float] = {}
        """The arm targets last sent, re-sent every ``hold_every`` ticks while the arms hold still."""
        self.last_grippers: dict[str, float] = {}
        self.ticks = 0
        self.status_key = ctx.key(STATE_ARM_STATUS)

    def measured(self) -> dict[str, float]:
        """The latest joint state's positions (none before the first)."""
        state = self.joints.get()
        return {} if state is None else state.position_rad

    def on_goal(self, goal: ArmGoal) -> None:
        """Plan ``goal`` from the measured joints and publish the status: accepted, or failed with the error."""
        with self.lock:
            start = {**self.measured(), **self.last, **self.last_grippers}
            status = self.controller.accept(goal, start, self.now_ns())
            self.ctx.publish(self.status_key, status)  # under the lock: no tick's status of this goal comes first
        if status.state == "failed":
            self.ctx.log.warning("arm goal refused", goal_id=goal.goal_id, error=status.error, detail=status.message)

    def now_ns(self) -> int:
        """The latest clock sample's sim time while the sim runs, else the wall clock."""
        return self.ctx.now_ns()

    def on_clock(self, clock: SimClock) -> None:
        """Follow the clock (the service's time) and tick at the sim time of a clock sample when it reaches the
        next control period of sim time."""
        self.ctx.clock.observe(clock.stamp_ns, time.time_ns())
        if clock.stamp_ns < self.next_tick_ns - self.period_ns:  # the sim went back: a reset
            self.next_tick_ns = clock.stamp_ns
        if clock.stamp_ns >= self.next_tick_ns:
            self.next_tick_ns = max(self.next_tick_ns + self.period_ns, clock.stamp_ns - self.period_ns // 2)
            self.tick(clock.stamp_ns)

    def loop(self) -> None:
        """Without a sim clock, tick every control period of the wall clock until the service stops."""
        while not self.ctx.stop.wait(self.period_s):
            if not self.ctx.clock.following_sim(time.time_ns()):
                self.tick(self.ctx.now_ns())

    def tick(self, now_ns: int) -> None:
        """Publish the trajectory's targets at ``now_ns`` (or the held ones when due) and any status change."""
        with self.lock:
            tick = self.controller.tick(now_ns, self.measured() if self.controller.active else {})
            if tick.status is not None and tick.status.state != "moving":
                self.ctx.publish(self.status_key, tick.status)
        if tick.grippers_m:
            self.last_grippers.update(tick.grippers_m)
            self.ctx.publish(CMD_JOINTS["grippers"], _command(now_ns, "grippers", tick.grippers_m))
        if tick.arms_rad is not None:
            self.last.update(tick.arms_rad)
        self.ticks += 1
        if self.last and (tick.arms_rad is not None or self.ticks % self.hold_every == 0):
            self.ctx.publish(CMD_JOINTS["arms"], _command(now_ns, "arms", self.last, tick.arms_rad_s))


class _Joiner:
    """Joins the control thread when the context undeclares its entities (after ``ctx.stop`` is set)."""

    def __init__(self, thread: threading.Thread) -> None:
        self.thread = thread

    def undeclare(self) -> None:
        self.thread.join(timeout=5.0)


def _command(
    stamp_ns: int, group: str, values: dict[str, float], velocities: dict[str, float] | None = None
) -> JointCommand:
    return JointCommand(
        stamp_ns=stamp_ns,
        group=group,  # type: ignore[arg-type]
        position_rad=dict(values),
        source=SOURCE,
        velocity_rad_s=dict(velocities) if velocities else None,
    )


def configure(parser: argparse.ArgumentParser) -> None:
    """The node's flags: the shared service flags, the control rate and the hold re-send period."""
    add_service_flags(parser)
    parser.add_argument(
        "--control-hz", type=float, default=250.0, help="trajectory streaming rate in sim time, Hz (default 250)"
    )
    parser.add_argument(
        "--hold-every", type=int, default=25, help="re-send the held targets every N ticks (default 25)"
    )


def service(args: argparse.Namespace) -> Service:
    """The arm-control node; it follows the sim clock (its trajectories run in sim time) with the clock
    subscription it ticks on."""
    return Service(NAME, args, setup_with(args.control_hz, args.hold_every), follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Run the arm-control node until stopped."""
    return service(args).run()
