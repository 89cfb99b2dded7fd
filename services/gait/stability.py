"""Static stability: the support polygon of the stance feet and the margin of the CoM projection inside it.

Margin = signed distance (m) from the CoM's ground projection to the nearest edge of the support polygon:
positive inside, negative outside. With fewer than three stance feet there is no polygon and the margin is
``-inf`` (statically unstable by definition). Points are (x, y) in any one horizontal frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Point = tuple[float, float]


def _cross(o: Point, a: Point, b: Point) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points: Sequence[Point]) -> list[Point]:
    """The convex hull, counter-clockwise, without collinear points (Andrew's monotone chain)."""
    pts = sorted(set(points))
    if len(pts) <= 2:
        return pts
    lower: list[Point] = []
    for p in pts:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], p) <= 0.0:
            lower.pop()
        lower.append(p)
    upper: list[Point] = []
    for p in reversed(pts):
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], p) <= 0.0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def stability_margin_m(com_xy: Point, support_xy: Sequence[Point]) -> float:
    """Signed distance from ``com_xy`` to the nearest edge of the hull of ``support_xy`` (inside positive)."""
    hull = convex_hull(support_xy)
    if len(hull) < 3:
        return -math.inf
    margin = math.inf
    for i, a in enumerate(hull):
        b = hull[(i + 1) % len(hull)]
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        margin = min(margin, _cross(a, b, com_xy) / length)
    return margin
