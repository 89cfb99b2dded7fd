"""Collision clearance in the arms' x-z plane: the robot's own body and legs, the ground and a doorstep.

Every arm joint pitches about +y, so everything moves in x-z; an obstacle is an axis-aligned x-z box with the
y band it occupies. A carried parcel spans y ±width/2 and meets every box whose band overlaps that; an arm
link lies in its plane (y = ±0.125 m, 0.02 m wide), outboard of the body and the legs, so only the ground and
a doorstep (which span every y) can touch it. The legs are boxes around hip-knee and knee-foot, grown by half
the link width, at the nominal stand (:func:`standing_scene`) or at measured joints (:func:`measured_scene`):
manipulation happens standing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from mulebot.errors import ConfigError
from mulebot.robot.kinematics import arm_limb, leg_limb
from mulebot.robot.limb import FloatArray
from mulebot.robot.names import LEGS, ArmName, leg_joints
from mulebot.robot.pose import stand_leg_targets
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec

MARGIN_M = 0.01
"""Clearance demanded between a carried parcel and every obstacle along a planned carry."""
ARM_MARGIN_M = 0.004
"""Clearance demanded between an arm and the ground or a doorstep: pads beside a low parcel come close to
the ground (an 8 cm parcel leaves a 4 cm pad 2 cm of room), and the arms' tracking error must fit inside it."""
WIDE_Y_M = 10.0


@dataclass(frozen=True)
class Box:
    """An obstacle: x and z extents (m, base frame) and the y band it occupies."""

    name: str
    x_m: tuple[float, float]
    z_m: tuple[float, float]
    y_m: tuple[float, float] = (-WIDE_Y_M, WIDE_Y_M)

    def overlaps_y(self, y_m: tuple[float, float]) -> bool:
        """True when this box's y band overlaps ``y_m``."""
        return self.y_m[0] < y_m[1] and y_m[0] < self.y_m[1]


@dataclass(frozen=True)
class Scene:
    """The obstacles around a standing robot, in its base frame: its own parts, the ground, any extra boxes."""

    robot_parts: tuple[Box, ...]
    ground_z_m: float
    extra: tuple[Box, ...] = field(default=())

    def with_box(self, box: Box) -> Scene:
        """This scene plus ``box`` (a doorstep, say)."""
        return Scene(self.robot_parts, self.ground_z_m, (*self.extra, box))


@lru_cache(maxsize=8)
def standing_scene(spec: RobotSpec = DEFAULT_SPEC) -> Scene:
    """The robot in its nominal stand on flat ground."""
    return measured_scene(stand_leg_targets(spec), spec)


def measured_scene(joint_positions_rad: Mapping[str, float], spec: RobotSpec = DEFAULT_SPEC) -> Scene:
    """The robot with its legs at ``joint_positions_rad`` (e.g. the measured joints; other names are ignored).

    After a walk the legs are not at the nominal stand (the stand keeps the gait's CoM offset for a payload, so
    the front knees sit further forward), and a parcel set down in front passes close to them.
    Raises :class:`ConfigError` when a leg joint is missing or not finite.
    """
    b = spec.body
    parts = [
        Box("body", (-0.5 * b.length_m, 0.5 * b.length_m), (-0.5 * b.height_m, 0.5 * b.height_m), _band(b.width_m)),
        Box(
            "platform",
            (-0.5 * b.platform_length_m, 0.5 * b.platform_length_m),
            (0.5 * b.height_m, spec.platform_top_z_m + b.platform_rim_height_m),
            _band(b.platform_width_m),
        ),
    ]
    half = 0.5 * spec.leg.link_width_m
    for leg in LEGS:
        names = leg_joints(leg)
        angles = tuple(joint_positions_rad.get(name, math.nan) for name in names)
        if not all(math.isfinite(a) for a in angles):
            raise ConfigError(f"the scene needs finite angles of {names}, got {angles}", leg=leg)
        hip = spec.hip_in_base_m(leg)
        limb = leg_limb(leg, spec)
        thigh = limb.lengths_m[0]
        knee = limb.from_plane(thigh * math.cos(angles[0]), thigh * math.sin(angles[0]))
        foot, _ = limb.forward(angles)
        for name, a, c in ((f"{leg}_thigh", hip, knee), (f"{leg}_shank", knee, foot)):
            parts.append(
                Box(
                    name,
                    (min(a[0], c[0]) - half, max(a[0], c[0]) + half),
                    (min(a[2], c[2]) - half, max(a[2], c[2]) + half),
                    (hip[1] - half, hip[1] + half),
                )
            )
    return Scene(tuple(parts), -spec.stand_height_m)


def legs_only(scene: Scene) -> Scene:
    """Only the legs of ``scene`` (no body, platform, ground or extras): what a parcel lowered onto a support
    must still clear while the support itself comes within millimetres."""
    return Scene(tuple(b for b in scene.robot_parts if b.name.startswith(LEGS)), -math.inf)


def _band(width_m: float) -> tuple[float, float]:
    return (-0.5 * width_m, 0.5 * width_m)


def rectangle_gaps_m(
    scene: Scene, centres_xz_m: FloatArray, half_x_m: float, half_z_m: float, y_m: tuple[float, float]
) -> FloatArray:
    """Per rectangle, the smallest gap (m; negative: overlap depth) to the scene's ground and boxes.

    ``centres_xz_m`` (N, 2) are the centres of axis-aligned x-z rectangles of half extents ``half_x_m`` and
    ``half_z_m`` spanning ``y_m``; a box counts only where its y band overlaps ``y_m``.
    """
    centres = np.asarray(centres_xz_m, dtype=np.float64).reshape(-1, 2)
    gaps = centres[:, 1] - half_z_m - scene.ground_z_m
    for box in (*scene.robot_parts, *scene.extra):
        if box.overlaps_y(y_m):
            gaps = np.minimum(gaps, _box_gaps(centres, half_x_m, half_z_m, box))
    return gaps


def nearest_obstacle(
    scene: Scene, centre_xz_m: tuple[float, float], half_x_m: float, half_z_m: float, y_m: tuple[float, float]
) -> str:
    """The name of the obstacle (or ``"ground"``) nearest one rectangle."""
    centre = np.asarray([centre_xz_m], dtype=np.float64)
    best, name = float(centre[0, 1] - half_z_m - scene.ground_z_m), "ground"
    for box in (*scene.robot_parts, *scene.extra):
        if box.overlaps_y(y_m):
            gap = float(_box_gaps(centre, half_x_m, half_z_m, box)[0])
            if gap < best:
                best, name = gap, box.name
    return name


def _box_gaps(centres: FloatArray, half_x: float, half_z: float, box: Box) -> FloatArray:
    """Distance between each rectangle and ``box``; negative (the shallower axis overlap) when they meet."""
    gx = np.maximum(box.x_m[0] - (centres[:, 0] + half_x), (centres[:, 0] - half_x) - box.x_m[1])
    gz = np.maximum(box.z_m[0] - (centres[:, 1] + half_z), (centres[:, 1] - half_z) - box.z_m[1])
    outside = np.hypot(np.maximum(gx, 0.0), np.maximum(gz, 0.0))
    gaps: FloatArray = np.where((gx < 0.0) & (gz < 0.0), np.maximum(gx, gz), outside)
    return gaps


def arm_points_in_base_m(arm: ArmName, angles_rad: FloatArray, spec: RobotSpec = DEFAULT_SPEC) -> FloatArray:
    """Elbow, wrist, tool and the pad's four corners (N, 7, 2: x and z) of ``arm`` at angles (N, 3)."""
    limb = arm_limb(arm, spec)
    q = np.asarray(angles_rad, dtype=np.float64).reshape(-1, 3)
    theta = np.cumsum(q, axis=1)
    lengths = np.asarray(limb.lengths_m)
    u = np.cumsum(lengths * np.cos(theta), axis=1)
    v = np.cumsum(lengths * np.sin(theta), axis=1)
    pitch = theta[:, 2:3]
    along, across = np.array([0.0, -spec.arm.pad_length_m]), 0.5 * spec.arm.pad_height_m * np.array([-1.0, 1.0])
    corner_u = u[:, 2:3] + along.repeat(2)[None, :] * np.cos(pitch) - np.tile(across, 2)[None, :] * np.sin(pitch)
    corner_v = v[:, 2:3] + along.repeat(2)[None, :] * np.sin(pitch) + np.tile(across, 2)[None, :] * np.cos(pitch)
    u, v = np.hstack((u, corner_u)), np.hstack((v, corner_v))
    (ux, uz), (vx, vz) = limb.zero_direction, limb.v_direction
    ox, _, oz = limb.origin_in_base_m
    return np.stack((ox + u * ux + v * vx, oz + u * uz + v * vz), axis=2)


def arm_gaps_m(scene: Scene, arm: ArmName, angles_rad: FloatArray, spec: RobotSpec = DEFAULT_SPEC) -> FloatArray:
    """Per configuration (N, 3), the smallest gap (m) between ``arm`` and the ground or the extra boxes.

    The elbow, wrist and tool count as squares of the link width; the pad's four corners as points.
    """
    points = arm_points_in_base_m(arm, angles_rad, spec)
    n = points.shape[0]
    half = 0.5 * spec.arm.link_width_m
    y = spec.shoulder_in_base_m(arm)[1]
    band = (y - half, y + half)
    probe = Scene((), scene.ground_z_m, scene.extra)
    links = rectangle_gaps_m(probe, points[:, :3].reshape(-1, 2), half, half, band).reshape(n, 3)
    pads = rectangle_gaps_m(probe, points[:, 3:].reshape(-1, 2), 0.0, 0.0, band).reshape(n, 4)
    gaps: FloatArray = np.minimum(links.min(axis=1), pads.min(axis=1))
    return gaps
