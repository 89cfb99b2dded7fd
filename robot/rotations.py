"""Quaternion helpers (x, y, z, w; Hamilton convention, as ROS, pybullet and Foxglove use). Pure math."""

from __future__ import annotations

import math

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

IDENTITY: Quat = (0.0, 0.0, 0.0, 1.0)


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """The rotation ``a`` then (in a's frame) ``b``: the product a ⊗ b."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_conjugate(q: Quat) -> Quat:
    """The inverse of a unit quaternion."""
    return (-q[0], -q[1], -q[2], q[3])


def rotate(q: Quat, v: Vec3) -> Vec3:
    """``v`` rotated by the unit quaternion ``q`` (a vector in q's frame expressed in the outer frame)."""
    qx, qy, qz, qw = q
    tx = 2.0 * (qy * v[2] - qz * v[1])
    ty = 2.0 * (qz * v[0] - qx * v[2])
    tz = 2.0 * (qx * v[1] - qy * v[0])
    return (
        v[0] + qw * tx + qy * tz - qz * ty,
        v[1] + qw * ty + qz * tx - qx * tz,
        v[2] + qw * tz + qx * ty - qy * tx,
    )


def axis_angle(axis: Vec3, angle_rad: float) -> Quat:
    """The rotation by ``angle_rad`` about the unit vector ``axis``."""
    s = math.sin(0.5 * angle_rad)
    return (axis[0] * s, axis[1] * s, axis[2] * s, math.cos(0.5 * angle_rad))


def compose(parent: tuple[Vec3, Quat], child: tuple[Vec3, Quat]) -> tuple[Vec3, Quat]:
    """The pose ``child`` (given in ``parent``'s frame) expressed in the frame ``parent`` is given in."""
    (pp, pq), (cp, cq) = parent, child
    offset = rotate(pq, cp)
    return (pp[0] + offset[0], pp[1] + offset[1], pp[2] + offset[2]), quat_multiply(pq, cq)
