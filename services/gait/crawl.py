"""Static stability of the crawl (the walk gait): the fore-aft body sway that keeps the CoM inside the triangle.

The legs have pitch joints only, so the body cannot move sideways relative to its feet: every foot stays in
its leg's plane (y = ±0.1038 m), and the CoM stays on the centre line. The diagonal edge of each support
triangle passes near the body's centre, so a margin needs the CoM fore or aft of that diagonal. In the
1-3-2-4 order consecutive swings need opposite sides (the front swings want the CoM aft, the rear swings
want it forward), so the body sways four times a cycle, and each shift happens while all four feet are down
(duty > 0.75). The body's own travel over its stance feet during a swing also carries the CoM across the
diagonal, so long strides need less sway.

The sway ``s`` (m, + forward) moves the body forward relative to all its feet: in the base frame every foot
moves by ``-s``, and with it the legs' share of the CoM (``COM_PER_FOOT`` of each foot's displacement).
For one swing the margin is, at each sampled instant, the minimum of three distances to straight edges,
each linear in ``s``; so the set of sways that keep a target margin is an interval, found exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from mulebot.robot.names import LEGS, LegName
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.services.gait.gaits import Gait
from mulebot.services.gait.stability import Point, convex_hull, stability_margin_m

SAMPLES_PER_SWING = 8


@dataclass(frozen=True)
class SwingGeometry:
    """One swing as seen by statics: per sampled instant the three support feet (xy, m) and the CoM x (m),
    all at zero sway, in the base frame; and how much the CoM x moves per metre of sway."""

    support_xy_m: tuple[tuple[Point, Point, Point], ...]
    com_x_m: tuple[float, ...]
    com_per_sway: float


def sway_interval(swing: SwingGeometry, margin_m: float) -> tuple[float, float]:
    """The sways (lo, hi) that keep ``margin_m`` through the swing; lo > hi when none does."""
    lo, hi = -math.inf, math.inf
    for support, com_x in zip(swing.support_xy_m, swing.com_x_m, strict=True):
        hull = convex_hull(list(support))
        if len(hull) < 3:
            return math.inf, -math.inf
        for i, a in enumerate(hull):
            b = hull[(i + 1) % len(hull)]
            ex, ey = b[0] - a[0], b[1] - a[1]
            length = math.hypot(ex, ey)
            # distance of the CoM (com_x + k s, 0) from the edge once every foot has moved by -s:
            # relative to the feet the CoM is at com_x - a_x + (k + 1) s, so d(s) = d0 + slope * s
            d0 = (ex * (0.0 - a[1]) - ey * (com_x - a[0])) / length
            slope = -ey * (swing.com_per_sway + 1.0) / length
            if abs(slope) < 1e-12:
                if d0 < margin_m:
                    return math.inf, -math.inf
            elif slope > 0.0:
                lo = max(lo, (margin_m - d0) / slope)
            else:
                hi = min(hi, (margin_m - d0) / slope)
    return lo, hi


def best_sway(swing: SwingGeometry, margin_m: float, limit_m: float) -> float:
    """The smallest sway (within ±``limit_m``) that keeps ``margin_m``; if none does, the middle of what is nearest."""
    lo, hi = sway_interval(swing, margin_m)
    if lo > hi:  # the margin cannot be had: the sway that best balances the two binding edges
        return max(-limit_m, min(limit_m, 0.5 * (lo + hi))) if math.isfinite(lo + hi) else 0.0
    return max(-limit_m, min(limit_m, min(max(0.0, lo), hi)))


@dataclass(frozen=True)
class SwayPlan:
    """The steady-state sway (m) held during each leg's swing and the margin (m) it gives."""

    sway_m: tuple[float, float, float, float]  # LEGS order
    margin_m: tuple[float, float, float, float]

    def during(self, leg: LegName) -> float:
        """The sway held while ``leg`` swings."""
        return self.sway_m[LEGS.index(leg)]


def stance_foot_x_m(leg_phase: float, duty: float, stride_m: float) -> float:
    """Steady-state x of a stance foot from its neutral point: +stride/2 at touchdown, -stride/2 at lift-off."""
    return 0.5 * stride_m - stride_m * leg_phase / duty


def steady_swing(gait: Gait, leg: LegName, stride_m: float, com_x_m: float, spec: RobotSpec) -> SwingGeometry:
    """The geometry of ``leg``'s swing in a steady crawl with feet centred under the CoM at ``com_x_m``."""
    supports, coms = [], []
    for k in range(SAMPLES_PER_SWING + 1):
        phase = gait.offset(leg) + gait.duty + (1.0 - gait.duty) * k / SAMPLES_PER_SWING
        feet = []
        for other in LEGS:
            if other != leg:
                hx, hy, _ = spec.hip_in_base_m(other)
                p = (phase - gait.offset(other)) % 1.0
                feet.append((hx + com_x_m + stance_foot_x_m(p, gait.duty, stride_m), hy))
        supports.append((feet[0], feet[1], feet[2]))
        coms.append(com_x_m)
    return SwingGeometry(tuple(supports), tuple(coms), 0.0)


@lru_cache(maxsize=256)
def plan_sway(gait: Gait, stride_mm: int, target_margin_mm: float, spec: RobotSpec = DEFAULT_SPEC) -> SwayPlan:
    """The steady-state plan (feet centred under a fixed CoM; used for the feasibility numbers in the docs)."""
    sways, margins = [], []
    for leg in LEGS:
        swing = steady_swing(gait, leg, stride_mm * 1e-3, 0.0, spec)
        sway = best_sway(swing, target_margin_mm * 1e-3, 0.1)
        sways.append(sway)
        margins.append(swing_margin(swing, sway))
    return SwayPlan(tuple(sways), tuple(margins))  # type: ignore[arg-type]


def swing_margin(swing: SwingGeometry, sway_m: float) -> float:
    """The worst margin (m) over the swing at ``sway_m``."""
    return min(
        stability_margin_m((com_x + swing.com_per_sway * sway_m, 0.0), [(x - sway_m, y) for x, y in support])
        for support, com_x in zip(swing.support_xy_m, swing.com_x_m, strict=True)
    )


@dataclass(frozen=True)
class LegNow:
    """What the live sway plan needs of a leg: foot x from its hip (m; a swinging foot: where it lands), how
    fast a stance foot moves back (m/s), the times (s) until it lands (0 if down) and next lifts, and where
    (x from the hip, m) its next swing would land."""

    x_m: float
    back_speed_m_s: float
    lands_in_s: float
    lifts_in_s: float
    next_landing_x_m: float


@dataclass(frozen=True)
class CrawlStatics:
    """What the live sway plan holds fixed: the crawl's swing duration (s), the CoM's x in the stand (m), how far
    the CoM moves per metre that every foot moves (:func:`.com.com_x_per_foot_x`), the margin the sway keeps (m)
    and the robot."""

    swing_s: float
    com_stand_x_m: float
    com_per_foot: float
    margin_m: float
    spec: RobotSpec = DEFAULT_SPEC


def live_swing(leg: LegName, legs: dict[LegName, LegNow], statics: CrawlStatics) -> SwingGeometry:
    """The geometry of ``leg``'s next swing predicted from where the feet are now (times from now)."""
    swing_s, com_per_foot = statics.swing_s, statics.com_per_foot
    start = legs[leg].lifts_in_s
    supports, coms = [], []
    for k in range(SAMPLES_PER_SWING + 1):
        t = start + swing_s * k / SAMPLES_PER_SWING
        feet: list[Point] = []
        offsets = 0.0
        for other, now in legs.items():
            if other == leg:
                x_lift = now.x_m - now.back_speed_m_s * start
                offsets += x_lift + (now.next_landing_x_m - x_lift) * k / SAMPLES_PER_SWING
                continue
            x = now.x_m - now.back_speed_m_s * max(0.0, t - now.lands_in_s)
            offsets += x
            if now.lands_in_s <= t < now.lifts_in_s:
                hx, hy, _ = statics.spec.hip_in_base_m(other)
                feet.append((hx + x, hy))
        if len(feet) < 3:
            return SwingGeometry((), (), 0.0)
        supports.append((feet[0], feet[1], feet[2]))
        coms.append(statics.com_stand_x_m + com_per_foot * offsets)
    return SwingGeometry(tuple(supports), tuple(coms), -4.0 * com_per_foot)
