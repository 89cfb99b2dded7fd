"""Clamp geometry, grip force, clearance and pick-and-place planning (pure: no sim)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from mulebot.errors import ConfigError
from mulebot.robot.kinematics import leg_ik, tool_in_base_batch
from mulebot.robot.names import LEGS, arm_joints
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.services.arms.clearance import (
    ARM_MARGIN_M,
    MARGIN_M,
    Box,
    arm_gaps_m,
    legs_only,
    measured_scene,
    rectangle_gaps_m,
    standing_scene,
)
from mulebot.services.arms.errors import GraspError
from mulebot.services.arms.grasp import (
    Parcel,
    centring_limit_m,
    centring_openings_m,
    contact_opening_m,
    pad_centre_offset_m,
    parcel_centre_y_m,
    required_squeeze_n,
    tool_for_pad_centre,
)
from mulebot.services.arms.parcel_gaps import carry_gaps_m, parcel_outline_m
from mulebot.services.arms.payload import payload_com_shift, payload_mass_from_torques_kg
from mulebot.services.arms.transfer import TransferPlan, plan_transfer
from mulebot.services.mission.scenario import DEFAULT_PARCEL

GROUND_Z = -DEFAULT_SPEC.stand_height_m
PLATFORM_Z = DEFAULT_SPEC.platform_top_z_m


def test_contact_opening_matches_the_pad_geometry() -> None:
    """A 0.20 m parcel is touched at 0.02 m of stroke; too wide or too narrow parcels are refused with the range."""
    assert contact_opening_m(Parcel(width_m=0.20)) == pytest.approx(0.02)
    for width in (0.25, 0.15):
        with pytest.raises(GraspError) as info:
            contact_opening_m(Parcel(width_m=width))
        assert info.value.details["min_width_m"] == pytest.approx(0.16)
        assert info.value.details["max_width_m"] == pytest.approx(0.24)


def test_required_squeeze_and_its_limit() -> None:
    """0.5 kg at μ = 0.4 needs 2 × 6.1 N per pad; 3 kg would need more than the 30 N gripper and is refused."""
    assert required_squeeze_n(Parcel(mass_kg=0.5), 0.4) == pytest.approx(2.0 * 0.5 * 9.81 / 0.8)
    with pytest.raises(GraspError) as info:
        required_squeeze_n(Parcel(mass_kg=3.0), 0.4)
    assert info.value.details["effort_n"] == 30.0


def test_pad_centre_sits_half_a_pad_back_along_the_hand() -> None:
    """Pointing down the pad centre is 0.02 m above the tool; tool_for_pad_centre inverts it in the arm plane."""
    assert pad_centre_offset_m(math.pi / 2) == pytest.approx((0.0, 0.02))
    tool = tool_for_pad_centre("right", (0.3, -0.1), math.pi / 2)
    assert tool == pytest.approx((0.3, -0.125, -0.12))


def test_centring_openings_put_the_parcel_where_asked() -> None:
    """Openings contact ∓ y put the centre at y (and back); the limit keeps off the links and in the stroke."""
    contact = contact_opening_m(DEFAULT_PARCEL)
    openings = centring_openings_m(contact, 0.012)
    assert openings == pytest.approx({"left": contact - 0.012, "right": contact + 0.012})
    assert parcel_centre_y_m(openings["left"], openings["right"]) == pytest.approx(0.012)
    with pytest.raises(GraspError) as info:
        centring_openings_m(contact, 0.025)
    assert info.value.details["centre_y_m"] == 0.025
    assert centring_limit_m(DEFAULT_PARCEL) == pytest.approx(0.115 - 0.1 - 0.003)  # the arm links
    assert centring_limit_m(Parcel(width_m=0.17)) == pytest.approx(0.04 - 0.035 - 0.003)  # the stroke


def _stand_angles(foot_dx_m: float = 0.0) -> dict[str, float]:
    angles: dict[str, float] = {}
    for leg in LEGS:
        hip = DEFAULT_SPEC.hip_in_base_m(leg)
        foot = (hip[0] + foot_dx_m, hip[1], DEFAULT_SPEC.stance.foot_z_in_base_m)
        angles.update(leg_ik(leg, foot).joints())
    return angles


def test_measured_scene_follows_the_legs() -> None:
    """At the stand's joints it is the standing scene; feet set forward move the knees forward; gaps refused."""
    assert measured_scene(_stand_angles()) == standing_scene()
    nominal = {b.name: b for b in standing_scene().robot_parts}
    moved = {b.name: b for b in measured_scene(_stand_angles(0.02)).robot_parts}
    assert moved["left_front_thigh"].x_m[1] > nominal["left_front_thigh"].x_m[1] + 0.01
    legs = {b.name for b in legs_only(standing_scene()).robot_parts}
    assert legs == {name for name in nominal if name.endswith(("thigh", "shank"))}
    with pytest.raises(ConfigError):
        measured_scene({"left_front_hip": 0.1})


def test_a_set_down_must_pass_the_knees_by_the_margin() -> None:
    """Set down 0.25 m ahead: it clears the nominal knees by the margin and is refused with the knees 1 cm forward."""
    pick = (0.0, 0.0, PLATFORM_Z + 0.5 * DEFAULT_PARCEL.height_m)
    top = GROUND_Z + 0.045
    place = (0.25, 0.0, top + 0.5 * DEFAULT_PARCEL.height_m)
    step = Box("doorstep", (0.19, 1.25), (-10.0, top))
    plan = plan_transfer(DEFAULT_PARCEL, pick, place, standing_scene().with_box(step))
    q = plan.segment("above_place", "place").path(np.linspace(0.0, 1.0, 200))[:, 0:3]
    assert carry_gaps_m(plan.clamp, q, legs_only(standing_scene()))[1].min() >= MARGIN_M
    with pytest.raises(GraspError):
        plan_transfer(DEFAULT_PARCEL, pick, place, measured_scene(_stand_angles(0.02)).with_box(step))


def test_rectangle_gaps_measure_distance_and_overlap() -> None:
    """A 2 cm square 5 cm above the body is 0.04 m clear; one inside the body has a negative gap."""
    scene = standing_scene()
    gaps = rectangle_gaps_m(scene, np.array([[0.0, 0.03 + 0.05 + 0.01 + 0.021], [0.0, 0.0]]), 0.01, 0.01, (-0.05, 0.05))
    assert gaps[0] == pytest.approx(0.05, abs=1e-9)
    assert gaps[1] < 0.0


def test_arm_gap_sees_the_ground_and_a_doorstep() -> None:
    """An arm pointing straight down reaches below the ground (negative gap); a doorstep box in front counts too."""
    down = np.array([[math.pi / 2, 0.0, 0.0]])
    assert arm_gaps_m(standing_scene(), "left", down)[0] < 0.0
    forward = np.array([[0.0, 0.0, 0.0]])
    scene = standing_scene().with_box(Box("doorstep", (0.3, 1.0), (-1.0, 0.04)))
    assert arm_gaps_m(standing_scene(), "left", forward)[0] > 0.1
    assert arm_gaps_m(scene, "left", forward)[0] < 0.0


@pytest.fixture(scope="module")
def ground_to_platform() -> TransferPlan:
    pick = (0.25, 0.0, GROUND_Z + 0.5 * DEFAULT_PARCEL.height_m)
    place = (0.0, 0.0, PLATFORM_Z + 0.5 * DEFAULT_PARCEL.height_m)
    return plan_transfer(DEFAULT_PARCEL, pick, place, standing_scene())


def test_transfer_plan_keeps_one_pitch_family_and_reaches_its_goals(ground_to_platform: TransferPlan) -> None:
    """Every waypoint has the grasp pitch unwrapped (the parcel never turns over) and the pads on the planned spots."""
    plan = ground_to_platform
    assert plan.waypoints[plan.waypoints.index("grasp") :][:2] == ("grasp", "lift")
    assert plan.waypoints[-2:] == ("above_place", "place")
    for name in plan.waypoints:
        left = np.array([[plan.joints[name][n] for n in arm_joints("left")]])
        right = np.array([[plan.joints[name][n] for n in arm_joints("right")]])
        np.testing.assert_allclose(left, right, atol=1e-12)  # the arms mirror each other
        tools, pitch = tool_in_base_batch("left", left)
        assert pitch[0] == pytest.approx(plan.pitch_rad, abs=1e-9)
        dx, dz = pad_centre_offset_m(plan.pitch_rad)
        assert (tools[0, 0] + dx, tools[0, 2] + dz) == pytest.approx(plan.pads_xz_m[name], abs=1e-9)
    grasp, place = plan.pads_xz_m["grasp"], plan.pads_xz_m["place"]
    ox, oz = plan.pad_offset_xz_m
    assert (grasp[0] - ox, grasp[1] - oz) == pytest.approx((0.25, GROUND_Z + 0.06))
    assert place[1] - oz == pytest.approx(PLATFORM_Z + 0.06 + 0.003)


def test_transfer_carry_clears_the_robot_and_the_ground(ground_to_platform: TransferPlan) -> None:
    """Sampled densely, the carried parcel clears every obstacle by the margin and the arms clear the ground."""
    plan = ground_to_platform
    scene = standing_scene()
    names = plan.waypoints[plan.waypoints.index("lift") : plan.waypoints.index("above_place") + 1]
    for before, after in itertools.pairwise(names):
        q = plan.segment(before, after, DEFAULT_PARCEL.mass_kg).path(np.linspace(0.0, 1.0, 400))[:, 0:3]
        outline = parcel_outline_m(plan.clamp, q)
        gaps = rectangle_gaps_m(scene, outline.reshape(-1, 2), 0.0, 0.0, (-0.1, 0.1))
        assert gaps.min() >= MARGIN_M - 0.002  # the grid check sees up to 1 cm between outline points
        assert arm_gaps_m(scene, "left", q).min() >= ARM_MARGIN_M - 0.002
    assert plan.clearance_m >= MARGIN_M


def test_a_low_parcel_cannot_be_carried_onto_the_platform() -> None:
    """An 8 cm parcel: the planner explains that no grasp pitch and pad spot works (the ±2.8 rad limits)."""
    low = Parcel(height_m=0.08)
    with pytest.raises(GraspError) as info:
        plan_transfer(low, (0.25, 0.0, GROUND_Z + 0.04), (0.0, 0.0, PLATFORM_Z + 0.04), standing_scene())
    assert "candidates_reaching" in info.value.details


def test_payload_com_shift_and_mass_estimate() -> None:
    """0.5 kg 0.1 m ahead of a 2 kg robot's CoM moves it 0.02 m; a torque change gives the mass back."""
    shift = payload_com_shift((0.0, 0.0, 0.0), 2.0, 0.5, (0.1, 0.0, 0.05))
    assert shift == pytest.approx((0.02, 0.0, 0.01))
    assert payload_com_shift((0.0, 0.0, 0.0), 2.0, 0.0, (1.0, 1.0, 1.0)) == (0.0, 0.0, 0.0)
    torque = 0.25 * 9.81 * 0.2
    assert payload_mass_from_torques_kg(0.3 + torque, 0.3, 0.2) == pytest.approx(0.5)
    with pytest.raises(ConfigError) as info:
        payload_mass_from_torques_kg(1.0, 0.0, 0.001)
    assert "lever" in str(info.value)
