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
from dataclasses import dataclass, replace

from mulebot.errors import ConfigError
from robot.names import LEGS, LegName
from services.gait.gaits import Gait, wrap_cycles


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

    def _mix(self, a: float, b: float) -> float:
        return a + self.weight * (b - a)

    @property
    def duty(self) -> float:
        """The blended duty factor."""
        return self._mix(self.source.duty, self.target.duty)

    @property
    def period_s(self) -> float:
        """The blended cycle period (s)."""
        return self._mix(self.source.period_s, self.target.period_s)

    @property
    def swing_height_m(self) -> float:
        """The blended swing clearance (m)."""
        return self._mix(self.source.swing_height_m, self.target.swing_height_m)

    @property
    def unload_m(self) -> float:
        """The blended pre-lift unloading height (m)."""
        return self._mix(self.source.unload_m, self.target.unload_m)

    @property
    def unload_s(self) -> float:
        """The blended pre-lift unloading time (s)."""
        return self._mix(self.source.unload_s, self.target.unload_s)

    @property
    def level_kp(self) -> float:
        """The blended proportional gain of the leveling."""
        return self._mix(self.source.level_kp, self.target.level_kp)

    @property
    def keep_m(self) -> float:
        """The blended contact-keeping extension limit (m)."""
        return self._mix(self.source.keep_m, self.target.keep_m)

    @property
    def press_m(self) -> float:
        """The blended press limit after an early touchdown (m)."""
        return self._mix(self.source.press_m, self.target.press_m)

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
        frozen = Gait(
            self.target.name,
            tuple(self.offset(leg) for leg in LEGS),  # type: ignore[arg-type]
            self.duty,
            self.period_s,
            self.swing_height_m,
            self.unload_m,
            self.unload_s,
            self.level_kp,
            self.keep_m,
            self.press_m,
        )
        return replace(self, source=frozen, target=gait, blend=0.0)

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
