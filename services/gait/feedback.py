"""Feedback from the base estimate (IMU attitude, heading, velocity) for the gait planner: pure step functions.

* Leveling: PI on roll and pitch errors tilts the planned ground plane in the base frame, i.e. changes
  each leg's length (z) in proportion to its foot's x (pitch) and y (roll).
* Heading: the yaw reference integrates the commanded yaw rate; a P term on the heading error is added
  to the yaw rate that the stride differences between the left and right sides produce.
* Speed: a low-pass of the measured forward speed feeds the touchdown rule, and an integral trim (bounded
  to a fraction of the command) raises the stance speed to make up for slip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace


def clamp(value: float, limit: float) -> float:
    """``value`` limited to [-limit, limit]."""
    return max(-limit, min(limit, value))


def wrap_rad(angle_rad: float) -> float:
    """An angle mapped to [-π, π)."""
    return (angle_rad + math.pi) % math.tau - math.pi


@dataclass(frozen=True)
class BaseEstimate:
    """What the gait needs of the base state: attitude (rad), forward speed along the heading (m/s)."""

    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    forward_speed_m_s: float


@dataclass(frozen=True)
class FeedbackGains:
    """Gains and limits of the attitude, heading and speed loops."""

    level_kp: float = 0.1
    level_ki_per_s: float = 0.5
    level_limit_rad: float = 0.35
    heading_kp_per_s: float = 1.0
    yaw_correction_limit_rad_s: float = 1.0
    speed_ki_per_s: float = 0.0
    speed_trim_fraction: float = 0.3
    speed_filter_s: float = 0.25
    touchdown_kv_s: float = 0.0


@dataclass(frozen=True)
class FeedbackState:
    """Integrators and filters of the feedback loops."""

    roll_integral_rad: float = 0.0
    pitch_integral_rad: float = 0.0
    heading_ref_rad: float | None = None
    speed_trim_m_s: float = 0.0
    speed_filtered_m_s: float = 0.0


@dataclass(frozen=True)
class Corrections:
    """What the planner applies: ground-plane tilt (rad), yaw-rate correction (rad/s), speeds (m/s)."""

    plane_pitch_rad: float
    plane_roll_rad: float
    yaw_rate_correction_rad_s: float
    speed_trim_m_s: float
    measured_speed_m_s: float | None


def step_feedback(
    state: FeedbackState,
    base: BaseEstimate | None,
    pitch_cmd_rad: float,
    yaw_rate_cmd_rad_s: float,
    speed_cmd_m_s: float,
    walking: bool,
    dt_s: float,
    gains: FeedbackGains,
) -> tuple[FeedbackState, Corrections]:
    """One step of the loops. Without a base estimate nothing is corrected (open loop)."""
    if base is None:
        return state, Corrections(pitch_cmd_rad, 0.0, 0.0, state.speed_trim_m_s, None)
    e_pitch = base.pitch_rad - pitch_cmd_rad
    e_roll = base.roll_rad
    lim = gains.level_limit_rad
    pitch_i = clamp(state.pitch_integral_rad + gains.level_ki_per_s * e_pitch * dt_s, lim)
    roll_i = clamp(state.roll_integral_rad + gains.level_ki_per_s * e_roll * dt_s, lim)
    plane_pitch = pitch_cmd_rad - clamp(gains.level_kp * e_pitch + pitch_i, lim)
    plane_roll = -clamp(gains.level_kp * e_roll + roll_i, lim)

    ref = base.yaw_rad if state.heading_ref_rad is None or not walking else state.heading_ref_rad
    yaw_corr = clamp(gains.heading_kp_per_s * wrap_rad(ref - base.yaw_rad), gains.yaw_correction_limit_rad_s)
    next_ref = wrap_rad(ref + yaw_rate_cmd_rad_s * dt_s)

    alpha = min(1.0, dt_s / gains.speed_filter_s)
    speed = state.speed_filtered_m_s + alpha * (base.forward_speed_m_s - state.speed_filtered_m_s)
    trim = state.speed_trim_m_s
    if walking:
        limit = gains.speed_trim_fraction * abs(speed_cmd_m_s)
        trim = clamp(trim + gains.speed_ki_per_s * (speed_cmd_m_s - speed) * dt_s, limit)
    new_state = replace(
        state,
        roll_integral_rad=roll_i,
        pitch_integral_rad=pitch_i,
        heading_ref_rad=next_ref,
        speed_trim_m_s=trim,
        speed_filtered_m_s=speed,
    )
    return new_state, Corrections(plane_pitch, plane_roll, yaw_corr, trim, speed)
