"""The crawl's body sway as it runs: held through each swing, shifted between swings while four feet stand.

Before each swing the sway it needs is computed from where the feet will be during it (:func:`live_swing`
in :mod:`.crawl`), so the start from a stand, speed changes and turning are covered, not only
the steady state. Between swings the sway moves to that value along a minimum-jerk curve timed to arrive
exactly at lift-off; during the swing it is held (no acceleration, so the statics hold). The sway fades in
over 0.85 walk cycle before the first foot lifts (see the planner), and fades out when the gait changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mulebot.robot.names import LEGS, LegName
from mulebot.services.gait.crawl import CrawlStatics, LegNow, best_sway, live_swing
from mulebot.services.gait.swing import min_jerk

SWAY_LIMIT_M = 0.06
"""The largest body sway the crawl uses (m)."""
SWAY_RATE_M_S = 0.25
"""The fastest the sway moves (m/s): above what the crawl's shifts need, it bounds only a step in the target."""
SWAY_ACCEL_M_S2 = 1.8
"""The largest acceleration of a shift (m/s²): the body's acceleration moves the load between the feet (the
centre of pressure moves by h·a/g), so a harder shift unloads the feet it moves away from. A longer shift
stops short: that swing gets less margin."""
MIN_JERK_PEAK = 10.0 / math.sqrt(3.0)
"""Peak acceleration of a minimum-jerk move of distance D in time T, in units of D / T²."""


@dataclass(frozen=True)
class SwayState:
    """The sway now (m), the sway held per swinging leg, where the current shift started and towards whom."""

    sway_m: float = 0.0
    held_m: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    shift_from_m: float = 0.0
    shift_elapsed_s: float = 0.0
    next_leg: LegName | None = None
    remaining_s: float = 0.0


@dataclass(frozen=True)
class SwayInputs:
    """This step's inputs: the sway's weight (0 to 1, as it fades in and out), every leg now, and which legs
    swing now and which swung a step before."""

    weight: float
    legs: dict[LegName, LegNow]
    swinging: dict[LegName, bool]
    was_swinging: dict[LegName, bool]


def step_sway(state: SwayState, inputs: SwayInputs, statics: CrawlStatics, dt_s: float) -> tuple[SwayState, float]:
    """The sway state after this step and the sway (m, weighted) to apply now."""
    legs, swinging, was_swinging = inputs.legs, inputs.swinging, inputs.was_swinging
    held = list(state.held_m)
    for i, leg in enumerate(LEGS):
        if swinging[leg] and not was_swinging[leg]:
            held[i] = state.sway_m
    lifted = [i for i, leg in enumerate(LEGS) if swinging[leg]]
    shift_from, elapsed = state.shift_from_m, state.shift_elapsed_s
    nxt, remaining = state.next_leg, 0.0
    if lifted:
        sway = held[lifted[0]]
    else:
        stance = [leg for leg in LEGS if not swinging[leg]]
        coming = min(stance, key=lambda leg: legs[leg].lifts_in_s)
        remaining = legs[coming].lifts_in_s
        if coming != state.next_leg or remaining > state.remaining_s:  # a new shift starts from where the body is
            shift_from, elapsed = state.sway_m, 0.0
        nxt = coming
        geometry = live_swing(coming, legs, statics)
        target = best_sway(geometry, statics.margin_m, SWAY_LIMIT_M)
        elapsed += dt_s
        reach = SWAY_ACCEL_M_S2 * (elapsed + remaining) ** 2 / MIN_JERK_PEAK
        target = shift_from + max(-reach, min(reach, target - shift_from))
        sway = shift_from + min_jerk(elapsed / (elapsed + remaining)) * (target - shift_from)
        # the target can step when the predicted support changes (a gait change): never move faster than this
        sway = state.sway_m + max(-SWAY_RATE_M_S * dt_s, min(SWAY_RATE_M_S * dt_s, sway - state.sway_m))
    new = SwayState(sway, tuple(held), shift_from, elapsed, nxt, remaining)  # type: ignore[arg-type]
    return new, inputs.weight * sway
