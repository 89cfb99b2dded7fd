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
from dataclasses import dataclass, field
from functools import lru_cache

from mulebot.errors import ConfigError
from mulebot.robot.kinematics import leg_limb
from mulebot.robot.names import LEGS, LegName
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.schemas.commands import GaitName
from mulebot.services.gait.com import com_x_per_foot_x
from mulebot.services.gait.crawl import CrawlStatics, LegNow
from mulebot.services.gait.feedback import (
    BaseEstimate,
    Corrections,
    FeedbackGains,
    FeedbackInputs,
    FeedbackState,
    clamp,
    step_feedback,
)
from mulebot.services.gait.gaits import Gait, gait_named
from mulebot.services.gait.legs import LegInputs, LegParams, LegState, lands_in_s, lifts_in_s, step_leg
from mulebot.services.gait.phase import GaitClock
from mulebot.services.gait.sway import SwayInputs, SwayState, step_sway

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


@lru_cache(maxsize=8)
def _hips_in_base_m(spec: RobotSpec) -> tuple[Vec3, ...]:
    """Each leg's hip in the base frame, in :data:`LEGS` order (a spec is immutable and hashed by identity)."""
    return tuple(spec.hip_in_base_m(leg) for leg in LEGS)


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


@dataclass(frozen=True)
class _Step:
    """One step's problem, built from the state, the command, the contacts and dt: the clock and the gait as
    blended now, whether the robot walks and its feet may lift, and the ramped motion the legs follow."""

    dt_s: float
    clock: GaitClock
    gait: Gait
    contacts: Mapping[LegName, bool] | None
    walking: bool
    may_lift: bool
    sway_weight: float
    vx_m_s: float
    yaw_rate_rad_s: float
    height_m: float
    pitch_rad: float
    neutral_x_m: float


def _build_step(state: PlannerState, command: Command, sensing: Sensing, dt_s: float, config: PlannerConfig) -> _Step:
    """The clock one step on and every commanded quantity ramped towards its command at its rate limit."""
    clock = state.clock.switch_to(gait_named(command.gait)).step(dt_s)
    crawling = clock.target.name == "walk"
    # the sway fades in (and out) over 0.85 walk cycle: from a stand (phase 0) the first foot to lift is then
    # the left front (at 0.9), whose shift has the whole fade-in
    sway_weight = _ramp(state.sway_weight, float(crawling), 1.0 / (0.85 * gait_named("walk").period_s), dt_s)
    walking = clock.target.name != "stand" or clock.blend < 1.0
    may_lift = walking and (sway_weight >= 1.0 or not crawling)  # a crawl lifts a foot only once it sways
    # a crawl that may not step yet stands still: its feet would only be dragged back to their reach limit
    vx_target, yaw_target = (command.vx_m_s, command.yaw_rate_rad_s) if may_lift or not crawling else (0.0, 0.0)
    accel = config.crawl_accel_limit_m_s2 if crawling else config.accel_limit_m_s2
    # feet centred under the CoM, which itself moves forward with the legs' share of the feet's shift
    neutral_target = config.com_x_m / (1.0 - 4.0 * com_x_per_foot_x(config.spec))
    return _Step(
        dt_s,
        clock,
        clock.mixed(),
        sensing.contacts,
        walking,
        may_lift,
        sway_weight,
        vx_m_s=_ramp(state.vx_m_s, vx_target, accel, dt_s),
        yaw_rate_rad_s=_ramp(state.yaw_rate_rad_s, yaw_target, config.yaw_accel_limit_rad_s2, dt_s),
        height_m=_ramp(state.height_m, command.height_m, config.height_rate_m_s, dt_s),
        pitch_rad=_ramp(state.pitch_rad, command.pitch_rad, config.pitch_rate_rad_s, dt_s),
        neutral_x_m=_ramp(state.neutral_x_m, neutral_target, config.neutral_rate_m_s, dt_s),
    )


def _step_legs(
    legs: tuple[LegState, ...], s: _Step, corr: Corrections, config: PlannerConfig
) -> tuple[list[LegState], dict[LegName, LegNow]]:
    """Every leg's machine one step on (touchdown by the Raibert rule), and what the sway plan needs of each leg."""
    yaw_eff = s.yaw_rate_rad_s + corr.yaw_rate_correction_rad_s if s.walking else 0.0
    v_plan = s.vx_m_s + corr.speed_trim_m_s if s.walking else 0.0
    v_meas = v_plan if corr.measured_speed_m_s is None else corr.measured_speed_m_s
    gait, neutral_x = s.gait, s.neutral_x_m
    duty, period = gait.duty, gait.period_s
    stepped: list[LegState] = []
    now: dict[LegName, LegNow] = {}
    for leg, ls, hip in zip(LEGS, legs, _hips_in_base_m(config.spec), strict=True):
        hip_y = hip[1]
        v_leg = v_plan - yaw_eff * hip_y
        v_leg_meas = v_meas - yaw_eff * hip_y
        raibert = 0.5 * v_leg * duty * period + config.gains.touchdown_kv_s * (v_leg_meas - v_leg)
        x_td = clamp(raibert, config.legs.step_limit_m)
        phase = s.clock.leg_phase(leg)
        contact = None if s.contacts is None else s.contacts[leg]
        inputs = LegInputs(
            phase,
            duty,
            period,
            gait.swing_height_m,
            v_leg,
            x_td,
            contact,
            s.may_lift,
            gait.unload_m,
            gait.unload_s,
            gait.keep_m,
            gait.press_m,
        )
        new = step_leg(ls, inputs, s.dt_s, config.legs)
        stepped.append(new)
        x_now = x_td if new.swinging else new.foot_xz_m[0]
        now[leg] = LegNow(
            neutral_x + x_now, v_leg, lands_in_s(new), lifts_in_s(new, phase, duty, period), neutral_x + x_td
        )
    return stepped, now


def _step_sway(
    state: PlannerState, s: _Step, legs: list[LegState], now: dict[LegName, LegNow], config: PlannerConfig
) -> tuple[SwayState, float]:
    """The crawl's sway one step on and the sway (m) to apply now; none while its weight is zero."""
    if s.sway_weight <= 0.0:
        return state.sway, 0.0
    walk = gait_named("walk")
    statics = CrawlStatics(
        (1.0 - walk.duty) * walk.period_s,
        config.com_x_m,
        com_x_per_foot_x(config.spec),
        config.crawl_margin_m,
        config.spec,
    )
    inputs = SwayInputs(
        s.sway_weight,
        now,
        {leg: ls.swinging for leg, ls in zip(LEGS, legs, strict=True)},
        {leg: ls.swinging for leg, ls in zip(LEGS, state.legs, strict=True)},
    )
    return step_sway(state.sway, inputs, statics, s.dt_s)


def _feet_in_base(
    legs: list[LegState], s: _Step, corr: Corrections, sway_m: float, config: PlannerConfig
) -> dict[LegName, Vec3]:
    """Each foot's target in the base frame (m): neutral shift, sway and leveling tilt added, clamped into reach."""
    spec = config.spec
    z_nominal = -(s.height_m - spec.leg.foot_radius_m)
    tan_pitch, tan_roll = math.tan(corr.plane_pitch_rad), math.tan(corr.plane_roll_rad)
    feet: dict[LegName, Vec3] = {}
    for leg, ls, (hx, hy, _) in zip(LEGS, legs, _hips_in_base_m(spec), strict=True):
        x = hx + s.neutral_x_m + ls.foot_xz_m[0] - sway_m
        z = z_nominal + ls.foot_xz_m[1] + x * tan_pitch - hy * tan_roll
        feet[leg] = _clamp_to_reach(leg, (x, hy, z), config)
    return feet


def step(
    state: PlannerState, command: Command, sensing: Sensing, dt_s: float, config: PlannerConfig | None = None
) -> tuple[PlannerState, FootPlan]:
    """Advance the planner by ``dt_s`` seconds and return the foot targets for that instant."""
    _check(command, dt_s)
    config = config or PlannerConfig()
    s = _build_step(state, command, sensing, dt_s, config)
    references = FeedbackInputs(s.pitch_rad, s.yaw_rate_rad_s, s.vx_m_s, s.walking, s.gait.level_kp)
    feedback, corr = step_feedback(state.feedback, sensing.base, references, dt_s, config.gains)
    legs, now = _step_legs(state.legs, s, corr, config)
    sway_state, sway = _step_sway(state, s, legs, now, config)
    new_state = PlannerState(
        clock=s.clock,
        legs=tuple(legs),  # type: ignore[arg-type]
        feedback=feedback,
        sway=sway_state,
        vx_m_s=s.vx_m_s,
        yaw_rate_rad_s=s.yaw_rate_rad_s,
        height_m=s.height_m,
        pitch_rad=s.pitch_rad,
        neutral_x_m=s.neutral_x_m,
        sway_weight=s.sway_weight,
        time_s=state.time_s + dt_s,
    )
    swing = {leg: ls.swinging for leg, ls in zip(LEGS, legs, strict=True)}
    return new_state, FootPlan(_feet_in_base(legs, s, corr, sway, config), swing, s.clock.leg_phases(), sway)
