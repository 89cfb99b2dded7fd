"""The simulator's reference poses: the nominal stand (legs) and the stowed arms.

Stand: each foot centre straight below its hip at ``spec.stance.foot_z_in_base_m``, solved by
:func:`mulebot.robot.kinematics.leg_ik` on its default (``forward``) knee branch.

Stowed arms, "folded up": the upper arm points straight up, the forearm straight back over the body,
the hand straight down, so shoulder = elbow = wrist = -π/2 (a negative pitch turns an arm upward).
With the default spec the tool (the arm's lowest point) sits about 0.04 m above the body top and 0.24 m
above the ground, the arm stays in its own plane (y = ±0.125 m, outboard of the leg planes at
y = ±0.1038 m) and above the hips, and it reaches back only to x ≈ -0.02 m (the rear hips are at
x = -0.10 m). ``tests/test_sim_world.py`` checks this with FK. The grippers open fully (0 m) at start
and keep their target when the watchdog acts.
"""

from __future__ import annotations

import math
from typing import Final

from mulebot.robot.kinematics import leg_ik
from mulebot.robot.names import ARMS, GRIPPER_JOINTS, LEGS, arm_joints
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec

STOWED_ARM_RAD: Final[tuple[float, float, float]] = (-0.5 * math.pi, -0.5 * math.pi, -0.5 * math.pi)
"""(shoulder, elbow, wrist) of a stowed arm, rad: upper arm up, forearm back, hand down."""

OPEN_GRIPPER_M: Final = 0.0
"""Gripper pad target at start and after a reset, m: fully open."""


def stand_leg_targets(spec: RobotSpec = DEFAULT_SPEC, foot_z_in_base_m: float | None = None) -> dict[str, float]:
    """Hip and knee angles (rad) by joint name that put every foot straight below its hip.

    At ``foot_z_in_base_m`` (default: the nominal stand's ``spec.stance.foot_z_in_base_m``); a higher
    value crouches. Raises the IK's typed errors for a height the legs cannot reach.
    """
    foot_z_m = spec.stance.foot_z_in_base_m if foot_z_in_base_m is None else foot_z_in_base_m
    targets: dict[str, float] = {}
    for leg in LEGS:
        hip_x_m, hip_y_m, _ = spec.hip_in_base_m(leg)
        targets.update(leg_ik(leg, (hip_x_m, hip_y_m, foot_z_m), spec=spec).joints())
    return targets


def stowed_arm_targets() -> dict[str, float]:
    """Shoulder, elbow and wrist angles (rad) of both stowed arms, by joint name."""
    return {name: angle for arm in ARMS for name, angle in zip(arm_joints(arm), STOWED_ARM_RAD, strict=True)}


def safe_stand_targets(spec: RobotSpec = DEFAULT_SPEC) -> dict[str, float]:
    """What the watchdog holds: the stand and the stowed arms (grippers are left out: they keep their grip)."""
    return stand_leg_targets(spec) | stowed_arm_targets()


def initial_targets(spec: RobotSpec = DEFAULT_SPEC) -> dict[str, float]:
    """Every joint's target after a reset: the safe stand plus open grippers."""
    return safe_stand_targets(spec) | dict.fromkeys(GRIPPER_JOINTS, OPEN_GRIPPER_M)
