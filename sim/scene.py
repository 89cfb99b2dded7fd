"""Props added to a running :class:`.world.SimWorld`: parcels, a doorstep and waypoint markers.

These functions add bodies to the world's pybullet client; :meth:`SimWorld.reset` removes them all (it
rebuilds the simulation), so add them again after a reset.

Friction (Bullet multiplies the two surfaces' lateral coefficients): a parcel has
:data:`PARCEL_LATERAL_FRICTION` (0.8); the gripper pads keep pybullet's default 0.5, so pad on parcel is
μ = 0.4; the ground and a doorstep have 1.0 (as the terrain), so parcel on ground is μ = 0.8. A parcel also has
a spinning (torsional) friction of :data:`PARCEL_SPINNING_FRICTION_M`, standing for the torsion a pad's 4 cm
contact patch resists (Bullet's contact points resist little): without it a clamped parcel turns about the pad
axis during a carry (docs/decisions/parcel-spinning-friction.md).

A parcel is held only by the pads' squeeze and friction, as the real robot would hold it: nothing welds it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from mulebot.robot.names import ArmName, gripper_joint
from mulebot.sim.readouts import Quat, Vec3
from mulebot.sim.world import SimWorld

PARCEL_LATERAL_FRICTION: Final = 0.8
PARCEL_SPINNING_FRICTION_M: Final = 0.012
DOORSTEP_LATERAL_FRICTION: Final = 1.0
PARCEL_RGBA: Final = (0.75, 0.6, 0.4, 1.0)
DOORSTEP_RGBA: Final = (0.5, 0.45, 0.4, 1.0)
_NORMAL_FORCE: Final = 9
_LINK_A: Final = 3


@dataclass(frozen=True)
class ParcelBody:
    """A parcel in the world: its body id, size (x length, y width, z height, m) and mass (kg)."""

    body_id: int
    size_m: Vec3
    mass_kg: float


def add_parcel(world: SimWorld, size_m: Vec3, mass_kg: float, centre_m: Vec3, yaw_rad: float = 0.0) -> ParcelBody:
    """A solid box parcel with its centre at ``centre_m`` (world frame) and yaw ``yaw_rad`` about z."""
    p, client = world.pybullet, world.client
    half = tuple(0.5 * s for s in size_m)
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=PARCEL_RGBA, physicsClientId=client)
    body = p.createMultiBody(
        mass_kg,
        shape,
        visual,
        basePosition=centre_m,
        baseOrientation=p.getQuaternionFromEuler((0.0, 0.0, yaw_rad)),
        physicsClientId=client,
    )
    p.changeDynamics(
        body,
        -1,
        lateralFriction=PARCEL_LATERAL_FRICTION,
        spinningFriction=PARCEL_SPINNING_FRICTION_M,
        physicsClientId=client,
    )
    return ParcelBody(int(body), size_m, mass_kg)


def parcel_pose(world: SimWorld, parcel: ParcelBody) -> tuple[Vec3, Quat]:
    """The parcel's centre (world frame, m) and orientation (x, y, z, w)."""
    position, orientation = world.pybullet.getBasePositionAndOrientation(parcel.body_id, physicsClientId=world.client)
    return tuple(position), tuple(orientation)


def add_doorstep(
    world: SimWorld, height_m: float, near_edge_x_m: float, depth_m: float = 0.4, width_m: float = 1.0
) -> int:
    """A static step: a box ``height_m`` tall whose near edge is at world x = ``near_edge_x_m``, centred on y = 0."""
    p, client = world.pybullet, world.client
    half = (0.5 * depth_m, 0.5 * width_m, 0.5 * height_m)
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=DOORSTEP_RGBA, physicsClientId=client)
    body = p.createMultiBody(
        0.0, shape, visual, basePosition=(near_edge_x_m + half[0], 0.0, half[2]), physicsClientId=client
    )
    p.changeDynamics(body, -1, lateralFriction=DOORSTEP_LATERAL_FRICTION, physicsClientId=client)
    return int(body)


def add_marker(
    world: SimWorld, position_m: Vec3, radius_m: float = 0.02, rgba: tuple[float, ...] = (0.1, 0.8, 0.2, 0.8)
) -> int:
    """A visual-only sphere (no collision, no mass) at ``position_m``: a waypoint or goal marker."""
    p, client = world.pybullet, world.client
    visual = p.createVisualShape(p.GEOM_SPHERE, radius=radius_m, rgbaColor=rgba, physicsClientId=client)
    return int(p.createMultiBody(0.0, -1, visual, basePosition=position_m, physicsClientId=client))


def pad_forces_n(world: SimWorld, parcel: ParcelBody) -> dict[ArmName, float]:
    """The total contact normal force (N) between each gripper pad and the parcel, from the last step."""
    p, client = world.pybullet, world.client
    forces: dict[ArmName, float] = {"left": 0.0, "right": 0.0}
    pads = {world.robot.joint_index[gripper_joint(arm)]: arm for arm in forces}  # a joint's child link shares its index
    for point in p.getContactPoints(bodyA=world.robot.body_id, bodyB=parcel.body_id, physicsClientId=client):
        arm = pads.get(point[_LINK_A])
        if arm is not None:
            forces[arm] += point[_NORMAL_FORCE]
    return forces
