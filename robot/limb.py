"""Exact kinematics of a planar pitch chain: the one core that both the legs and the arms use.

Every joint of mulebot turns about the base's +y axis, so a limb is a serial chain of links in the
x-z plane through its first joint. With ``u`` the direction of the chain at zero angles and
``v = y × u``, link ``i`` points along ``cos(Θ_i) u + sin(Θ_i) v`` where ``Θ_i`` is the sum of the
first ``i`` joint angles. The distal frame's orientation is a rotation about +y by ``Θ_n``.

Scalar functions use :mod:`math` (fast per call); the ``*_batch`` forms take numpy arrays.
Inverse kinematics is closed form: two links by the law of cosines, a third link by subtracting it
along the requested distal pitch first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Vec3 = tuple[float, float, float]

PLANE_TOLERANCE_M = 1e-6
"""How far off its plane a target may lie and still count as in the plane."""


def wrap_angle_rad(angle_rad: float) -> float:
    """The angle mapped to (-π, π]."""
    wrapped = math.remainder(angle_rad, math.tau)
    return math.pi if wrapped == -math.pi else wrapped


def wrap_angle_rad_batch(angle_rad: FloatArray) -> FloatArray:
    """:func:`wrap_angle_rad` over an array."""
    wrapped: FloatArray = np.remainder(angle_rad + math.pi, math.tau) - math.pi
    return np.where(wrapped == -math.pi, math.pi, wrapped)


@dataclass(frozen=True)
class PlanarLimb:
    """A serial chain of pitch joints about +y, rooted at ``origin_in_base_m``.

    ``zero_direction`` is the unit vector ``u`` (in the x-z plane) the chain points along when every
    joint is at zero. ``lengths_m`` are the link lengths from the first joint to the distal frame.
    """

    name: str
    origin_in_base_m: Vec3
    zero_direction: tuple[float, float]  # (x, z) components of u
    lengths_m: tuple[float, ...]

    @property
    def v_direction(self) -> tuple[float, float]:
        """The (x, z) components of ``v = y × u``: where a positive angle turns the chain."""
        ux, uz = self.zero_direction
        return (uz, -ux)

    @property
    def reach_m(self) -> tuple[float, float]:
        """The (min, max) distance from the first joint to the end of the second link."""
        l1, l2 = self.lengths_m[0], self.lengths_m[1]
        return abs(l1 - l2), l1 + l2

    def plane_offset_m(self, point_in_base_m: Vec3) -> float:
        """Signed distance of a point from the limb's plane (along +y)."""
        return point_in_base_m[1] - self.origin_in_base_m[1]

    def to_plane(self, point_in_base_m: Vec3) -> tuple[float, float]:
        """A base-frame point as (u, v) coordinates relative to the first joint."""
        dx = point_in_base_m[0] - self.origin_in_base_m[0]
        dz = point_in_base_m[2] - self.origin_in_base_m[2]
        (ux, uz), (vx, vz) = self.zero_direction, self.v_direction
        return dx * ux + dz * uz, dx * vx + dz * vz

    def from_plane(self, u: float, v: float) -> Vec3:
        """(u, v) plane coordinates as a base-frame point."""
        (ux, uz), (vx, vz) = self.zero_direction, self.v_direction
        ox, oy, oz = self.origin_in_base_m
        return (ox + u * ux + v * vx, oy, oz + u * uz + v * vz)

    def forward(self, angles_rad: tuple[float, ...]) -> tuple[Vec3, float]:
        """The distal frame's position in the base frame and its pitch about +y (rad)."""
        u = v = theta = 0.0
        for length, angle in zip(self.lengths_m, angles_rad, strict=True):
            theta += angle
            u += length * math.cos(theta)
            v += length * math.sin(theta)
        return self.from_plane(u, v), theta

    def forward_batch(self, angles_rad: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Batch :meth:`forward`: angles of shape (N, n_links) → positions (N, 3) and pitches (N,)."""
        theta = np.cumsum(np.asarray(angles_rad, dtype=np.float64), axis=1)
        lengths = np.asarray(self.lengths_m)
        u = (lengths * np.cos(theta)).sum(axis=1)
        v = (lengths * np.sin(theta)).sum(axis=1)
        (ux, uz), (vx, vz) = self.zero_direction, self.v_direction
        ox, oy, oz = self.origin_in_base_m
        points = np.empty((theta.shape[0], 3))
        points[:, 0] = ox + u * ux + v * vx
        points[:, 1] = oy
        points[:, 2] = oz + u * uz + v * vz
        return points, theta[:, -1]


def solve_two_link(u: float, v: float, l1: float, l2: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Closed-form 2R IK for a reachable (u, v): ((q1, q2 ≥ 0), (q1, q2 ≤ 0)), angles in (-π, π].

    The caller checks reach first; cos q2 is clamped to [-1, 1] only to absorb rounding at the
    workspace boundary.
    """
    cos_q2 = (u * u + v * v - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    q2 = math.acos(min(1.0, max(-1.0, cos_q2)))
    base = math.atan2(v, u)
    sin_q2 = math.sin(q2)
    cos_q2c = math.cos(q2)
    offset = math.atan2(l2 * sin_q2, l1 + l2 * cos_q2c)
    return (wrap_angle_rad(base - offset), q2), (wrap_angle_rad(base + offset), -q2)


def solve_two_link_batch(
    u: FloatArray, v: FloatArray, l1: float, l2: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Batch :func:`solve_two_link`: (q1 of the q2 ≥ 0 branch, q1 of the q2 ≤ 0 branch, |q2|), in (-π, π]."""
    cos_q2 = (u * u + v * v - (l1 * l1 + l2 * l2)) * (1.0 / (2.0 * l1 * l2))
    np.clip(cos_q2, -1.0, 1.0, out=cos_q2)
    q2 = np.arccos(cos_q2)
    base = np.arctan2(v, u)
    offset = np.arctan2(l2 * np.sqrt(1.0 - cos_q2 * cos_q2), l1 + l2 * cos_q2)
    return _wrap_near(base - offset), _wrap_near(base + offset), q2


def _wrap_near(angle_rad: FloatArray) -> FloatArray:
    """Wrap angles known to lie in (-2π, 2π) to (-π, π]; cheaper than a full remainder."""
    angle_rad[angle_rad > math.pi] -= math.tau
    angle_rad[angle_rad <= -math.pi] += math.tau
    return angle_rad
