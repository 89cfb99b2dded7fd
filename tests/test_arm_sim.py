"""The clamp in real pybullet: a friction grip lifts a parcel clear of the ground; closing on nothing is caught."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from mulebot.apps.delivery.sim_arms import SimArms
from mulebot.robot.names import ARM_JOINTS
from mulebot.services.arms.clearance import standing_scene
from mulebot.services.arms.errors import GraspError
from mulebot.services.arms.grasp import contact_opening_m
from mulebot.services.arms.limits import arm_joint_bounds
from mulebot.services.arms.trajectory import joint_move
from mulebot.services.arms.transfer import TransferPlan, plan_transfer
from mulebot.services.mission.frames import tilt_rad, to_base
from mulebot.services.mission.scenario import DEFAULT_PARCEL, make_scenario
from mulebot.sim.scene import GRIP_MODES, GripMode, add_parcel, pad_forces_n, parcel_pose
from mulebot.sim.world import SimWorld

pytestmark = pytest.mark.sim


@pytest.fixture
def world() -> Iterator[SimWorld]:
    with SimWorld() as w:
        w.step(300)
        yield w


def _approach(arms: SimArms, pick: tuple[float, float, float]) -> TransferPlan:
    """Plan the ground-to-platform transfer and bring the open pads beside the parcel."""
    plan = plan_transfer(DEFAULT_PARCEL, pick, make_scenario(0).platform_goal_in_base_m(), standing_scene())
    bounds = arm_joint_bounds("left") + arm_joint_bounds("right")
    arms.play(joint_move(arms.arm_targets(), {n: plan.joints[plan.waypoints[0]][n] for n in ARM_JOINTS}, bounds))
    grasp = plan.waypoints.index("grasp")
    for before, after in zip(plan.waypoints[:grasp], plan.waypoints[1 : grasp + 1], strict=True):
        arms.play(plan.segment(before, after))
    return plan


@pytest.mark.parametrize("grip", GRIP_MODES)
def test_grip_lifts_the_parcel_clear_of_the_ground(world: SimWorld, grip: GripMode) -> None:
    """Pads squeeze a 0.5 kg parcel at ~30 N each and the lift raises it 4+ cm, upright, still held (either grip)."""
    p = DEFAULT_PARCEL
    base = world.base_state()
    body = add_parcel(world, (p.length_m, p.width_m, p.height_m), p.mass_kg, (0.25, 0.0, 0.5 * p.height_m))
    world.step(200)
    centre, _ = parcel_pose(world, body)
    pick = to_base(base.position_m, base.orientation_xyzw, centre)
    arms = SimArms(world, grip)
    plan = _approach(arms, pick)
    arms.parcel = body
    openings = arms.close(contact_opening_m(p))
    assert sum(openings.values()) == pytest.approx(2 * contact_opening_m(p), abs=0.004)
    forces = pad_forces_n(world, body)
    assert min(forces.values()) > 25.0
    arms.play(plan.segment("grasp", "lift", p.mass_kg))
    arms.hold(0.5)
    lifted, orientation = parcel_pose(world, body)
    assert lifted[2] - centre[2] >= 0.04
    assert tilt_rad(orientation) < 0.1
    arms.check_grip()


def test_closing_on_nothing_is_a_grasp_error(world: SimWorld) -> None:
    """With no parcel between them the pads close to the stroke's end and close() raises, giving the openings."""
    arms = SimArms(world, "friction")
    p = DEFAULT_PARCEL
    absent = add_parcel(world, (p.length_m, p.width_m, p.height_m), p.mass_kg, (1.5, 0.0, 0.5 * p.height_m))
    _approach(arms, (0.25, 0.0, -world.spec.stand_height_m + 0.5 * p.height_m))
    with pytest.raises(GraspError) as info:
        arms.parcel = absent
        arms.close(contact_opening_m(p))
    assert min(info.value.details["openings_m"].values()) > 0.035


def test_pads_moved_together_centre_the_parcel_where_asked(world: SimWorld) -> None:
    """A parcel 8 mm off-centre is clamped at y = 0; let go on the ground, the pads push it to y = −10 mm."""
    p = DEFAULT_PARCEL
    base = world.base_state()
    body = add_parcel(world, (p.length_m, p.width_m, p.height_m), p.mass_kg, (0.25, 0.008, 0.5 * p.height_m))
    world.step(200)
    centre, _ = parcel_pose(world, body)
    arms = SimArms(world, "friction")
    _approach(arms, to_base(base.position_m, base.orientation_xyzw, centre))
    arms.parcel = body
    arms.close(contact_opening_m(p))
    clamped = to_base(base.position_m, base.orientation_xyzw, parcel_pose(world, body)[0])
    assert clamped[1] == pytest.approx(0.0, abs=0.002)
    arms.release()
    arms.centre(contact_opening_m(p), -0.01)
    arms.release()
    moved, orientation = parcel_pose(world, body)
    assert to_base(base.position_m, base.orientation_xyzw, moved)[1] == pytest.approx(-0.01, abs=0.002)
    assert tilt_rad(orientation) < 0.02
