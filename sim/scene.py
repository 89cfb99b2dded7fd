"""Props added to a running :class:`.world.SimWorld`: parcels, a doorstep, waypoint markers, and a grip fallback.

These functions add bodies to the world's pybullet client; :meth:`SimWorld.reset` removes them all (it
rebuilds the simulation), so add them again after a reset.

Friction (Bullet multiplies the two surfaces' lateral coefficients): a parcel has
:data:`PARCEL_LATERAL_FRICTION` (0.8); the gripper pads keep pybullet's default 0.5, so pad on parcel is
μ = 0.4; the ground and a doorstep have 1.0 (as the terrain), so parcel on ground is μ = 0.8. A parcel also has
a spinning (torsional) friction of :data:`PARCEL_SPINNING_FRICTION_M`, standing for the torsion a pad's 4 cm
contact patch resists (Bullet's contact points resist little): without it a clamped parcel turns about the pad
axis during a carry (docs/decisions/parcel-spinning-friction.md).

Grip modes. ``"friction"`` (the default) holds a parcel only by the pads' squeeze and friction, as the real
robot would. ``"constraint"`` is a fallback for experiments that must not depend on contact physics: it welds
the parcel to the left pad with a fixed constraint while the grippers are closed. Every measurement states
which mode it used.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Literal

from mulebot.robot.names import ArmName, gripper_joint
from mulebot.sim.readouts import Quat, Vec3
from mulebot.sim.world import SimWorld

GripMode = Literal["friction", "constraint"]
GRIP_MODES: Final[tuple[GripMode, ...]] = ("friction", "constraint")
PARCEL_LATERAL_FRICTION: Final = 0.8
PARCEL_SPINNING_FRICTION_M: Final = 0.012
DOORSTEP_LATERAL_FRICTION: Final = 1.0
PARCEL_RGBA: Final = (0.75, 0.6, 0.4, 1.0)
DOORSTEP_RGBA: Final = (0.5, 0.45, 0.4, 1.0)
WELD_MAX_FORCE_N: Final = 1000.0
WELD_ERP: Final = 0.8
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


def weld_to_pad(world: SimWorld, parcel: ParcelBody, arm: ArmName = "left") -> int:
    """The constraint fallback: fix the parcel to ``arm``'s pad where it is now; returns the constraint id."""
    p, client = world.pybullet, world.client
    link = world.robot.joint_index[gripper_joint(arm)]
    state = p.getLinkState(world.robot.body_id, link, computeForwardKinematics=True, physicsClientId=client)
    pad_position, pad_orientation = state[0], state[1]  # a constraint's parent frame is the link's inertial frame
    parcel_position, parcel_orientation = p.getBasePositionAndOrientation(parcel.body_id, physicsClientId=client)
    inverse_position, inverse_orientation = p.invertTransform(pad_position, pad_orientation)
    local_position, local_orientation = p.multiplyTransforms(
        inverse_position, inverse_orientation, parcel_position, parcel_orientation
    )
    constraint = p.createConstraint(
        world.robot.body_id,
        link,
        parcel.body_id,
        -1,
        p.JOINT_FIXED,
        (0.0, 0.0, 0.0),
        local_position,
        (0.0, 0.0, 0.0),
        parentFrameOrientation=local_orientation,
        physicsClientId=client,
    )
    p.changeConstraint(constraint, maxForce=WELD_MAX_FORCE_N, erp=WELD_ERP, physicsClientId=client)
    return int(constraint)


def release_weld(world: SimWorld, constraint_id: int) -> None:
    """Remove a constraint made by :func:`weld_to_pad`."""
    world.pybullet.removeConstraint(constraint_id, physicsClientId=world.client)
