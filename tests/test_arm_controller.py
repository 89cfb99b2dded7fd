"""The arm controller's gripper ramp (pure): every target it sends is inside the gripper's range."""

from __future__ import annotations

from mulebot.robot.names import GRIPPER_JOINTS
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.arms import ArmGoal
from mulebot.services.arms.controller import ArmController

NS_PER_S = 1_000_000_000


def test_a_ramp_from_an_opening_a_hair_below_closed_stays_in_range() -> None:
    """A pad pressed into a parcel measures an opening just below 0; the sim refuses a target there, so the
    ramp's first targets must not copy it."""
    limit = DEFAULT_SPEC.arm.gripper_limit
    controller = ArmController()
    goal = ArmGoal(stamp_ns=0, goal_id="g", gripper_m={"left": 0.02, "right": 0.02}, gripper_ramp_s=0.5)
    measured = dict.fromkeys(GRIPPER_JOINTS, -4.9e-8)
    status = controller.accept(goal, measured, 0)
    assert status.state == "moving", status
    for tick_ns in range(0, NS_PER_S // 2 + 1, 4_000_000):
        grippers = controller.tick(tick_ns, measured).grippers_m or {}
        assert all(limit.lower <= v <= limit.upper for v in grippers.values()), (tick_ns, grippers)
