"""World-frame geometry of a measured instant: feet and CoM from the base pose and the joint angles."""

from __future__ import annotations

from collections.abc import Mapping

from mulebot.robot.kinematics import foot_in_base_m
from mulebot.robot.names import LEGS, LegName, leg_joints
from mulebot.robot.rotations import rotate
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.services.gait.com import com_in_base_m

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def to_world(position_m: Vec3, orientation_xyzw: Quat, point_in_base_m: Vec3) -> Vec3:
    """A base-frame point in the world frame: p + R v."""
    rx, ry, rz = rotate(orientation_xyzw, point_in_base_m)
    return (position_m[0] + rx, position_m[1] + ry, position_m[2] + rz)


def feet_in_base(joints_rad: Mapping[str, float], spec: RobotSpec = DEFAULT_SPEC) -> dict[LegName, Vec3]:
    """Foot centres in the base frame from measured hip and knee angles."""
    feet: dict[LegName, Vec3] = {}
    for leg in LEGS:
        hip, knee = leg_joints(leg)
        feet[leg] = foot_in_base_m(leg, joints_rad[hip], joints_rad[knee], spec)
    return feet


def feet_and_com_in_world(
    position_m: Vec3, orientation_xyzw: Quat, joints_rad: Mapping[str, float], spec: RobotSpec = DEFAULT_SPEC
) -> tuple[dict[LegName, Vec3], Vec3]:
    """Foot centres and the whole robot's CoM in the world frame."""
    feet = {leg: to_world(position_m, orientation_xyzw, p) for leg, p in feet_in_base(joints_rad, spec).items()}
    com = to_world(position_m, orientation_xyzw, com_in_base_m(joints_rad, spec))
    return feet, com
