"""The clamp in real pybullet, worked by the arms node on the in-process stack: a friction grip lifts a parcel
clear of the ground; closing on nothing is caught; moving the pads together centres the parcel."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from mulebot.apps.lockstep import LockstepStack
from mulebot.robot.names import ARM_JOINTS
from mulebot.services.arms.clearance import standing_scene
from mulebot.services.arms.errors import GraspError
from mulebot.services.arms.grasp import CONTACT_TOLERANCE_M, contact_opening_m
from mulebot.services.arms.transfer import TransferPlan, plan_transfer
from mulebot.services.mission.frames import tilt_rad, to_base
from mulebot.services.mission.ports import Vec3
from mulebot.services.mission.remote import BusArms, BusWorld
from mulebot.services.mission.scenario import DEFAULT_PARCEL, make_scenario
from mulebot.sim.scene import ParcelBody, add_parcel, pad_forces_n, parcel_pose

pytestmark = pytest.mark.sim

Stage = tuple[LockstepStack, BusWorld]


@pytest.fixture
def stage() -> Iterator[Stage]:
    """The in-process stack (sim, gait, IK, arms nodes), the robot standing, and a mission's world on it."""
    with LockstepStack("mule1") as stack:
        world = stack.bus_world("armsim")
        world.stand()
        world.settle(0.3)
        yield stack, world


def _parcel(stage: Stage, centre_y_m: float, centre_x_m: float = 0.25) -> tuple[ParcelBody, Vec3]:
    """The default parcel on the ground, settled: its body and its centre in the base frame."""
    stack, world = stage
    p = DEFAULT_PARCEL
    size = (p.length_m, p.width_m, p.height_m)
    body = add_parcel(stack.world, size, p.mass_kg, (centre_x_m, centre_y_m, 0.5 * p.height_m))
    world.settle(0.2)
    return body, _in_base(stack, parcel_pose(stack.world, body)[0])


def _in_base(stack: LockstepStack, point_m: Vec3) -> Vec3:
    base = stack.world.base_state()
    return to_base(base.position_m, base.orientation_xyzw, point_m)


def _approach(arms: BusArms, pick: Vec3) -> TransferPlan:
    """Plan the ground-to-platform transfer and bring the open pads beside the parcel, through the arms node."""
    plan = plan_transfer(DEFAULT_PARCEL, pick, make_scenario(0).platform_goal_in_base_m(), standing_scene())
    arms.move_joints({n: plan.joints[plan.waypoints[0]][n] for n in ARM_JOINTS})
    grasp = plan.waypoints.index("grasp")
    for before, after in zip(plan.waypoints[:grasp], plan.waypoints[1 : grasp + 1], strict=True):
        arms.follow(plan, before, after, 0.0)
    return plan


def test_grip_lifts_the_parcel_clear_of_the_ground(stage: Stage) -> None:
    """Pads squeeze a 0.5 kg parcel at over 25 N each and the lift raises it 4+ cm, upright, still held."""
    stack, world = stage
    p = DEFAULT_PARCEL
    body, pick = _parcel(stage, 0.0)
    resting_z_m = parcel_pose(stack.world, body)[0][2]
    plan = _approach(world.arms, pick)
    contact = contact_opening_m(p)
    openings = world.arms.close(contact)
    assert sum(openings.values()) == pytest.approx(2 * contact, abs=0.004)
    assert min(pad_forces_n(stack.world, body).values()) > 25.0
    world.arms.follow(plan, "grasp", "lift", p.mass_kg)
    world.arms.hold(0.5)
    lifted, orientation = parcel_pose(stack.world, body)
    assert lifted[2] - resting_z_m >= 0.04
    assert tilt_rad(orientation) < 0.1
    assert sum(world.arms.openings_m().values()) - 2 * contact <= 2 * CONTACT_TOLERANCE_M  # no slip: still held


def test_closing_on_nothing_is_a_grasp_error(stage: Stage) -> None:
    """With no parcel between them the pads close to the stroke's end and close() raises, giving the openings."""
    stack, world = stage
    p = DEFAULT_PARCEL
    _parcel(stage, 0.0, centre_x_m=1.5)  # far out of reach
    _approach(world.arms, (0.25, 0.0, -stack.world.spec.stand_height_m + 0.5 * p.height_m))
    with pytest.raises(GraspError) as info:
        world.arms.close(contact_opening_m(p))
    assert min(info.value.details["openings_m"].values()) > 0.035


def test_pads_moved_together_centre_the_parcel_where_asked(stage: Stage) -> None:
    """A parcel 8 mm off-centre is clamped at y = 0; let go on the ground, the pads push it to y = −10 mm."""
    stack, world = stage
    p = DEFAULT_PARCEL
    body, pick = _parcel(stage, 0.008)
    _approach(world.arms, pick)
    world.arms.close(contact_opening_m(p))
    assert _in_base(stack, parcel_pose(stack.world, body)[0])[1] == pytest.approx(0.0, abs=0.002)
    world.arms.release()
    world.arms.centre(contact_opening_m(p), -0.01)
    world.arms.release()
    moved, orientation = parcel_pose(stack.world, body)
    assert _in_base(stack, moved)[1] == pytest.approx(-0.01, abs=0.002)
    assert tilt_rad(orientation) < 0.02
