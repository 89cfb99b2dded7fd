"""Footfalls measured from a contact stream: debounced stance intervals, touchdown times, phase offsets, duty.

A stiff position-controlled leg chatters on the ground: its contact flag drops for a few milliseconds
while the foot stands. A foot therefore counts as down from its first contact until no contact has been
seen for ``hold_s``; it lifted off at its last contact. Offsets are measured per cycle of the reference
leg (left_front): ``(touchdown of leg - touchdown of left_front) / period`` taken modulo 1, averaged on
the circle. Duty is the mean stance time over the mean period.
"""

from __future__ import annotations

import cmath
import itertools
import math
import statistics
from dataclasses import dataclass, field

from mulebot.robot.names import LEGS, LegName

DEFAULT_HOLD_S = 0.06
"""Contact gaps shorter than this are chatter or a momentary unloading, not a swing. Every planned swing is
longer (the shortest, the pace's, is 0.4 of a 0.2 s cycle), but a foot that touches down early ends its swing
sooner, and a gap this short is not counted as a step (docs/decisions/bound.md)."""
REFERENCE_LEG: LegName = "left_front"


@dataclass
class _Leg:
    down: bool = False
    last_contact_s: float = -math.inf
    touchdown_s: float = 0.0
    touchdowns_s: list[float] = field(default_factory=list)
    stances: list[tuple[float, float]] = field(default_factory=list)


@dataclass(frozen=True)
class GaitMeasurement:
    """What the contacts say about the gait: period (s), offsets (cycles, vs left_front), duty, counts."""

    period_s: float | None
    offsets_cycles: dict[LegName, float]
    duty: dict[LegName, float]
    touchdowns: dict[LegName, int]


class FootfallTracker:
    """Feed contact flags in time order; read stance intervals and the gait measurement."""

    def __init__(self, hold_s: float = DEFAULT_HOLD_S) -> None:
        self.hold_s = hold_s
        self._legs = {leg: _Leg() for leg in LEGS}
        self._now_s = 0.0

    def feed(self, time_s: float, in_contact: dict[LegName, bool]) -> None:
        """One contact sample at ``time_s`` (s, non-decreasing)."""
        self._now_s = time_s
        for leg in LEGS:
            st = self._legs[leg]
            if in_contact[leg]:
                if not st.down:
                    st.down, st.touchdown_s = True, time_s
                    st.touchdowns_s.append(time_s)
                st.last_contact_s = time_s
            elif st.down and time_s - st.last_contact_s >= self.hold_s:
                st.down = False
                st.stances.append((st.touchdown_s, st.last_contact_s))

    def down(self) -> dict[LegName, bool]:
        """Which feet count as down now."""
        return {leg: self._legs[leg].down for leg in LEGS}

    def stances(self, leg: LegName) -> list[tuple[float, float]]:
        """(touchdown, lift-off) times (s) of ``leg``'s finished stances, and the current one if down."""
        st = self._legs[leg]
        return st.stances + ([(st.touchdown_s, self._now_s)] if st.down else [])

    def measure(self, since_s: float = 0.0) -> GaitMeasurement:
        """Offsets and duty from the touchdowns at or after ``since_s``."""
        ref = [t for t in self._legs[REFERENCE_LEG].touchdowns_s if t >= since_s]
        counts = {leg: sum(1 for t in self._legs[leg].touchdowns_s if t >= since_s) for leg in LEGS}
        if len(ref) < 3:
            return GaitMeasurement(None, {}, {}, counts)
        periods = [b - a for a, b in itertools.pairwise(ref)]
        period = statistics.median(periods)
        offsets: dict[LegName, float] = {}
        duty: dict[LegName, float] = {}
        for leg in LEGS:
            phases = []
            for t in self._legs[leg].touchdowns_s:
                cycle = next((i for i in range(len(ref) - 1) if ref[i] <= t < ref[i + 1]), None)
                if cycle is not None:
                    phases.append((t - ref[cycle]) / (ref[cycle + 1] - ref[cycle]))
            if phases:
                mean = sum(cmath.exp(2j * math.pi * p) for p in phases) / len(phases)
                offsets[leg] = (cmath.phase(mean) / (2 * math.pi)) % 1.0
            spans = [b - a for a, b in self._legs[leg].stances if a >= since_s]  # finished stances only
            if spans:
                duty[leg] = min(1.0, statistics.fmean(spans) / period)
        return GaitMeasurement(period, offsets, duty, counts)


def offset_error_cycles(measured: float, planned: float) -> float:
    """The circular distance (cycles, in [0, 0.5]) between a measured and a planned offset."""
    return abs((measured - planned + 0.5) % 1.0 - 0.5)
