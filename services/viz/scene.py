"""Pure: ``foxglove.SceneUpdate`` entities for the terrain, the support polygon and the CoM projection."""

from __future__ import annotations

from collections.abc import Mapping

from mulebot.robot.names import LEGS, LegName
from mulebot.robot.rotations import Quat, Vec3, axis_angle, rotate
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.foxglove import (
    LINE_LOOP,
    Color,
    CubePrimitive,
    LinePrimitive,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Time,
    Vector3,
)
from mulebot.schemas.state import ObjectStates
from mulebot.services.viz.transforms import WORLD_FRAME
from mulebot.terrain import Terrain, feature_boxes

GROUND_SIZE_M = 8.0
TERRAIN_COLOR = Color(r=0.55, g=0.55, b=0.5, a=1.0)
SUPPORT_COLOR = Color(r=0.1, g=0.8, b=0.2, a=1.0)
COM_COLOR = Color(r=0.9, g=0.1, b=0.1, a=1.0)
PARCEL_COLOR = Color(r=0.72, g=0.52, b=0.3, a=1.0)


def _pose(position: Vec3, rotation: Quat = (0.0, 0.0, 0.0, 1.0)) -> Pose:
    return Pose(
        position=Vector3(x=position[0], y=position[1], z=position[2]),
        orientation=Quaternion(x=rotation[0], y=rotation[1], z=rotation[2], w=rotation[3]),
    )


def terrain_scene(terrain: Terrain, stamp_ns: int) -> SceneUpdate:
    """The ground and the terrain's static boxes (slope ramp, steps) in the world frame.

    A rough heightfield is drawn as the flat ground only; its noise is not sent.
    """
    stamp = Time.from_ns(stamp_ns)
    cubes = [
        CubePrimitive(
            pose=_pose((0.0, 0.0, -0.005)), size=Vector3(x=GROUND_SIZE_M, y=GROUND_SIZE_M, z=0.01), color=TERRAIN_COLOR
        )
    ]
    for box in feature_boxes(terrain):
        hx, hy, hz = box.half_extents_m
        cubes.append(
            CubePrimitive(
                pose=_pose(box.centre_m, axis_angle((0.0, 1.0, 0.0), box.pitch_rad)),
                size=Vector3(x=2 * hx, y=2 * hy, z=2 * hz),
                color=TERRAIN_COLOR,
            )
        )
    entity = SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="terrain", cubes=cubes)
    return SceneUpdate(entities=[entity])


def support_scene(
    base_in_world: tuple[Vec3, Quat],
    feet_in_base_m: Mapping[LegName, Vec3],
    in_contact: Mapping[LegName, bool],
    com_in_base_m: Vec3,
    stamp_ns: int,
) -> SceneUpdate:
    """The support polygon (stance feet' ground points, in the world frame) and the CoM's ground projection."""
    (bx, by, bz), q = base_in_world
    radius = DEFAULT_SPEC.leg.foot_radius_m
    points = []
    for leg in LEGS:  # the report's order 1-3-2-4 is not a polygon order; LF, RF, RR, LR goes round
        if in_contact.get(leg, False) and leg in feet_in_base_m:
            fx, fy, fz = rotate(q, feet_in_base_m[leg])
            points.append(Point3(x=bx + fx, y=by + fy, z=bz + fz - radius))
    cx, cy, cz = rotate(q, com_in_base_m)
    ground_z = min((p.z for p in points), default=bz + cz)
    stamp = Time.from_ns(stamp_ns)
    lines = (
        [
            LinePrimitive(
                type=LINE_LOOP, pose=_pose((0.0, 0.0, 0.0)), thickness=0.004, points=points, color=SUPPORT_COLOR
            )
        ]
        if len(points) >= 2
        else []
    )
    com = SpherePrimitive(
        pose=_pose((bx + cx, by + cy, ground_z)), size=Vector3(x=0.015, y=0.015, z=0.015), color=COM_COLOR
    )
    entity = SceneEntity(timestamp=stamp, frame_id=WORLD_FRAME, id="support", lines=lines, spheres=[com])
    return SceneUpdate(entities=[entity])


def objects_scene(objects: ObjectStates) -> SceneUpdate:
    """One cube per tracked object (the parcels), in the world frame, as the sim reports them."""
    cubes = [
        CubePrimitive(
            pose=_pose(o.position_m, o.orientation_xyzw),
            size=Vector3(x=o.size_m[0], y=o.size_m[1], z=o.size_m[2]),
            color=PARCEL_COLOR,
        )
        for o in objects.objects.values()
    ]
    entity = SceneEntity(timestamp=Time.from_ns(objects.stamp_ns), frame_id=WORLD_FRAME, id="parcels", cubes=cubes)
    return SceneUpdate(entities=[entity])
