"""The gait clock: a global phase advanced by a pure step, and smooth blends from one gait to the next.

Starting from a settled stand needs no blend: every foot is down, and a leg lifts only when its phase
leaves the stance range (see the planner). The new gait starts at phase 0, so its first steps are the same
whenever the command comes (the stand's clock runs too; continuing from its phase made the crawl's first
steps depend on the command's time, and its margin with them). Any other gait change blends the footfall
offsets (along the shorter way round), the duty factor, the period and the clearance over one cycle with a
smoothstep weight. Each leg's phase rate stays positive during a blend (an offset moves by at most half a cycle,
at a peak rate of 0.75 cycle per cycle), so no leg runs backwards and every planned foot position stays
continuous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from mulebot.errors import ConfigError
from mulebot.robot.names import LEGS, LegName
from mulebot.services.gait.gaits import Gait, wrap_cycles

BLENDED = tuple(f.name for f in fields(Gait) if f.name not in ("name", "offsets_cycles"))
"""The gait parameters that blend linearly (duty, period, clearance, ...); the offsets go the short way round."""


def smoothstep(x: float) -> float:
    """3x² - 2x³ on [0, 1], clamped outside."""
    x = min(1.0, max(0.0, x))
    return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True)
class GaitClock:
    """The global phase (cycles, in [0, 1)) and the blend from ``source`` to ``target`` (0: source, 1: target)."""

    phase_cycles: float
    source: Gait
    target: Gait
    blend: float = 1.0

    @property
    def weight(self) -> float:
        """The smoothstep weight of ``target`` in the blend."""
        return smoothstep(self.blend)

    def offset(self, leg: LegName) -> float:
        """The blended footfall offset of ``leg`` (cycles)."""
        a, b = self.source.offset(leg), self.target.offset(leg)
        return (a + self.weight * wrap_cycles(b - a)) % 1.0

    def _mix(self, name: str) -> float:
        a, b = getattr(self.source, name), getattr(self.target, name)
        return float(a + self.weight * (b - a))

    @property
    def period_s(self) -> float:
        """The blended cycle period (s)."""
        return self._mix("period_s")

    def mixed(self) -> Gait:
        """The gait as blended now: the target's name, the blended offsets and every other parameter blended."""
        offsets = tuple(self.offset(leg) for leg in LEGS)
        return replace(self.target, offsets_cycles=offsets, **{name: self._mix(name) for name in BLENDED})  # type: ignore[arg-type]

    def leg_phase(self, leg: LegName) -> float:
        """The phase of ``leg`` in its own cycle (0 = touchdown), in [0, 1)."""
        return (self.phase_cycles - self.offset(leg)) % 1.0

    def leg_phases(self) -> dict[LegName, float]:
        """Every leg's phase."""
        return {leg: self.leg_phase(leg) for leg in LEGS}

    def switch_to(self, gait: Gait) -> GaitClock:
        """Start blending towards ``gait`` from where the clock is now (no change if already there)."""
        if gait == self.target:
            return self
        if self.target.name == "stand" and self.blend >= 1.0:  # every foot is down: start the new gait at once
            return GaitClock(0.0, gait, gait)
        return replace(self, source=self.mixed(), target=gait, blend=0.0)

    def step(self, dt_s: float) -> GaitClock:
        """The clock ``dt_s`` seconds later; the blend takes one (blended) cycle."""
        if not math.isfinite(dt_s) or dt_s < 0.0:
            raise ConfigError(f"dt must be finite and >= 0, got {dt_s!r}", dt_s=dt_s)
        cycles = dt_s / self.period_s
        return replace(
            self,
            phase_cycles=(self.phase_cycles + cycles) % 1.0,
            blend=min(1.0, self.blend + cycles),
        )
