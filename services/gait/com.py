"""The gait's view of the centre of mass: :func:`mulebot.robot.mass.com_in_base_m` for partial joint sets, the stand's
CoM x where the feet are centred, and how far the CoM moves per metre one foot moves."""

from __future__ import annotations

import math
from collections.abc import Mapping
from functools import lru_cache

from mulebot.errors import NonFiniteInputError, UnknownNameError
from mulebot.robot.kinematics import leg_ik
from mulebot.robot.mass import com_in_base_m as robot_com_in_base_m
from mulebot.robot.model import build_model
from mulebot.robot.names import ALL_JOINTS, LEGS
from mulebot.robot.pose import safe_stand_targets
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec

Vec3 = tuple[float, float, float]


def com_in_base_m(joints_rad: Mapping[str, float], spec: RobotSpec = DEFAULT_SPEC) -> Vec3:
    """The whole robot's centre of mass in the base frame (m); joints not given (e.g. the grippers) sit at zero."""
    unknown = sorted(set(joints_rad) - set(ALL_JOINTS))
    if unknown:
        raise UnknownNameError(f"unknown joint names {unknown}", names=unknown, valid=list(ALL_JOINTS))
    if not all(math.isfinite(v) for v in joints_rad.values()):
        raise NonFiniteInputError("joint angles must be finite")
    return robot_com_in_base_m(dict.fromkeys(ALL_JOINTS, 0.0) | dict(joints_rad), build_model(spec))


def stand_com_x_m(spec: RobotSpec = DEFAULT_SPEC) -> float:
    """CoM x (m, base frame) in the nominal stand with the arms stowed: where the gait centres the feet."""
    return com_in_base_m(safe_stand_targets(spec), spec)[0]


@lru_cache(maxsize=8)
def com_x_per_foot_x(spec: RobotSpec = DEFAULT_SPEC) -> float:
    """How far (m) the CoM moves in x per metre one foot moves in x near the stand (the leg's mass share)."""
    stand = safe_stand_targets(spec)
    step_m = 0.01
    hx, hy, _ = spec.hip_in_base_m(LEGS[0])
    moved = dict(stand) | leg_ik(LEGS[0], (hx + step_m, hy, spec.stance.foot_z_in_base_m), spec=spec).joints()
    return (com_in_base_m(moved, spec)[0] - com_in_base_m(stand, spec)[0]) / step_m
