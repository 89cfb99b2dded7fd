"""Feedback from the base estimate (IMU attitude, heading, velocity) for the gait planner: pure step functions.

* Leveling: PI on roll and pitch errors tilts the planned ground plane in the base frame, i.e. changes
  each leg's length (z) in proportion to its foot's x (pitch) and y (roll). The P gain is the gait's
  (``Gait.level_kp``): the crawl's three-foot support wants it, but in the trot it answers the rocking of
  every step, and with the delay of a base sample through the services to the joints it feeds that rocking;
  the integral alone holds a slope.
* Heading: the yaw reference integrates the commanded yaw rate; a PI on the heading error is added to the
  yaw rate that the stride differences between the left and right sides produce. The integral (bounded)
  takes out a steady yaw disturbance, which a P term alone leaves as a steady heading error: over a straight
  walk that error is lateral drift. In a commanded turn it integrates only while the error is within
  ``heading_integral_band_rad``: a turn faster than the robot can follow is not a steady disturbance. Walking
  straight it always integrates, up to ``heading_integral_limit_rad_s``, which the bound's steady yaw needs.
  The reference stays within ``heading_error_limit_rad`` of the measured heading: in a turn the robot cannot
  follow it would run away, and once the error wrapped past π the correction would turn against the command.
* Speed: a low-pass of the measured forward speed feeds the touchdown rule, and an integral trim (bounded
  to a fraction of the command) raises the stance speed to make up for slip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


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

    level_ki_per_s: float = 0.5
    level_limit_rad: float = 0.35
    heading_kp_per_s: float = 1.0
    heading_ki_per_s2: float = 1.0
    heading_integral_limit_rad_s: float = 0.6
    heading_integral_band_rad: float = 0.2
    heading_error_limit_rad: float = 0.5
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
    heading_integral_rad_s: float = 0.0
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


@dataclass(frozen=True)
class FeedbackInputs:
    """This step's references: the commanded pitch (rad), yaw rate (rad/s) and forward speed (m/s), whether the
    robot walks, and the gait's leveling P gain (rad of tilt per rad of error)."""

    pitch_cmd_rad: float
    yaw_rate_cmd_rad_s: float
    speed_cmd_m_s: float
    walking: bool
    level_kp: float = 0.0


def step_feedback(
    state: FeedbackState, base: BaseEstimate | None, inputs: FeedbackInputs, dt_s: float, gains: FeedbackGains
) -> tuple[FeedbackState, Corrections]:
    """One step of the loops. Without a base estimate nothing is corrected."""
    pitch_cmd_rad, yaw_rate_cmd_rad_s, walking = inputs.pitch_cmd_rad, inputs.yaw_rate_cmd_rad_s, inputs.walking
    if base is None:
        return state, Corrections(pitch_cmd_rad, 0.0, 0.0, state.speed_trim_m_s, None)
    e_pitch = base.pitch_rad - pitch_cmd_rad
    e_roll = base.roll_rad
    lim = gains.level_limit_rad
    pitch_i = clamp(state.pitch_integral_rad + gains.level_ki_per_s * e_pitch * dt_s, lim)
    roll_i = clamp(state.roll_integral_rad + gains.level_ki_per_s * e_roll * dt_s, lim)
    plane_pitch = pitch_cmd_rad - clamp(inputs.level_kp * e_pitch + pitch_i, lim)
    plane_roll = -clamp(inputs.level_kp * e_roll + roll_i, lim)

    ref = base.yaw_rad if state.heading_ref_rad is None or not walking else state.heading_ref_rad
    e_yaw = wrap_rad(ref - base.yaw_rad)
    yaw_i = state.heading_integral_rad_s if walking else 0.0
    straight = yaw_rate_cmd_rad_s == 0.0
    if walking and (straight or abs(e_yaw) < gains.heading_integral_band_rad):  # a lagged turn: no steady error
        yaw_i = clamp(yaw_i + gains.heading_ki_per_s2 * e_yaw * dt_s, gains.heading_integral_limit_rad_s)
    yaw_corr = clamp(gains.heading_kp_per_s * e_yaw + yaw_i, gains.yaw_correction_limit_rad_s)
    ahead = clamp(wrap_rad(ref + yaw_rate_cmd_rad_s * dt_s - base.yaw_rad), gains.heading_error_limit_rad)
    next_ref = wrap_rad(base.yaw_rad + ahead)

    alpha = min(1.0, dt_s / gains.speed_filter_s)
    speed = state.speed_filtered_m_s + alpha * (base.forward_speed_m_s - state.speed_filtered_m_s)
    trim = state.speed_trim_m_s
    if walking:
        limit = gains.speed_trim_fraction * abs(inputs.speed_cmd_m_s)
        trim = clamp(trim + gains.speed_ki_per_s * (inputs.speed_cmd_m_s - speed) * dt_s, limit)
    new_state = FeedbackState(
        roll_integral_rad=roll_i,
        pitch_integral_rad=pitch_i,
        heading_ref_rad=next_ref,
        heading_integral_rad_s=yaw_i,
        speed_trim_m_s=trim,
        speed_filtered_m_s=speed,
    )
    return new_state, Corrections(plane_pitch, plane_roll, yaw_corr, trim, speed)
