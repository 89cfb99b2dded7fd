"""Gait patterns: each leg's footfall phase offset, the duty factor, the cycle period and the swing clearance.

Phase convention: a leg's phase is ``(global phase - its offset) mod 1``; the leg is in stance for
phase in ``[0, duty)`` and swings for ``[duty, 1)``, so an offset is the leg's touchdown (footfall) time
in cycles after the left front leg's. The patterns follow the report's section 9 (legs numbered
1 left_front, 2 right_front, 3 right_rear, 4 left_rear, as ``mulebot.robot.names.LEGS``):

* walk: footfalls in the 1-3-2-4 order a quarter cycle apart, three or four feet always down
  (duty ≥ 0.75; 0.9 leaves the four-foot phases in which the body shifts, see ``crawl.py``);
* trot: diagonal pairs (1+3, 2+4) half a cycle apart, duty 0.65 (short four-foot phases);
* pace: lateral pairs, bound: front pair then rear pair; both support the body on a line 0.10 m from the
  CoM, so they only survive stepping fast (0.2 s cycle) with low clearance; the bound keeps contact
  (``keep_m``, ``legs.py``) and lifts 1.5 cm: without keeping its hops grew until it fell in 3 s; with it
  2 cm of clearance pitched it to 25° and hardly moved it, and of 9 runs (0.25, 0.3, 0.35 m/s × keeping
  8, 10, 12 mm) 1.5 cm passed 7, 1.2 cm 5 and 1.8 cm 4; after the sim's contact fix (``mulebot.sim.world``) and
  the start at phase 0 it passed 2 of 3 start times, and 1.0-1.3 cm of clearance ranged from 0 to 3 of 3;
  with the sim's softer leg servos (``mulebot.sim.world``) and faster keeping (``legs.py``) it stepped its cycle at
  5 of 6 start times at duty 0.6; duty 0.55 (a 90 ms swing, longer than the analysis' 60 ms footfall filter)
  passes 7 of 7 and 5 of 5 through the stack, at 0.11-0.14 m/s (docs/walking.md);
* canter (three-beat): the right rear strikes off, then the left rear + right front diagonal, then the
  left front lead, each a quarter cycle after the last. Duty 0.7 at a 0.3 s cycle, with contact keeping:
  at the report's duty 0.6 (0.25 s) the pattern has two single-foot phases of 0.15 cycle, the body hopped
  (at moments all four feet off), and the contacts showed nearly twice the planned footfalls; at 0.7 those
  phases shrink to 0.05 cycle, and keeping holds down the tripod's third foot, which otherwise rocks off
  during a single-leg swing;
* gallop (four-beat, transverse): right rear, left rear a split later, right front, then the left front
  lead. Duty 0.6 at a 0.5 s cycle, with 20 mm of contact keeping: there is no suspension, which the report's
  gallop has (duty 0.35 gave 0.15 cycle of it, and the body bounced off the ground in the middle of stances;
  duty 0.4 kept 0.1 cycle of it, but missed its offsets at 2 of 6 start times). At duty 0.5 every landing
  bounced off the ground for 30-80 ms and the right front touched down twice a cycle (measured cycle
  0.35-0.40 s); at 0.6, with the sim's softer leg servos and keeping 20 mm at 0.3 m/s, the measured cycle is
  0.500 s at 7 of 7 start times. The feet land 0.09-0.12 cycle early (the body sinks ~13 mm on two feet),
  except the right front. Against the left front, it lands 0.08-0.09 cycle late, so the front split nearly
  closes: 5-9 ms where the plan has 50 (docs/walking.md).

``keep_m`` (contact keeping) is on only where it was measured to help: on the stiff legs the pace went slower
with it, and on the soft ones three times faster but veering (up to 1.5 rad of heading in 30 s); the crawl
and the trot keep the behaviour they were tuned with. ``press_m`` (the press after an early touchdown) is
the crawl's: it took the crawl's margin from 2 of 6 start times to 6 of 6, and with it the gallop's offsets
(duty 0.5, stiff legs) went from 0.084-0.095 to 0.117-0.133 cycle off.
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


def gait_named(name: str) -> Gait:
    """The built-in gait ``name``; a clear error listing the valid names otherwise."""
    if name not in GAITS:
        raise ConfigError(f"no gait named {name!r}; choose one of {list(GAITS)}", gait=name, valid=list(GAITS))
    return GAITS[name]


def wrap_cycles(delta: float) -> float:
    """A phase difference mapped to [-0.5, 0.5)."""
    return (delta + 0.5) % 1.0 - 0.5
