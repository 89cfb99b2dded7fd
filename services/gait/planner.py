"""The gait planner: one pure step from (state, command, sensing, dt) to (state, foot targets in the base frame).

The clock (:mod:`.phase`) gives each leg its phase; each leg runs its own state machine
(:mod:`.legs`). Touchdown follows a Raibert-style rule, ``x = v · T_stance / 2 + k_v (v_measured
- v)`` from the neutral point. A stance foot moves back at its hip's planned ground speed ``v - ω y_hip``:
turning comes from the left and right strides differing, since the feet stay in their legs' planes
(y = hip y). The output adds the neutral shift (feet centred under the CoM), the crawl's body sway
(:mod:`.sway`) and the leveling tilt (:mod:`.feedback`), and clamps every target
into its leg's reach.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from mulebot.errors import ConfigError
from mulebot.robot.kinematics import leg_limb
from mulebot.robot.names import LEGS, LegName
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.schemas.commands import GaitName
from mulebot.services.gait.com import com_x_per_foot_x
from mulebot.services.gait.crawl import LegNow
from mulebot.services.gait.feedback import BaseEstimate, FeedbackGains, FeedbackState, clamp, step_feedback
from mulebot.services.gait.gaits import gait_named
from mulebot.services.gait.legs import LegInputs, LegParams, LegState, lands_in_s, lifts_in_s, step_leg
from mulebot.services.gait.phase import GaitClock
from mulebot.services.gait.sway import SwayState, step_sway

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class PlannerConfig:
    """Fixed parameters of the planner; ``com_x_m`` is the CoM's x in the stand (where the feet centre)."""

    spec: RobotSpec = DEFAULT_SPEC
    com_x_m: float = 0.0
    crawl_margin_m: float = 0.022
    reach_margin_m: float = 0.004
    accel_limit_m_s2: float = 0.5
    crawl_accel_limit_m_s2: float = 0.1
    yaw_accel_limit_rad_s2: float = 2.0
    height_rate_m_s: float = 0.05
    pitch_rate_rad_s: float = 0.3
    neutral_rate_m_s: float = 0.02
    legs: LegParams = field(default_factory=LegParams)
    gains: FeedbackGains = field(default_factory=FeedbackGains)


@dataclass(frozen=True)
class Command:
    """What the operator asks for: gait, forward speed (m/s), yaw rate (rad/s), base height (m) and pitch (rad)."""

    gait: GaitName = "stand"
    vx_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0
    height_m: float = DEFAULT_SPEC.stand_height_m
    pitch_rad: float = 0.0


@dataclass(frozen=True)
class Sensing:
    """Measurements, each optional: the base estimate and which feet touch the ground."""

    base: BaseEstimate | None = None
    contacts: Mapping[LegName, bool] | None = None


@dataclass(frozen=True)
class PlannerState:
    """Everything the planner carries from one step to the next."""

    clock: GaitClock
    legs: tuple[LegState, LegState, LegState, LegState]
    feedback: FeedbackState = field(default_factory=FeedbackState)
    sway: SwayState = field(default_factory=SwayState)
    vx_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0
    height_m: float = DEFAULT_SPEC.stand_height_m
    pitch_rad: float = 0.0
    neutral_x_m: float = 0.0
    sway_weight: float = 0.0
    time_s: float = 0.0


@dataclass(frozen=True)
class FootPlan:
    """The planner's output: foot centres in the base frame (m), which legs swing, each leg's phase, the sway."""

    feet_in_base_m: dict[LegName, Vec3]
    swing: dict[LegName, bool]
    leg_phase: dict[LegName, float]
    sway_m: float


def initial_state(command: Command = Command()) -> PlannerState:
    """Standing still with every foot under its hip (the sim's stand); the command's gait starts on the first step."""
    stand = gait_named("stand")
    return PlannerState(GaitClock(0.0, stand, stand), (LegState(),) * 4, height_m=command.height_m)


def _ramp(current: float, target: float, rate: float, dt_s: float) -> float:
    return current + clamp(target - current, rate * dt_s)


def _check(command: Command, dt_s: float) -> None:
    values = (command.vx_m_s, command.yaw_rate_rad_s, command.height_m, command.pitch_rad, dt_s)
    if not all(math.isfinite(v) for v in values) or dt_s < 0.0:
        raise ConfigError("command values and dt must be finite, dt >= 0", dt_s=dt_s)


def _clamp_to_reach(leg: LegName, foot: Vec3, config: PlannerConfig) -> Vec3:
    """The target pulled along the hip-foot line into the reach the knee's limit allows (and into the plane)."""
    limb = leg_limb(leg, config.spec)
    hx, hy, hz = limb.origin_in_base_m
    dx, dz = foot[0] - hx, foot[2] - hz
    r = math.hypot(dx, dz)
    l1, l2 = limb.lengths_m[0], limb.lengths_m[1]
    knee = config.spec.leg.knee_limit.upper
    r_min = math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * math.cos(knee))  # the most folded knee
    lo, hi = r_min + config.reach_margin_m, l1 + l2 - config.reach_margin_m
    if lo <= r <= hi:
        return (foot[0], hy, foot[2])
    scale = min(max(r, lo), hi) / max(r, 1e-9)
    return (hx + dx * scale, hy, hz + dz * scale)


def step(
    state: PlannerState, command: Command, sensing: Sensing, dt_s: float, config: PlannerConfig | None = None
) -> tuple[PlannerState, FootPlan]:
    """Advance the planner by ``dt_s`` seconds and return the foot targets for that instant."""
    _check(command, dt_s)
    config = config or PlannerConfig()
    spec = config.spec
    clock = state.clock.switch_to(gait_named(command.gait)).step(dt_s)
    blended = clock.mixed()
    walk = gait_named("walk")
    crawling = clock.target.name == "walk"
    # the sway fades in (and out) over 0.85 walk cycle: from a stand (phase 0) the first foot to lift is then
    # the left front (at 0.9), whose shift has the whole fade-in; over half a cycle it was the left rear, and
    # the left front's shift right after it needed more than SWAY_ACCEL_M_S2 allows
    sway_weight = _ramp(state.sway_weight, float(crawling), 1.0 / (0.85 * walk.period_s), dt_s)
    walking = clock.target.name != "stand" or clock.blend < 1.0
    may_lift = walking and (sway_weight >= 1.0 or not crawling)  # a crawl lifts a foot only once it sways
    # a crawl that may not step yet stands still: its feet would only be dragged back to their reach limit
    vx_target, yaw_target = (command.vx_m_s, command.yaw_rate_rad_s) if may_lift or not crawling else (0.0, 0.0)
    accel = config.crawl_accel_limit_m_s2 if crawling else config.accel_limit_m_s2
    vx = _ramp(state.vx_m_s, vx_target, accel, dt_s)
    yaw_rate = _ramp(state.yaw_rate_rad_s, yaw_target, config.yaw_accel_limit_rad_s2, dt_s)
    height = _ramp(state.height_m, command.height_m, config.height_rate_m_s, dt_s)
    pitch = _ramp(state.pitch_rad, command.pitch_rad, config.pitch_rate_rad_s, dt_s)
    # feet centred under the CoM, which itself moves forward with the legs' share of the feet's shift
    neutral_target = config.com_x_m / (1.0 - 4.0 * com_x_per_foot_x(spec))
    neutral_x = _ramp(state.neutral_x_m, neutral_target, config.neutral_rate_m_s, dt_s)
    feedback, corr = step_feedback(
        state.feedback, sensing.base, pitch, yaw_rate, vx, walking, dt_s, config.gains, blended.level_kp
    )
    yaw_eff = yaw_rate + corr.yaw_rate_correction_rad_s if walking else 0.0
    v_plan = vx + corr.speed_trim_m_s if walking else 0.0
    v_meas = v_plan if corr.measured_speed_m_s is None else corr.measured_speed_m_s
    duty, period = blended.duty, blended.period_s
    contacts = sensing.contacts

    legs: list[LegState] = []
    now: dict[LegName, LegNow] = {}
    for leg, ls in zip(LEGS, state.legs, strict=True):
        hip_y = spec.hip_in_base_m(leg)[1]
        v_leg = v_plan - yaw_eff * hip_y
        v_leg_meas = v_meas - yaw_eff * hip_y
        raibert = 0.5 * v_leg * duty * period + config.gains.touchdown_kv_s * (v_leg_meas - v_leg)
        x_td = clamp(raibert, config.legs.step_limit_m)
        phase = clock.leg_phase(leg)
        contact = None if contacts is None else contacts[leg]
        inputs = LegInputs(
            phase,
            duty,
            period,
            blended.swing_height_m,
            v_leg,
            x_td,
            contact,
            may_lift,
            blended.unload_m,
            blended.unload_s,
            blended.keep_m,
            blended.press_m,
        )
        new = step_leg(ls, inputs, dt_s, config.legs)
        legs.append(new)
        x_now = x_td if new.swinging else new.foot_xz_m[0]
        now[leg] = LegNow(
            neutral_x + x_now, v_leg, lands_in_s(new), lifts_in_s(new, phase, duty, period), neutral_x + x_td
        )

    sway_state, sway = state.sway, 0.0
    if sway_weight > 0.0:
        sway_state, sway = step_sway(
            state.sway,
            sway_weight,
            now,
            {leg: ls.swinging for leg, ls in zip(LEGS, legs, strict=True)},
            {leg: ls.swinging for leg, ls in zip(LEGS, state.legs, strict=True)},
            (1.0 - walk.duty) * walk.period_s,
            config.com_x_m,
            com_x_per_foot_x(spec),
            config.crawl_margin_m,
            dt_s,
            spec,
        )
    new_state = replace(
        state,
        clock=clock,
        legs=tuple(legs),  # type: ignore[arg-type]
        feedback=feedback,
        sway=sway_state,
        vx_m_s=vx,
        yaw_rate_rad_s=yaw_rate,
        height_m=height,
        pitch_rad=pitch,
        neutral_x_m=neutral_x,
        sway_weight=sway_weight,
        time_s=state.time_s + dt_s,
    )
    z_nominal = -(height - spec.leg.foot_radius_m)
    tan_pitch, tan_roll = math.tan(corr.plane_pitch_rad), math.tan(corr.plane_roll_rad)
    feet: dict[LegName, Vec3] = {}
    for leg, ls in zip(LEGS, legs, strict=True):
        hx, hy, _ = spec.hip_in_base_m(leg)
        x = hx + neutral_x + ls.foot_xz_m[0] - sway
        z = z_nominal + ls.foot_xz_m[1] + x * tan_pitch - hy * tan_roll
        feet[leg] = _clamp_to_reach(leg, (x, hy, z), config)
    swing = {leg: ls.swinging for leg, ls in zip(LEGS, legs, strict=True)}
    return new_state, FootPlan(feet, swing, clock.leg_phases(), sway)
