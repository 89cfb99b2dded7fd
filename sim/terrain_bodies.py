"""The pybullet bodies of a :class:`mulebot.terrain.Terrain`: static, with the ground's friction."""

from __future__ import annotations

from types import ModuleType
from typing import Final

from mulebot.robot.kinematics import pitch_quaternion_xyzw
from mulebot.terrain import (
    ROUGH_SPACING_M,
    ROUGH_X_RANGE_M,
    ROUGH_Y_RANGE_M,
    Box,
    Terrain,
    feature_boxes,
    rough_heights,
)

GROUND_LATERAL_FRICTION: Final = 1.0
"""Lateral (Coulomb) friction coefficient of every terrain body. Bullet multiplies the two bodies'
coefficients, so with the feet also at 1.0 the foot-ground contact has μ = 1.0."""
TERRAIN_RGBA: Final = (0.55, 0.6, 0.55, 1.0)


def build_terrain(p: ModuleType, client: int, terrain: Terrain, seed: int) -> tuple[int, ...]:
    """Create ``terrain``'s bodies in ``client`` and return their ids (the ground plane first).

    ``seed`` picks a rough terrain's noise when the terrain string gave none.
    """
    ground_z_m = -terrain.value if terrain.kind == "rough" else 0.0  # under the rough grid's lowest point
    plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client)
    bodies = [p.createMultiBody(0, plane, basePosition=(0.0, 0.0, ground_z_m), physicsClientId=client)]
    bodies += [_box(p, client, box) for box in feature_boxes(terrain)]
    if terrain.kind == "rough":
        bodies.append(_heightfield(p, client, terrain.value, seed if terrain.seed is None else terrain.seed))
    for body in bodies:
        p.changeDynamics(body, -1, lateralFriction=GROUND_LATERAL_FRICTION, physicsClientId=client)
        p.changeVisualShape(body, -1, rgbaColor=TERRAIN_RGBA, physicsClientId=client)
    return tuple(bodies)


def _box(p: ModuleType, client: int, box: Box) -> int:
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=box.half_extents_m, physicsClientId=client)
    return int(
        p.createMultiBody(
            0,
            shape,
            basePosition=box.centre_m,
            baseOrientation=pitch_quaternion_xyzw(box.pitch_rad),
            physicsClientId=client,
        )
    )


def _heightfield(p: ModuleType, client: int, amplitude_m: float, seed: int) -> int:
    heights = rough_heights(amplitude_m, seed)
    n_y, n_x = heights.shape
    shape = p.createCollisionShape(
        p.GEOM_HEIGHTFIELD,
        meshScale=(ROUGH_SPACING_M, ROUGH_SPACING_M, 1.0),
        heightfieldData=heights.ravel().tolist(),
        numHeightfieldRows=n_x,  # pybullet's "rows" run along x: data index = ix + iy * n_x
        numHeightfieldColumns=n_y,
        physicsClientId=client,
    )
    # pybullet centres the grid on the body origin, in z on (min + max) / 2: shift so height h is at world z = h.
    centre = (
        0.5 * (ROUGH_X_RANGE_M[0] + ROUGH_X_RANGE_M[1]),
        0.5 * (ROUGH_Y_RANGE_M[0] + ROUGH_Y_RANGE_M[1]),
        0.5 * (float(heights.min()) + float(heights.max())),
    )
    return int(p.createMultiBody(0, shape, basePosition=centre, physicsClientId=client))
