"""Payload-aware balance: how a carried parcel moves the whole robot's centre of mass (pure).

The gait planner centres the feet under the CoM through ``PlannerConfig.com_x_m`` (``mulebot.services.gait``). With a
parcel on the platform or in the clamp, add :func:`payload_com_shift` to the robot's own CoM (from
``mulebot.services.gait.com.com_in_base_m`` at the current joints) and hand the sum's x to the planner. The mission
declares the parcel's mass; :func:`payload_mass_from_torques_kg` estimates it instead from the shoulder
torques the arms need to hold the clamp still.
"""

from __future__ import annotations

import math

from mulebot.errors import ConfigError
from mulebot.services.arms.limits import GRAVITY_M_S2

Vec3 = tuple[float, float, float]


def payload_com_shift(
    robot_com_in_base_m: Vec3, robot_mass_kg: float, payload_kg: float, payload_centre_in_base_m: Vec3
) -> Vec3:
    """The shift (m, base frame) of the whole-robot CoM when ``payload_kg`` sits with its CoM at the given point.

    Combined CoM = (M c + m p) / (M + m), so the shift is m (p − c) / (M + m). Raises :class:`ConfigError`
    for a non-positive robot mass, a negative payload or a non-finite input.
    """
    values = (*robot_com_in_base_m, robot_mass_kg, payload_kg, *payload_centre_in_base_m)
    if not all(math.isfinite(v) for v in values) or robot_mass_kg <= 0.0 or payload_kg < 0.0:
        raise ConfigError("payload_com_shift needs finite inputs, a positive robot mass and a payload >= 0 kg")
    share = payload_kg / (robot_mass_kg + payload_kg)
    return (
        share * (payload_centre_in_base_m[0] - robot_com_in_base_m[0]),
        share * (payload_centre_in_base_m[1] - robot_com_in_base_m[1]),
        share * (payload_centre_in_base_m[2] - robot_com_in_base_m[2]),
    )


def payload_mass_from_torques_kg(
    shoulder_torque_loaded_nm: float, shoulder_torque_empty_nm: float, lever_x_m: float, arms: int = 2
) -> float:
    """Estimated payload (kg) from the change in static shoulder torque per arm and the payload's lever arm.

    ``lever_x_m`` is the horizontal distance (m) from the shoulder axis to the payload's centre of mass. Each
    of ``arms`` arms carries its share, so m = arms · |Δτ| / (g · |lever|). Raises :class:`ConfigError` when the
    lever is under 1 cm (the torque says nothing about the mass then) or an input is not finite.
    """
    values = (shoulder_torque_loaded_nm, shoulder_torque_empty_nm, lever_x_m)
    if not all(math.isfinite(v) for v in values) or abs(lever_x_m) < 0.01 or arms < 1:
        raise ConfigError(
            "a mass estimate needs finite torques and a horizontal lever of at least 0.01 m", lever_x_m=lever_x_m
        )
    return arms * abs(shoulder_torque_loaded_nm - shoulder_torque_empty_nm) / (GRAVITY_M_S2 * abs(lever_x_m))
