"""Arm trajectories: limits at every sample, rest at both ends on the requested poses, continuity, typed errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mulebot.errors import ConfigError
from mulebot.robot.kinematics import BranchChoice, arm_ik, tool_in_base
from mulebot.robot.names import ARM_JOINTS, ARMS, ArmName, arm_joints
from mulebot.services.arms.errors import TrajectoryError
from mulebot.services.arms.limits import JointBounds, arm_joint_bounds, inertia_and_gravity
from mulebot.services.arms.trajectory import (
    PEAK_ACCELERATION,
    PEAK_SPEED,
    ToolGoal,
    Trajectory,
    joint_move,
    line_move,
    quintic,
)

SAMPLES = 2001
SLACK = 1.0 + 1e-9

angle = st.floats(-2.8, 2.8)
fraction = st.floats(0.1, 1.0)
payload = st.floats(0.0, 0.4)


def both_bounds(payload_kg: float, speed: float) -> tuple[JointBounds, ...]:
    return arm_joint_bounds("left", payload_kg, speed) + arm_joint_bounds("right", payload_kg, speed)


def check_profile(traj: Trajectory, bounds: tuple[JointBounds, ...], start: np.ndarray, goal: np.ndarray) -> None:
    """Sampled finite differences respect every bound; the ends are the poses, at rest; no jumps."""
    if traj.duration_s == 0.0:  # a zero-length move: it holds the pose
        np.testing.assert_allclose(traj.positions(np.array([0.0, 1.0]))[1], goal, atol=1e-9)
        np.testing.assert_allclose(start, goal, atol=1e-9)
        return
    t = np.linspace(0.0, traj.duration_s, SAMPLES)
    dt = t[1] - t[0]
    q = traj.positions(t)
    lower = np.array([b.lower_rad for b in bounds])
    upper = np.array([b.upper_rad for b in bounds])
    assert np.all(q >= lower - 1e-9) and np.all(q <= upper + 1e-9)
    speed = np.abs(np.diff(q, axis=0)) / dt
    acceleration = np.abs(np.diff(q, n=2, axis=0)) / dt**2
    assert np.all(speed <= np.array([b.velocity_rad_s for b in bounds]) * SLACK)
    assert np.all(acceleration <= np.array([b.acceleration_rad_s2 for b in bounds]) * SLACK)
    np.testing.assert_allclose(q[0], start, atol=1e-9)
    np.testing.assert_allclose(q[-1], goal, atol=1e-9)
    at_rest = traj.positions(np.array([0.0, 1e-4, traj.duration_s - 1e-4, traj.duration_s]))
    assert np.abs(at_rest[1] - at_rest[0]).max() <= 1e-6 and np.abs(at_rest[3] - at_rest[2]).max() <= 1e-6


def test_quintic_is_rest_to_rest_with_the_documented_peaks() -> None:
    """s(0) = 0, s(1) = 1, and the numeric peaks of ṡ and s̈ are 15/8 and 10/√3."""
    tau = np.linspace(0.0, 1.0, 200_001)
    s = quintic(tau)
    d = tau[1] - tau[0]
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    assert np.diff(s).max() / d == pytest.approx(PEAK_SPEED, rel=1e-6)
    assert np.abs(np.diff(s, n=2)).max() / d**2 == pytest.approx(PEAK_ACCELERATION, rel=1e-4)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(angle, min_size=12, max_size=12), payload, fraction)
def test_joint_move_respects_limits_and_rests_on_the_poses(
    values: list[float], payload_kg: float, speed: float
) -> None:
    """A random two-arm joint move: range, speed and acceleration hold at every sample; ends at rest on the poses."""
    bounds = both_bounds(payload_kg, speed)
    start = dict(zip(ARM_JOINTS, values[:6], strict=True))
    goal = dict(zip(ARM_JOINTS, values[6:], strict=True))
    segment = joint_move(start, goal, bounds)
    check_profile(Trajectory(segment.joint_names, (segment,)), bounds, np.array(values[:6]), np.array(values[6:]))


reach_x = st.floats(0.22, 0.30)
reach_z = st.floats(-0.13, 0.06)
pitch = st.floats(math.pi / 2 - 0.6, math.pi / 2 + 0.6)
tool_xz_pitch = st.tuples(reach_x, reach_z, pitch)
"""A tool pose in the arm's plane: x (m), z (m) and pitch (rad)."""


def tools(arm: ArmName, x: float, z: float) -> tuple[float, float, float]:
    return (x, 0.125 if arm == "left" else -0.125, z)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(tool_xz_pitch, tool_xz_pitch, payload, fraction)
def test_tool_line_is_straight_within_limits_and_synchronised(
    start_pose: tuple[float, float, float], goal_pose: tuple[float, float, float], payload_kg: float, speed: float
) -> None:
    """Both tools follow their straight lines together (a rigid clamp), within every joint bound, rest to rest."""
    (x0, z0, a0), (x1, z1, a1) = start_pose, goal_pose
    bounds = both_bounds(payload_kg, speed)
    start = {
        **arm_ik("left", tools("left", x0, z0), a0).joints(),
        **arm_ik("right", tools("right", x0, z0), a0).joints(),
    }
    goal: dict[ArmName, ToolGoal] = {arm: ToolGoal(tools(arm, x1, z1), a1) for arm in ARMS}
    segment = line_move(start, goal, bounds)
    traj = Trajectory(segment.joint_names, (segment,))
    q = traj.positions(np.linspace(0.0, traj.duration_s, 101))
    p0, p1 = np.array(tools("left", x0, z0)), np.array(tools("left", x1, z1))
    for row in q:
        left, _ = tool_in_base("left", (row[0], row[1], row[2]))
        right, _ = tool_in_base("right", (row[3], row[4], row[5]))
        offset = np.asarray(left) - p0
        along = p1 - p0
        off_line = offset - (offset @ along) / max(along @ along, 1e-18) * along
        assert np.linalg.norm(off_line) <= 1e-9
        assert np.asarray(left)[[0, 2]] == pytest.approx(np.asarray(right)[[0, 2]], abs=1e-12)
    end = np.array(
        [goal_angle for arm in ("left", "right") for goal_angle in arm_ik(arm, tools(arm, x1, z1), a1).angles_rad]
    )
    check_profile(traj, bounds, np.array([start[n] for n in ARM_JOINTS]), end)


def test_segments_chain_and_sample_across_joins() -> None:
    """A move then a line join without a gap; sampling crosses the join continuously."""
    bounds = arm_joint_bounds("left")
    start = dict(zip(arm_joints("left"), (-1.0, 1.5, 0.5), strict=True))
    via = arm_ik("left", (0.25, 0.125, 0.0), math.pi / 2, BranchChoice("up")).joints()
    first = joint_move(start, via, bounds)
    second = line_move(via, {"left": ToolGoal((0.25, 0.125, -0.1), math.pi / 2)}, bounds)
    traj = Trajectory(first.joint_names, (first, second))
    assert traj.duration_s == pytest.approx(first.duration_s + second.duration_s)
    check_profile(traj, bounds, np.array(first.start_rad), np.array(second.goal_rad))
    assert traj.at(first.duration_s) == pytest.approx(via, abs=1e-9)


def test_segments_that_do_not_join_are_refused() -> None:
    """Two segments with a gap between end and start raise a TrajectoryError that gives the gap."""
    bounds = arm_joint_bounds("left")
    names = arm_joints("left")
    a = joint_move(dict.fromkeys(names, 0.0), dict.fromkeys(names, 0.5), bounds)
    b = joint_move(dict.fromkeys(names, 0.4), dict.fromkeys(names, 0.0), bounds)
    with pytest.raises(TrajectoryError) as info:
        Trajectory(a.joint_names, (a, b))
    assert info.value.details["gap_rad"] == pytest.approx(0.1)


def test_unreachable_line_names_the_failure() -> None:
    """A line that leaves the workspace fails with where (s, point) and why (unreachable) in the details."""
    start = arm_ik("left", (0.25, 0.125, 0.0), math.pi / 2, BranchChoice("up")).joints()
    with pytest.raises(TrajectoryError) as info:
        line_move(start, {"left": ToolGoal((0.60, 0.125, 0.0), math.pi / 2)}, arm_joint_bounds("left"))
    assert info.value.details["error"] == "unreachable"
    assert 0.0 < info.value.details["s"] < 1.0


def test_bad_inputs_are_typed_errors() -> None:
    """Out-of-range goal, missing joint, non-finite start: each a TrajectoryError naming the problem."""
    bounds = arm_joint_bounds("left")
    names = arm_joints("left")
    zero = dict.fromkeys(names, 0.0)
    with pytest.raises(TrajectoryError) as info:
        joint_move(zero, {**zero, names[1]: 3.0}, bounds)
    assert info.value.details["joint"] == names[1]
    with pytest.raises(TrajectoryError) as info:
        joint_move({names[0]: 0.0}, zero, bounds)
    assert info.value.details["missing"] == list(names[1:])
    with pytest.raises(TrajectoryError):
        joint_move({**zero, names[0]: math.nan}, zero, bounds)


def test_acceleration_bound_follows_effort_gravity_and_inertia() -> None:
    """The bound equals fraction·(effort − gravity torque)/inertia, falls with payload, and refuses a too-heavy one."""
    light = arm_joint_bounds("left", 0.0, 1.0, 1.0)
    heavy = arm_joint_bounds("left", 0.3, 1.0, 1.0)
    (inertia, gravity), _, _ = inertia_and_gravity("left", 0.3)
    assert heavy[0].acceleration_rad_s2 == pytest.approx((3.0 - gravity) / inertia)
    assert all(h.acceleration_rad_s2 < lo.acceleration_rad_s2 for h, lo in zip(heavy, light, strict=True))
    with pytest.raises(ConfigError) as info:
        arm_joint_bounds("left", 5.0)
    assert info.value.details["joint"] == "left_arm_shoulder"
