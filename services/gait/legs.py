"""One leg's state machine in the planner: stance, lift-off, swing, touchdown (planned, early or reached for).

A stance leg lifts off when its phase leaves ``[0, duty)`` (and only then: a leg whose stance range moved
away under it during a blend waits a cycle). Its swing lasts ``(1 - duty) · period`` and ends early on a
sensed contact in its second half. A foot still in the air at the planned end keeps reaching down (bounded)
until it touches. A stance foot moves back at the hip's planned ground speed, and over the gait's
``unload_s`` before it lifts it rises by ``unload_m`` along a minimum-jerk curve: its load passes to the
other feet gradually, so the lift-off is not a step in the support.

A swing that ends early on a sensed contact leaves the foot where it touched, which can be above the stance
height (the foot lags its target and the body sags towards the corner it lacks): held there, the foot only
brushes the ground and carries little of the load. So the stance that follows an early touchdown presses the
foot down by what it still lacks of the stance height, at most the gait's ``press_m`` (a step up keeps all but
that much of its height), at ``press_rate_m_s``.

Contact keeping (for the gaits whose ``keep_m`` > 0): a stance foot that has had no contact for
``keep_after_s`` in the middle of its stance extends its leg at ``keep_rate_m_s``, at most by the gait's
``keep_m``, to follow the ground, and the extension relaxes back (time constant ``keep_relax_s``) while the
foot touches. In the dynamic gaits the body rocks about the diagonal of a tripod during a single-leg swing,
and the tripod's third foot, which carries little of the weight, can rise off the ground in the middle of its
stance; following the ground keeps it in the support (and able to catch the body when the rocking turns back)
instead of leaving it in the air. Positions are in the leg's reference
frame: x (m) from the neutral point, z (m) from the nominal stance height.
"""

from __future__ import annotations

from dataclasses import dataclass

from mulebot.services.gait.feedback import clamp
from mulebot.services.gait.swing import min_jerk, swing_point

Point2 = tuple[float, float]


@dataclass(frozen=True)
class LegParams:
    """Limits and timing of the leg machine.

    Contact keeping: ``keep_after_s`` (3 ticks at 250 Hz) is longer than the contact chatter of a standing
    stiff leg and shorter than the gap the walk analysis counts as a lift
    (:data:`mulebot.services.analysis.footfalls.DEFAULT_HOLD_S`); ``keep_rate_m_s`` follows a corner that the
    body's roll lifts within part of a stance; ``keep_relax_s`` gives the extension back once the foot is
    loaded again, within a stance of the fast gaits.
    """

    step_limit_m: float = 0.085
    reach_down_m: float = 0.03
    reach_speed_m_s: float = 0.1
    touchdown_min_progress: float = 0.5
    min_swing_s: float = 0.04
    late_lift_cycles: float = 0.1
    contact_hold_s: float = 0.03
    height_relax_s: float = 1.0
    unload_rate_m_s: float = 0.05
    keep_after_s: float = 0.012
    keep_rate_m_s: float = 0.3
    keep_relax_s: float = 0.15
    press_rate_m_s: float = 0.03


@dataclass(frozen=True)
class LegState:
    """One leg: swinging or not, swing progress and duration, positions in the leg's reference frame (m), and
    the stance's offsets (m): unloading, contact keeping, and the press still to come after an early touchdown."""

    swinging: bool = False
    in_zone: bool = True
    progress: float = 0.0
    swing_s: float = 0.0
    start_xz_m: Point2 = (0.0, 0.0)
    foot_xz_m: Point2 = (0.0, 0.0)
    reaching: bool = False
    off_ground_s: float = 0.0
    unload_m: float = 0.0
    keep_m: float = 0.0
    press_m: float = 0.0


@dataclass(frozen=True)
class LegInputs:
    """What the leg needs this step: its phase, the gait's timing, unloading, contact keeping and the touchdown
    press (m), speeds (m/s), touchdown x, contact."""

    leg_phase: float
    duty: float
    period_s: float
    clearance_m: float
    back_speed_m_s: float
    touchdown_x_m: float
    contact: bool | None
    may_lift: bool
    unload_m: float = 0.0
    unload_s: float = 0.0
    keep_m: float = 0.0
    press_m: float = 0.0

    @property
    def in_zone(self) -> bool:
        """True while the leg's phase is in its stance range ``[0, duty)``."""
        return self.leg_phase < self.duty


def _keep(ls: LegState, inp: LegInputs, off_ground_s: float, dt_s: float, p: LegParams) -> float:
    """The stance leg's extension (m, >= 0) that follows the ground under a foot that lost contact mid-stance."""
    if inp.keep_m > 0.0 and inp.in_zone and inp.contact is False:
        if off_ground_s >= p.keep_after_s:
            return min(inp.keep_m, ls.keep_m + p.keep_rate_m_s * dt_s)
        return ls.keep_m  # chatter, or not yet long enough off the ground to tell
    return ls.keep_m * (1.0 - min(1.0, dt_s / p.keep_relax_s))


def _unload_target(inp: LegInputs) -> float:
    """How far (m) a stance foot should have risen now, ahead of its lift-off."""
    if not (inp.in_zone and inp.may_lift and inp.unload_m > 0.0 and inp.unload_s > 0.0):
        return 0.0
    lifts_in_s = (inp.duty - inp.leg_phase) * inp.period_s
    return inp.unload_m * min_jerk(1.0 - lifts_in_s / inp.unload_s)


def step_leg(ls: LegState, inp: LegInputs, dt_s: float, p: LegParams) -> LegState:
    """The leg ``dt_s`` later."""
    in_zone = inp.in_zone
    off_ground = 0.0 if inp.contact is None or inp.contact else ls.off_ground_s + dt_s
    # contact chatters while a stiff leg stands, so "not touching" needs no contact for a while
    touching = None if inp.contact is None else off_ground < p.contact_hold_s
    if ls.swinging:
        progress = min(1.0, ls.progress + dt_s / ls.swing_s)
        end = (inp.touchdown_x_m, 0.0)
        foot = swing_point(ls.start_xz_m, end, inp.clearance_m, progress, -inp.back_speed_m_s * ls.swing_s)
        early = inp.contact is True and progress >= p.touchdown_min_progress
        if progress >= 1.0 or early:
            press = min(max(foot[1], 0.0), inp.press_m) if early else 0.0
            return LegState(False, in_zone, 0.0, 0.0, foot, foot, touching is False, off_ground, press_m=press)
        return LegState(
            True, in_zone, progress, ls.swing_s, ls.start_xz_m, foot, ls.reaching, off_ground,
            ls.unload_m, ls.keep_m, ls.press_m,
        )  # fmt: skip
    x, z = ls.foot_xz_m[0], ls.foot_xz_m[1] - ls.unload_m + ls.keep_m
    x = clamp(x - inp.back_speed_m_s * dt_s, p.step_limit_m)
    reaching = ls.reaching and touching is False and z > -p.reach_down_m
    if reaching:
        z = max(-p.reach_down_m, z - p.reach_speed_m_s * dt_s)
    else:  # leg length offsets relax back to the nominal height; leveling keeps the body level meanwhile
        z -= z * min(1.0, dt_s / p.height_relax_s)
    unload = ls.unload_m + clamp(_unload_target(inp) - ls.unload_m, p.unload_rate_m_s * dt_s)
    # a foot reaching for the ground after its swing already extends (and starts with no keeping)
    keep = _keep(ls, inp, off_ground, dt_s, p) if not reaching else 0.0
    pressed = min(ls.press_m, p.press_rate_m_s * dt_s)
    z += unload - keep - pressed
    swing_s = (1.0 - inp.duty) * inp.period_s
    on_time = inp.leg_phase - inp.duty < p.late_lift_cycles
    if ls.in_zone and not in_zone and on_time and inp.may_lift and swing_s >= p.min_swing_s:
        return LegState(True, in_zone, 0.0, swing_s, (x, z), (x, z), False, off_ground)
    press = ls.press_m - pressed
    return LegState(False, in_zone, 0.0, 0.0, ls.start_xz_m, (x, z), reaching, off_ground, unload, keep, press)


def lifts_in_s(ls: LegState, leg_phase: float, duty: float, period_s: float) -> float:
    """Time (s) until this leg next lifts off, if the gait keeps its timing."""
    if ls.swinging:
        return (1.0 - ls.progress) * ls.swing_s + duty * period_s
    return ((duty - leg_phase) % 1.0) * period_s


def lands_in_s(ls: LegState) -> float:
    """Time (s) until a swinging leg lands; 0 for a stance leg."""
    return (1.0 - ls.progress) * ls.swing_s if ls.swinging else 0.0
