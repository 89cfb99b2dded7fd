"""Pure: every link's pose from joint positions, by walking the kinematic tree of :mod:`mulebot.robot.model`.

The analytic limb kinematics (:mod:`mulebot.robot.kinematics`) answer for feet and tools; this answers for
every link (for the CoM and for visualisation). A test checks the two agree.
"""

from __future__ import annotations

from collections.abc import Mapping

from mulebot.errors import KinematicsError
from mulebot.robot.model import Joint, RobotModel, build_model
from mulebot.robot.rotations import IDENTITY, Quat, Vec3, axis_angle, compose

Pose = tuple[Vec3, Quat]


def joint_transform(joint: Joint, position: float) -> Pose:
    """Pose of ``joint``'s child link in its parent link at ``position`` (rad, or m for prismatic)."""
    if joint.kind == "revolute":
        return joint.origin_m, axis_angle(joint.axis, position)
    if joint.kind == "prismatic":
        (ox, oy, oz), (ax, ay, az) = joint.origin_m, joint.axis
        return (ox + ax * position, oy + ay * position, oz + az * position), IDENTITY
    return joint.origin_m, IDENTITY


def require_joints(joints: Mapping[str, float], model: RobotModel) -> None:
    """Raise unless every moving joint of ``model`` has a position: no silent zeros."""
    missing = [j.name for j in model.joints if j.kind != "fixed" and j.name not in joints]
    if missing:
        raise KinematicsError(f"joint positions missing for {missing}", missing=missing)


def link_poses_in_base(joints: Mapping[str, float], model: RobotModel | None = None) -> dict[str, Pose]:
    """Pose (position m, quaternion xyzw) of every link in ``base_link``'s frame."""
    tree = model or build_model()
    require_joints(joints, tree)
    poses: dict[str, Pose] = {"base_link": ((0.0, 0.0, 0.0), IDENTITY)}
    for joint in tree.joints:  # build_model lists every parent before its children
        poses[joint.child] = compose(poses[joint.parent], joint_transform(joint, joints.get(joint.name, 0.0)))
    return poses
