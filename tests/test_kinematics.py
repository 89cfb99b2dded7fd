"""Pure properties of the analytic kinematics: round trips, branches, limits and typed errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mulebot.errors import (
    JointLimitError,
    KinematicsError,
    NonFiniteInputError,
    OutOfPlaneError,
    UnknownNameError,
    UnreachableTargetError,
)
from mulebot.robot.kinematics import (
    BranchChoice,
    IkStatus,
    arm_ik,
    arm_ik_batch,
    feet_in_base_m_batch,
    foot_in_base_m,
    frames_in_base,
    leg_ik,
    leg_ik_batch,
    tool_in_base,
    tool_in_base_batch,
)
from mulebot.robot.names import ARMS, LEGS, LegName, arm_joints, leg_joints
from mulebot.robot.spec import DEFAULT_SPEC

LEG = DEFAULT_SPEC.leg
ARM = DEFAULT_SPEC.arm
TOL_M = 1e-9

legs = st.sampled_from(LEGS)
arms = st.sampled_from(ARMS)
hip = st.floats(LEG.hip_limit.lower, LEG.hip_limit.upper)
knee = st.floats(LEG.knee_limit.lower, LEG.knee_limit.upper)


def _arm_angle(limit_lower: float, limit_upper: float) -> st.SearchStrategy[float]:
    return st.floats(limit_lower, limit_upper)


@settings(max_examples=2000, deadline=None)
@given(legs, hip, knee)
def test_leg_ik_round_trip_both_branches(leg: str, hip_rad: float, knee_rad: float) -> None:
    """FK → IK (requesting the branch the angles lie on) → FK reproduces the foot within 1e-9 m."""
    foot = foot_in_base_m(leg, hip_rad, knee_rad)  # type: ignore[arg-type]
    branch = "forward" if knee_rad >= 0 else "backward"
    solution = leg_ik(leg, foot, BranchChoice(branch))  # type: ignore[arg-type]
    assert solution.branch == branch
    assert math.dist(foot_in_base_m(leg, *solution.angles_rad), foot) <= TOL_M  # type: ignore[arg-type]
    assert abs(math.remainder(solution.angles_rad[0] - hip_rad, math.tau)) < 1e-6 or abs(knee_rad) < 1e-4


@settings(max_examples=1000, deadline=None)
@given(legs, st.floats(0.0, 1.0), st.floats(-math.pi, math.pi), st.sampled_from(["forward", "backward"]))
def test_leg_ik_over_workspace(leg: str, radius_fraction: float, angle: float, branch: str) -> None:
    """Any target in the reachable annulus solves on each branch within limits, or says which limit it breaks."""
    r_min, r_max = LEG.thigh_length_m - LEG.shank_length_m, LEG.thigh_length_m + LEG.shank_length_m
    r = r_min + radius_fraction * (r_max - r_min)
    hx, hy, hz = DEFAULT_SPEC.hip_in_base_m(leg)  # type: ignore[arg-type]
    target = (hx + r * math.sin(angle), hy, hz - r * math.cos(angle))
    try:
        solution = leg_ik(leg, target, BranchChoice(branch))  # type: ignore[arg-type]
    except JointLimitError as exc:
        assert exc.details["excess_rad"] > 0.0
        return
    assert math.dist(foot_in_base_m(leg, *solution.angles_rad), target) <= TOL_M  # type: ignore[arg-type]
    lo_hi = [(LEG.hip_limit.lower, LEG.hip_limit.upper), (LEG.knee_limit.lower, LEG.knee_limit.upper)]
    assert all(lo <= a <= hi for a, (lo, hi) in zip(solution.angles_rad, lo_hi, strict=True))


@settings(max_examples=2000, deadline=None)
@given(
    arms,
    _arm_angle(ARM.shoulder_limit.lower, ARM.shoulder_limit.upper),
    _arm_angle(ARM.elbow_limit.lower, ARM.elbow_limit.upper),
    _arm_angle(ARM.wrist_limit.lower, ARM.wrist_limit.upper),
)
def test_arm_ik_round_trip_both_branches(arm: str, q1: float, q2: float, q3: float) -> None:
    """Arm FK → IK with the same pitch and branch → FK reproduces the tool within 1e-9 m and the pitch."""
    tool, pitch = tool_in_base(arm, (q1, q2, q3))  # type: ignore[arg-type]
    branch = "up" if q2 >= 0 else "down"
    solution = arm_ik(arm, tool, pitch, BranchChoice(branch))  # type: ignore[arg-type]
    back, back_pitch = tool_in_base(arm, solution.angles_rad)  # type: ignore[arg-type]
    assert math.dist(back, tool) <= TOL_M
    assert abs(math.remainder(back_pitch - pitch, math.tau)) <= 1e-9


def test_nearest_branch_follows_current() -> None:
    """With no branch asked, the solution nearest the current angles wins."""
    leg: LegName = "left_front"
    foot = foot_in_base_m(leg, 0.2, -1.0)
    current = dict(zip(leg_joints(leg), (0.2, -1.0), strict=True))
    assert leg_ik(leg, foot, BranchChoice(current_rad=current)).branch == "backward"
    assert leg_ik(leg, foot).branch == "forward"


def test_default_arm_pitch_points_down() -> None:
    """Without a pitch, arm IK uses the documented default, π/2 (tool straight down)."""
    solution = arm_ik("left", (0.30, ARM.shoulder_y_m, -0.15))
    assert solution.pitch_rad == pytest.approx(ARM.default_tool_pitch_rad, abs=1e-12)
    assert math.isclose(ARM.default_tool_pitch_rad, math.pi / 2)


def test_unreachable_says_by_how_much() -> None:
    """A foot 0.1 m beyond full extension raises UnreachableTargetError with distance_m = 0.1."""
    hx, hy, hz = DEFAULT_SPEC.hip_in_base_m("right_rear")
    reach = LEG.thigh_length_m + LEG.shank_length_m
    with pytest.raises(UnreachableTargetError) as info:
        leg_ik("right_rear", (hx, hy, hz - reach - 0.1))
    assert info.value.details["distance_m"] == pytest.approx(0.1)
    assert info.value.details["leg"] == "right_rear"
    assert info.value.to_dict()["error"] == "unreachable"


def test_too_close_is_unreachable() -> None:
    """A foot at the hip is inside the inner reach circle."""
    with pytest.raises(UnreachableTargetError) as info:
        leg_ik("left_front", DEFAULT_SPEC.hip_in_base_m("left_front"))
    assert info.value.details["distance_m"] == pytest.approx(LEG.thigh_length_m - LEG.shank_length_m)


def test_out_of_plane_says_by_how_much() -> None:
    """A foot 2 cm off the leg plane raises OutOfPlaneError with distance_m = 0.02."""
    hx, hy, _ = DEFAULT_SPEC.hip_in_base_m("left_front")
    with pytest.raises(OutOfPlaneError) as info:
        leg_ik("left_front", (hx, hy + 0.02, -0.16))
    assert info.value.details["distance_m"] == pytest.approx(0.02)


def test_joint_limit_says_which_and_how_much() -> None:
    """A foot that needs the knee folded past 150° raises JointLimitError naming the knee."""
    hx, hy, hz = DEFAULT_SPEC.hip_in_base_m("left_front")
    with pytest.raises(JointLimitError) as info:
        leg_ik("left_front", (hx, hy, hz - 0.05), BranchChoice("forward"))
    assert info.value.details["joint"] == "left_front_knee"
    assert info.value.details["excess_rad"] > 0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input(bad: float) -> None:
    """NaN and infinities in targets, pitches or current angles raise NonFiniteInputError."""
    with pytest.raises(NonFiniteInputError):
        leg_ik("left_front", (bad, 0.1038, -0.16))
    with pytest.raises(NonFiniteInputError):
        arm_ik("left", (0.3, 0.125, -0.1), pitch_rad=bad)
    with pytest.raises(NonFiniteInputError):
        leg_ik("left_front", (0.1016, 0.1038, -0.16), BranchChoice(current_rad={"left_front_hip": bad}))


def test_unknown_names() -> None:
    """Unknown legs, arms, branches and joint names raise typed errors listing the valid ones."""
    with pytest.raises(UnknownNameError) as info:
        leg_ik("middle", (0.0, 0.0, 0.0))  # type: ignore[arg-type]
    assert "left_front" in info.value.details["valid"]
    with pytest.raises(UnknownNameError):
        arm_ik("third", (0.0, 0.0, 0.0))  # type: ignore[arg-type]
    with pytest.raises(KinematicsError):
        leg_ik("left_front", (0.1016, 0.1038, -0.16), BranchChoice("sideways"))  # type: ignore[arg-type]
    with pytest.raises(UnknownNameError):
        frames_in_base({"left_front_hipp": 0.0})


def test_frames_need_whole_limbs() -> None:
    """FK of a limb with a joint missing is an error, not a silent zero."""
    with pytest.raises(KinematicsError) as info:
        frames_in_base({"left_front_hip": 0.1})
    assert info.value.details["missing"] == ["left_front_knee"]


def test_batch_matches_scalar() -> None:
    """Batch leg and arm IK/FK agree with the scalar forms item by item, statuses included."""
    rng = np.random.default_rng(7)
    leg: LegName = "right_front"
    hx, hy, hz = DEFAULT_SPEC.hip_in_base_m(leg)
    feet = np.column_stack([hx + rng.uniform(-0.25, 0.25, 500), np.full(500, hy), hz + rng.uniform(-0.25, 0.1, 500)])
    feet[0, 1] += 0.05  # out of plane
    feet[1, 0] = np.nan
    batch = leg_ik_batch(leg, feet)
    for i, foot in enumerate(feet):
        try:
            solution = leg_ik(leg, tuple(foot))
        except KinematicsError as exc:
            assert IkStatus(batch.status[i]).code == exc.code
            continue
        assert batch.status[i] == IkStatus.OK
        np.testing.assert_allclose(batch.angles_rad[i], solution.angles_rad, atol=1e-12)
    ok = batch.ok
    back = feet_in_base_m_batch(leg, batch.angles_rad[ok, 0], batch.angles_rad[ok, 1])
    assert np.abs(back - feet[ok]).max() <= TOL_M

    angles = np.column_stack([rng.uniform(-2.5, 2.5, 300) for _ in range(3)])
    tools, pitches = tool_in_base_batch("left", angles)
    arm_batch = arm_ik_batch("left", tools, pitches)
    for i in range(300):
        expected, _ = tool_in_base("left", tuple(angles[i]))
        np.testing.assert_allclose(tools[i], expected, atol=1e-15)
        if arm_batch.status[i] == IkStatus.OK:
            back_tool, _ = tool_in_base("left", tuple(arm_batch.angles_rad[i]))
            assert math.dist(back_tool, expected) <= TOL_M


def test_report_stance_is_knee_forward() -> None:
    """The report's stance (hip -39.5°, knee 88.23°) has the foot below the hip and the knee ahead of it."""
    hip_rad, knee_rad = math.radians(-39.5), math.radians(88.23)
    x, _, z = foot_in_base_m("left_front", hip_rad, knee_rad)
    hx, _, _ = DEFAULT_SPEC.hip_in_base_m("left_front")
    assert abs(x - hx) < 0.02 and z < -0.15
    assert leg_ik("left_front", (x, DEFAULT_SPEC.hip_in_base_m("left_front")[1], z)).branch == "forward"


def test_joint_names_contract() -> None:
    """Joint names follow the public contract."""
    assert leg_joints("left_front") == ("left_front_hip", "left_front_knee")
    assert arm_joints("right") == ("right_arm_shoulder", "right_arm_elbow", "right_arm_wrist")
