"""World ↔ base-frame helpers and the parcel's pose report (pure)."""

from __future__ import annotations

import math
from typing import Any

from mulebot.robot.rotations import Quat, Vec3, quat_conjugate, rotate


def to_base(base_position_m: Vec3, base_orientation_xyzw: Quat, point_world_m: Vec3) -> Vec3:
    """A world point in the base frame: Rᵀ (p − b)."""
    offset = (
        point_world_m[0] - base_position_m[0],
        point_world_m[1] - base_position_m[1],
        point_world_m[2] - base_position_m[2],
    )
    return rotate(quat_conjugate(base_orientation_xyzw), offset)


def tilt_rad(orientation_xyzw: Quat) -> float:
    """Angle (rad) between a body's z axis and the world's z axis: 0 when upright."""
    x, y, _, _ = orientation_xyzw
    cos_tilt = 1.0 - 2.0 * (x * x + y * y)  # the zz entry of the rotation matrix
    return math.acos(max(-1.0, min(1.0, cos_tilt)))


def parcel_report(position_m: Vec3, orientation_xyzw: Quat, goal_m: Vec3) -> dict[str, Any]:
    """The parcel's final pose against its goal: position, goal, distance, horizontal distance, tilt."""
    return {
        "position_m": [round(c, 4) for c in position_m],
        "goal_m": [round(c, 4) for c in goal_m],
        "error_m": round(math.dist(position_m, goal_m), 4),
        "horizontal_error_m": round(math.hypot(position_m[0] - goal_m[0], position_m[1] - goal_m[1]), 4),
        "tilt_rad": round(tilt_rad(orientation_xyzw), 4),
    }
