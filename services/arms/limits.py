"""Per-joint bounds for arm trajectories: range and speed from the spec, acceleration from effort and inertia.

The spec gives each arm joint a range, a speed limit and an effort (torque) limit, but no acceleration
limit. We derive a conservative one. For joint ``j`` carrying the links distal to it (and a payload):

* ``I_j`` is the moment of inertia about the joint axis (+y) of every distal link (its own ``iyy`` plus
  ``m d²``, with ``d`` the distance from the joint to the link's centre of mass) and of the payload, a point
  mass at the pad centre. ``d`` is largest with the arm straight (triangle inequality), so the straight arm
  gives the largest ``I_j``.
* ``τ_g,j`` is the largest gravity torque about the joint: the straight arm held horizontal.
* ``a_j = fraction · (τ_max,j − τ_g,j) / I_j``: the torque left after holding the arm against gravity,
  spent on the worst-case inertia. ``fraction`` (default 0.5) covers what this single-joint view leaves out
  (coupling between joints, Coriolis terms, the controller's tracking error).

A payload is shared by two arms in a clamp: pass each arm's share. Velocity limits are the spec's times
``speed_fraction``; the same fraction scales the acceleration limits, so a slower plan is gentler too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from mulebot.errors import ConfigError
from mulebot.robot.model import build_model
from mulebot.robot.names import ArmName, arm_joints, tool_frame
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec

GRAVITY_M_S2 = 9.81
DEFAULT_SPEED_FRACTION = 0.5
DEFAULT_ACCELERATION_FRACTION = 0.5


@dataclass(frozen=True)
class JointBounds:
    """Range (rad), speed (rad/s) and acceleration (rad/s²) bounds of one joint."""

    name: str
    lower_rad: float
    upper_rad: float
    velocity_rad_s: float
    acceleration_rad_s2: float


@lru_cache(maxsize=16)
def _distal_masses(arm: ArmName, spec: RobotSpec) -> tuple[tuple[str, float, float, float], ...]:
    """(link, mass kg, own iyy kg·m², COM distance from the shoulder along the straight arm m), shoulder outward."""
    model = build_model(spec)
    links = {link.name: link for link in model.links}
    names = (f"{arm}_arm_upper", f"{arm}_arm_forearm", f"{arm}_arm_hand", tool_frame(arm), f"{arm}_arm_pad")
    offsets = (0.0, spec.arm.upper_length_m, spec.arm.upper_length_m + spec.arm.forearm_length_m)
    tool_x = offsets[2] + spec.arm.hand_length_m
    frame_x = (*offsets, tool_x, tool_x)
    return tuple(
        (name, links[name].mass_kg, links[name].inertia_kg_m2[1], x + links[name].com_m[0])
        for name, x in zip(names, frame_x, strict=True)
    )


def pad_centre_from_shoulder_m(arm: ArmName, spec: RobotSpec = DEFAULT_SPEC) -> float:
    """Distance from the shoulder to the pad's centre along the straight arm, m."""
    return _distal_masses(arm, spec)[-1][3]


def inertia_and_gravity(
    arm: ArmName, payload_kg: float = 0.0, spec: RobotSpec = DEFAULT_SPEC
) -> tuple[tuple[float, float], ...]:
    """(worst-case inertia kg·m², worst-case gravity torque N·m) about the shoulder, elbow and wrist."""
    masses = _distal_masses(arm, spec)
    pad_x = masses[-1][3]
    joint_x = (0.0, spec.arm.upper_length_m, spec.arm.upper_length_m + spec.arm.forearm_length_m)
    out = []
    for index, x0 in enumerate(joint_x):
        distal = masses[index:]  # the links beyond joint ``index`` (tool and pad ride on the hand)
        inertia = sum(iyy + m * (x - x0) ** 2 for _, m, iyy, x in distal) + payload_kg * (pad_x - x0) ** 2
        torque = GRAVITY_M_S2 * (sum(m * abs(x - x0) for _, m, _, x in distal) + payload_kg * abs(pad_x - x0))
        out.append((inertia, torque))
    return tuple(out)


def arm_joint_bounds(
    arm: ArmName,
    payload_kg: float = 0.0,
    speed_fraction: float = DEFAULT_SPEED_FRACTION,
    acceleration_fraction: float = DEFAULT_ACCELERATION_FRACTION,
    spec: RobotSpec = DEFAULT_SPEC,
) -> tuple[JointBounds, JointBounds, JointBounds]:
    """Bounds of ``arm``'s (shoulder, elbow, wrist) carrying ``payload_kg`` at its pad (see the module doc).

    Raises :class:`ConfigError` for fractions outside (0, 1], a negative or non-finite payload, or a payload
    so heavy that a joint's effort cannot hold the straight arm against gravity.
    """
    for label, value in (("speed_fraction", speed_fraction), ("acceleration_fraction", acceleration_fraction)):
        if not (math.isfinite(value) and 0.0 < value <= 1.0):
            raise ConfigError(f"{label} must be in (0, 1], got {value!r}", **{label: value})
    if not (math.isfinite(payload_kg) and payload_kg >= 0.0):
        raise ConfigError(f"payload must be a finite mass >= 0 kg, got {payload_kg!r}", payload_kg=payload_kg)
    a = spec.arm
    bounds = []
    for name, limit, (inertia, gravity) in zip(
        arm_joints(arm),
        (a.shoulder_limit, a.elbow_limit, a.wrist_limit),
        inertia_and_gravity(arm, payload_kg, spec),
        strict=True,
    ):
        spare = limit.effort - gravity
        if spare <= 0.0:
            raise ConfigError(
                f"{name}: effort {limit.effort} N·m cannot hold {payload_kg} kg (gravity torque {gravity:.3f} N·m)",
                joint=name,
                payload_kg=payload_kg,
                gravity_torque_nm=gravity,
            )
        acceleration = acceleration_fraction * speed_fraction * spare / inertia
        bounds.append(JointBounds(name, limit.lower, limit.upper, speed_fraction * limit.velocity, acceleration))
    return bounds[0], bounds[1], bounds[2]
