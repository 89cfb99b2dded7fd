"""The swing-foot curve in a leg's plane: from lift-off to touchdown over a clearance, as (x, z) in metres.

Horizontal motion is a cubic Hermite curve whose end velocities equal the stance velocity (the foot moves
back at the hip's ground speed), so the foot's velocity relative to the ground is zero at lift-off and at
touchdown: no scuff, no kick. Height is the straight line between the end heights plus a clearance bump
``h sin²(πs)``: zero vertical speed at both ends, so a position-controlled leg does not stamp when it lands
(a steeper bump threw this light robot about in the sim). The curve is continuous in its end points, so a
touchdown point that moves during the swing (velocity feedback) moves the foot continuously.
"""

from __future__ import annotations

import math

Point2 = tuple[float, float]


def min_jerk(s: float) -> float:
    """10s³ - 15s⁴ + 6s⁵ on [0, 1], clamped outside."""
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def clearance_bump(s: float) -> float:
    """sin²(πs) on [0, 1]: 0 at the ends, 1 at mid-swing; 0 outside."""
    if s <= 0.0 or s >= 1.0:
        return 0.0
    return math.sin(math.pi * s) ** 2


def hermite(x0: float, x1: float, slope: float, s: float) -> float:
    """The cubic from ``x0`` to ``x1`` on s in [0, 1] with slope dx/ds = ``slope`` at both ends (clamped s)."""
    s = min(1.0, max(0.0, s))
    s2, s3 = s * s, s * s * s
    return x0 * (2 * s3 - 3 * s2 + 1) + x1 * (3 * s2 - 2 * s3) + slope * (s3 - 2 * s2 + s) + slope * (s3 - s2)


def swing_point(
    start_xz_m: Point2, end_xz_m: Point2, clearance_m: float, progress: float, stance_dx_m: float = 0.0
) -> Point2:
    """The swing foot at ``progress`` in [0, 1], lifted by ``clearance_m`` above the higher end.

    ``stance_dx_m`` is how far a stance foot would move (relative to the hip) over the swing's duration:
    the end slopes, so the foot leaves and meets the ground at the ground's speed.
    """
    x = hermite(start_xz_m[0], end_xz_m[0], stance_dx_m, progress)
    b = min_jerk(progress)
    top = max(start_xz_m[1], end_xz_m[1])
    z_line = start_xz_m[1] + (end_xz_m[1] - start_xz_m[1]) * b
    z = z_line + (top + clearance_m - z_line) * clearance_bump(progress)
    return (x, z)
