"""Gait patterns: each leg's footfall phase offset, the duty factor, the cycle period and the swing clearance.

Phase convention: a leg's phase is ``(global phase - its offset) mod 1``; the leg is in stance for
phase in ``[0, duty)`` and swings for ``[duty, 1)``, so an offset is the leg's touchdown (footfall) time
in cycles after the left front leg's. The patterns follow the report's section 9 (legs numbered
1 left_front, 2 right_front, 3 right_rear, 4 left_rear, as ``mulebot.robot.names.LEGS``):

* walk (the crawl): footfalls in the 1-3-2-4 order a quarter cycle apart, three or four feet always down.
  Duty must exceed 0.75: the order needs the body shifted across a diagonal before every swing, and only
  the four-foot phases between swings leave time for it (``crawl.py``);
* trot: diagonal pairs (1+3, 2+4) half a cycle apart, with short four-foot phases;
* pace: lateral pairs; bound: the front pair, then the rear pair. Both support the body on a line 0.10 m
  from the CoM, so they stay up only stepping fast with low clearance. The bound's swing must outlast the
  analysis' footfall filter, or its early touchdowns go uncounted; it keeps contact (``keep_m``,
  ``legs.py``), without which its hops grow;
* canter (three-beat): the right rear strikes off, then the left rear + right front diagonal, then the
  left front lead, each a quarter cycle after the last. Its duty is above the report's so the single-foot
  phases stay short enough that the body does not hop, and it keeps contact so the tripod's third foot
  stays down during a single-leg swing;
* gallop (four-beat, transverse): right rear, left rear a split later, right front, then the left front
  lead, with contact keeping. It has no suspension, which the report's gallop has: these position-servo
  legs cannot vault the body.

``keep_m`` (contact keeping) is on only for the gaits it was measured to help, and ``press_m`` (the press
after an early touchdown) only for the crawl. What was tried and measured for each choice is in
docs/decisions/ (``bound.md``, ``canter.md``, ``gallop.md``, ``pace.md``, ``contact-keeping.md``,
``touchdown-press.md``, ``crawl-statics.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

from mulebot.errors import ConfigError
from mulebot.robot.names import LEGS, LegName
from mulebot.schemas.commands import GaitName


@dataclass(frozen=True)
class Gait:
    """One gait: footfall offsets (cycles, left_front = 0), duty factor, period (s), swing clearance (m), and
    the pre-lift unloading: how far (m) a stance foot rises over the last ``unload_s`` seconds before it lifts;
    the proportional gain of the leveling (rad of ground-plane tilt per rad of attitude error); how far (m)
    a stance foot that lost contact may extend to follow the ground (contact keeping, ``legs.py``; 0: off);
    and how far (m) at most a foot that touched down early is pressed on towards the stance height (``legs.py``)."""

    name: GaitName
    offsets_cycles: tuple[float, float, float, float]  # in mulebot.robot.names.LEGS order
    duty: float
    period_s: float
    swing_height_m: float
    unload_m: float = 0.0
    unload_s: float = 0.0
    level_kp: float = 0.0
    keep_m: float = 0.0
    press_m: float = 0.0

    def __post_init__(self) -> None:
        values: list[float] = [*self.offsets_cycles, self.duty, self.period_s, self.swing_height_m]
        values += [self.unload_m, self.unload_s, self.level_kp, self.keep_m, self.press_m]
        if not all(math.isfinite(v) for v in values):
            raise ConfigError(f"gait {self.name!r}: every parameter must be finite", gait=self.name)
        lengths_m = (self.swing_height_m, self.unload_m, self.keep_m, self.press_m)
        if not 0.0 < self.duty <= 1.0 or self.period_s <= 0.0 or min(lengths_m) < 0.0:
            raise ConfigError(
                f"gait {self.name!r}: need 0 < duty <= 1, period > 0, clearance, unloading, keeping, press >= 0",
                gait=self.name,
                duty=self.duty,
                period_s=self.period_s,
                swing_height_m=self.swing_height_m,
                unload_m=self.unload_m,
                keep_m=self.keep_m,
                press_m=self.press_m,
            )
        if self.unload_s < 0.0 or (self.unload_m > 0.0 and self.unload_s <= 0.0):
            raise ConfigError(f"gait {self.name!r}: unloading needs a time > 0", gait=self.name, unload_s=self.unload_s)

    def offset(self, leg: LegName) -> float:
        """The footfall phase offset of ``leg`` in cycles, in [0, 1)."""
        return self.offsets_cycles[LEGS.index(leg)] % 1.0

    def stance_count(self, phase_cycles: float) -> int:
        """How many feet this pattern has down at global phase ``phase_cycles``."""
        return sum(1 for leg in LEGS if (phase_cycles - self.offset(leg)) % 1.0 < self.duty)


def _offsets(lf: float, rf: float, rr: float, lr: float) -> tuple[float, float, float, float]:
    return (lf, rf, rr, lr)


GAITS: Final[dict[GaitName, Gait]] = {
    "stand": Gait("stand", _offsets(0.0, 0.0, 0.0, 0.0), 1.0, 1.0, 0.0),
    "walk": Gait("walk", _offsets(0.0, 0.5, 0.25, 0.75), 0.9, 2.6, 0.02, 0.0015, 0.15, 0.1, press_m=0.002),
    "trot": Gait("trot", _offsets(0.0, 0.5, 0.0, 0.5), 0.65, 0.4, 0.03),
    "pace": Gait("pace", _offsets(0.0, 0.5, 0.5, 0.0), 0.6, 0.2, 0.02),
    "bound": Gait("bound", _offsets(0.0, 0.0, 0.5, 0.5), 0.55, 0.2, 0.015, keep_m=0.01),
    "canter": Gait("canter", _offsets(0.0, 0.75, 0.5, 0.75), 0.7, 0.3, 0.02, keep_m=0.01),
    "gallop": Gait("gallop", _offsets(0.0, 0.9, 0.5, 0.6), 0.6, 0.5, 0.03, keep_m=0.02),
}
"""The built-in gaits by name; ``stand`` keeps every foot down."""


GAIT_ALIASES: Final[dict[str, GaitName]] = {"crawl": "walk"}
"""Other names a command line accepts: the report calls the statically stable gait "walk"; "crawl" is its
name in the legged-robotics literature (and in this code's ``crawl.py``)."""


def canonical_gait_name(name: str) -> str:
    """``name`` with an alias resolved to the gait it names; any other name unchanged."""
    return GAIT_ALIASES.get(name, name)


def gait_named(name: str) -> Gait:
    """The built-in gait ``name``; a clear error listing the valid names otherwise."""
    if name not in GAITS:
        raise ConfigError(f"no gait named {name!r}; choose one of {list(GAITS)}", gait=name, valid=list(GAITS))
    return GAITS[name]


def wrap_cycles(delta: float) -> float:
    """A phase difference mapped to [-0.5, 0.5)."""
    return (delta + 0.5) % 1.0 - 0.5
