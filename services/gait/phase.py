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
from dataclasses import dataclass, fields
from functools import cached_property, lru_cache

from mulebot.errors import ConfigError
from mulebot.robot.names import LEGS, LegName
from mulebot.services.gait.gaits import Gait, wrap_cycles

BLENDED = tuple(f.name for f in fields(Gait) if f.name not in ("name", "offsets_cycles"))
"""The gait parameters that blend linearly (duty, period, clearance, ...); the offsets go the short way round."""


def smoothstep(x: float) -> float:
    """3x² - 2x³ on [0, 1], clamped outside."""
    x = min(1.0, max(0.0, x))
    return x * x * (3.0 - 2.0 * x)


@lru_cache(maxsize=64)
def _blended(source: Gait, target: Gait, weight: float) -> Gait:
    """``target`` named, with ``source``'s parameters blended in at ``weight`` of ``target``: the offsets along
    the shorter way round, every other parameter linearly. Kept for the few blends in use (a gait held, each
    weight of a blend once), since a step asks for it several times and every clock of a held gait has the same."""

    def mix(name: str) -> float:
        a, b = getattr(source, name), getattr(target, name)
        return float(a + weight * (b - a))

    pairs = zip(source.offsets_cycles, target.offsets_cycles, strict=True)
    offsets = tuple((a % 1.0 + weight * wrap_cycles(b % 1.0 - a % 1.0)) % 1.0 for a, b in pairs)
    return Gait(target.name, offsets, **{name: mix(name) for name in BLENDED})  # type: ignore[arg-type]


@dataclass(frozen=True)
class GaitClock:
    """The global phase (cycles, in [0, 1)) and the blend from ``source`` to ``target`` (0: source, 1: target)."""

    phase_cycles: float
    source: Gait
    target: Gait
    blend: float = 1.0

    @cached_property
    def weight(self) -> float:
        """The smoothstep weight of ``target`` in the blend."""
        return smoothstep(self.blend)

    @cached_property
    def _offsets(self) -> tuple[float, ...]:
        """The blended footfall offsets (cycles), in :data:`~mulebot.robot.names.LEGS` order."""
        return _blended(self.source, self.target, self.weight).offsets_cycles

    def offset(self, leg: LegName) -> float:
        """The blended footfall offset of ``leg`` (cycles)."""
        return self._offsets[LEGS.index(leg)]

    @cached_property
    def period_s(self) -> float:
        """The blended cycle period (s)."""
        return _blended(self.source, self.target, self.weight).period_s

    def mixed(self) -> Gait:
        """The gait as blended now: the target's name, the blended offsets and every other parameter blended."""
        return _blended(self.source, self.target, self.weight)

    def leg_phase(self, leg: LegName) -> float:
        """The phase of ``leg`` in its own cycle (0 = touchdown), in [0, 1)."""
        return (self.phase_cycles - self._offsets[LEGS.index(leg)]) % 1.0

    def leg_phases(self) -> dict[LegName, float]:
        """Every leg's phase."""
        phase = self.phase_cycles
        return {leg: (phase - offset) % 1.0 for leg, offset in zip(LEGS, self._offsets, strict=True)}

    def switch_to(self, gait: Gait) -> GaitClock:
        """Start blending towards ``gait`` from where the clock is now (no change if already there)."""
        if gait == self.target:
            return self
        if self.target.name == "stand" and self.blend >= 1.0:  # every foot is down: start the new gait at once
            return GaitClock(0.0, gait, gait)
        return GaitClock(self.phase_cycles, self.mixed(), gait, 0.0)

    def step(self, dt_s: float) -> GaitClock:
        """The clock ``dt_s`` seconds later; the blend takes one (blended) cycle."""
        if not math.isfinite(dt_s) or dt_s < 0.0:
            raise ConfigError(f"dt must be finite and >= 0, got {dt_s!r}", dt_s=dt_s)
        cycles = dt_s / self.period_s
        return GaitClock((self.phase_cycles + cycles) % 1.0, self.source, self.target, min(1.0, self.blend + cycles))
