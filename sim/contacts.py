"""Foot contacts from pybullet contact points: a flag and the total normal force per foot.

Only points between a foot link and a terrain body count; contacts of any other link (a knee or an arm
on the ground) and foot contacts with anything else are ignored.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Final

from mulebot.robot.names import LEGS, LegName

# Fields of a pybullet contact point tuple (``getContactPoints``).
_BODY_B: Final = 2
_LINK_A: Final = 3
_DISTANCE: Final = 8
_NORMAL_FORCE: Final = 9


@dataclass(frozen=True, slots=True)
class FootReadout:
    """One foot: touching the terrain, and the sum of the contact normal forces on it (N, ≥ 0)."""

    in_contact: bool
    normal_force_n: float


@dataclass(frozen=True, slots=True)
class ContactReadout:
    """All four feet at sim time ``stamp_ns``."""

    stamp_ns: int
    feet: dict[LegName, FootReadout]

    @property
    def total_normal_force_n(self) -> float:
        """Sum of the four feet's normal forces, N."""
        return sum(foot.normal_force_n for foot in self.feet.values())


def foot_contacts(
    stamp_ns: int,
    points: Iterable[Sequence[Any]],
    foot_links: Mapping[int, LegName],
    terrain_bodies: frozenset[int],
) -> ContactReadout:
    """Sum the robot's contact ``points`` (body A = the robot) per foot link.

    A foot is in contact when a point with it is at zero or negative distance (touching or penetrating)
    or carries a normal force; pybullet also reports points just inside its contact margin.
    """
    force = dict.fromkeys(LEGS, 0.0)
    touching = dict.fromkeys(LEGS, False)
    for point in points:
        leg = foot_links.get(point[_LINK_A])
        if leg is None or point[_BODY_B] not in terrain_bodies:
            continue
        force[leg] += point[_NORMAL_FORCE]
        touching[leg] = touching[leg] or point[_DISTANCE] <= 0.0 or point[_NORMAL_FORCE] > 0.0
    return ContactReadout(stamp_ns, {leg: FootReadout(touching[leg], force[leg]) for leg in LEGS})
