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


def test_the_controller_is_active_from_an_accepted_goal_to_its_end() -> None:
    """Only an active controller uses the measured joints (the node reads them only then): none before a goal,
    from its acceptance until its done status, none after it, and none for a goal it refused."""
    controller = ArmController()
    assert not controller.active
    goal = ArmGoal(stamp_ns=0, goal_id="g", gripper_m={"left": 0.02, "right": 0.02}, gripper_ramp_s=0.1)
    assert controller.accept(goal, dict.fromkeys(GRIPPER_JOINTS, 0.01), 0).state == "moving"
    assert controller.active
    states = [controller.tick(t, {}).status for t in range(0, NS_PER_S // 2, 4_000_000)]
    assert [s.state for s in states if s is not None] == ["done"] and not controller.active
    refused = ArmGoal.model_validate(
        {"stamp_ns": 0, "goal_id": "h", "tools": {"left": {"tool_in_base_m": [9.0, 0.125, 0.0]}}}
    )
    assert controller.accept(refused, {}, 0).state == "failed" and not controller.active
