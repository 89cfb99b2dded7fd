"""The arm-control node: ``cmd/arms/goal`` in; ``cmd/joints/{arms,grippers}`` and ``state/arms/status`` out.

It keeps the latest ``state/joints``, plans each goal with :class:`.controller.ArmController`
from them (local closed-form IK, ``mulebot.robot.kinematics``), and streams the trajectory's targets at
``--control-hz`` in sim time (``ctx.now_ns``). Between goals it re-sends the last targets every
``--hold-every`` ticks, so the sim's command watchdog stays quiet while the arms hold still. A goal that cannot
be planned, or a clamped parcel that slips, is reported as a ``failed`` status with the error's code.
"""

from __future__ import annotations

import argparse
import threading

from mulebot.bus import ServiceContext, add_service_flags, run_service
from mulebot.bus.service import Setup
from mulebot.schemas.arms import ArmGoal
from mulebot.schemas.commands import JointCommand
from mulebot.schemas.registry import CMD_ARM_GOAL, CMD_JOINTS, STATE_ARM_STATUS, STATE_JOINTS
from mulebot.schemas.state import JointState
from mulebot.services.arms.controller import ArmController

NAME = "arms"
SOURCE = "arms"


def setup_with(control_hz: float, hold_every: int) -> Setup:
    """The node's setup for ``run_service``: subscriptions and the control thread."""

    def setup(ctx: ServiceContext) -> None:
        controller = ArmController()
        lock = threading.Lock()
        measured: dict[str, float] = {}
        last: dict[str, float] = {}
        status_key = ctx.key(STATE_ARM_STATUS)

        def on_joints(state: JointState) -> None:
            with lock:
                measured.update(state.position_rad)

        def on_goal(goal: ArmGoal) -> None:
            with lock:
                status = controller.accept(goal, measured, ctx.now_ns())
            ctx.publish(status_key, status)
            if status.state == "failed":
                ctx.log.warning("arm goal refused", goal_id=goal.goal_id, error=status.error, detail=status.message)

        def loop() -> None:
            ticks = 0
            while not ctx.stop.wait(1.0 / control_hz):
                now = ctx.now_ns()
                with lock:
                    tick = controller.tick(now, measured)
                if tick.grippers_m:
                    ctx.publish(CMD_JOINTS["grippers"], _command(now, "grippers", tick.grippers_m))
                if tick.arms_rad is not None:
                    last.update(tick.arms_rad)
                ticks += 1
                if last and (tick.arms_rad is not None or ticks % hold_every == 0):
                    ctx.publish(CMD_JOINTS["arms"], _command(now, "arms", last))
                if tick.status is not None:
                    ctx.publish(status_key, tick.status)

        ctx.subscribe(STATE_JOINTS, JointState, on_joints)
        ctx.subscribe(ctx.key(CMD_ARM_GOAL), ArmGoal, on_goal)
        thread = threading.Thread(target=loop, name="arms-control", daemon=True)
        thread.start()
        ctx.keep(_Joiner(thread))

    return setup


class _Joiner:
    """Joins the control thread when the context undeclares its entities (after ``ctx.stop`` is set)."""

    def __init__(self, thread: threading.Thread) -> None:
        self.thread = thread

    def undeclare(self) -> None:
        self.thread.join(timeout=5.0)


def _command(stamp_ns: int, group: str, values: dict[str, float]) -> JointCommand:
    return JointCommand(stamp_ns=stamp_ns, group=group, position_rad=dict(values), source=SOURCE)  # type: ignore[arg-type]


def configure(parser: argparse.ArgumentParser) -> None:
    """The node's flags: the shared service flags, the control rate and the hold re-send period."""
    add_service_flags(parser)
    parser.add_argument("--control-hz", type=float, default=100.0, help="trajectory streaming rate, Hz (default 100)")
    parser.add_argument(
        "--hold-every", type=int, default=10, help="re-send the held targets every N ticks (default 10)"
    )


def run(args: argparse.Namespace) -> int:
    """Run the arm-control node until stopped."""
    return run_service(NAME, args, setup_with(args.control_hz, args.hold_every))
