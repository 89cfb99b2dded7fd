"""What :class:`.world.SimWorld` reports: plain frozen dataclasses whose fields match ``schemas/state.py``.

Field names equal those of the message models (``JointState``, ``BaseState``, ``SimClock`` without
its wall-clock factor), so the node builds a message with ``Model(**dataclasses.asdict(readout))``.
"""

from __future__ import annotations

from dataclasses import dataclass

from mulebot.robot.rotations import Quat, Vec3, quat_conjugate, rotate
from mulebot.schemas.state import rpy_from_xyzw
from mulebot.sim.contacts import ContactReadout

__all__ = ["BaseReadout", "BaseSample", "ClockReadout", "JointReadout", "Quat", "SimState", "Vec3", "base_readout"]


@dataclass(frozen=True, slots=True)
class JointReadout:
    """Every actuated joint by URDF name: position (rad; gripper m), velocity (rad/s; m/s), effort (N·m; N).

    ``effort_nm`` is the motor torque (force) the position controller applied during the last step.
    """

    stamp_ns: int
    position_rad: dict[str, float]
    velocity_rad_s: dict[str, float]
    effort_nm: dict[str, float]


@dataclass(frozen=True, slots=True)
class BaseReadout:
    """The floating base, as a motion-capture system plus an IMU would report it.

    ``position_m``, ``orientation_xyzw``, ``linear_velocity_m_s``: the base_link origin in the world frame.
    ``angular_velocity_rad_s``: in the base frame (a gyro). ``linear_acceleration_m_s2``: specific force
    in the base frame (an accelerometer: +9.81 on z when level and still), from the velocity change over
    the last physics step. Roll, pitch and yaw (rad) are those of ``orientation_xyzw``.
    """

    stamp_ns: int
    position_m: Vec3
    orientation_xyzw: Quat
    linear_velocity_m_s: Vec3
    angular_velocity_rad_s: Vec3
    linear_acceleration_m_s2: Vec3
    roll_rad: float
    pitch_rad: float
    yaw_rad: float


@dataclass(frozen=True, slots=True)
class ClockReadout:
    """Sim time (ns since the last reset) and physics steps since the last reset."""

    stamp_ns: int
    step: int


@dataclass(frozen=True, slots=True)
class ObjectReadout:
    """A tracked free body (a parcel): its name, box size (m), and pose in the world."""

    name: str
    size_m: Vec3
    position_m: Vec3
    orientation_xyzw: Quat


@dataclass(frozen=True, slots=True)
class SimState:
    """Every readout at one instant: the same ``stamp_ns`` in each."""

    clock: ClockReadout
    joints: JointReadout
    base: BaseReadout
    contacts: ContactReadout
    objects: tuple[ObjectReadout, ...] = ()


@dataclass(frozen=True, slots=True)
class BaseSample:
    """The base as the physics engine gives it at one instant, all in the world frame: position (m), orientation
    (x, y, z, w), linear velocity (m/s) and angular velocity (rad/s)."""

    stamp_ns: int
    position_m: Vec3
    orientation_xyzw: Quat
    velocity_world_m_s: Vec3
    angular_velocity_world_rad_s: Vec3


def base_readout(
    now: BaseSample, previous_velocity_world_m_s: Vec3, dt_s: float, gravity_world_m_s2: Vec3
) -> BaseReadout:
    """The base readout from the world-frame sample and the velocity one step of ``dt_s`` earlier."""
    fx, fy, fz = (
        (v - v0) / dt_s - g
        for v, v0, g in zip(now.velocity_world_m_s, previous_velocity_world_m_s, gravity_world_m_s2, strict=True)
    )
    orientation_xyzw = now.orientation_xyzw
    roll, pitch, yaw = rpy_from_xyzw(orientation_xyzw)
    world_to_base = quat_conjugate(orientation_xyzw)
    return BaseReadout(
        stamp_ns=now.stamp_ns,
        position_m=now.position_m,
        orientation_xyzw=orientation_xyzw,
        linear_velocity_m_s=now.velocity_world_m_s,
        angular_velocity_rad_s=rotate(world_to_base, now.angular_velocity_world_rad_s),
        linear_acceleration_m_s2=rotate(world_to_base, (fx, fy, fz)),
        roll_rad=roll,
        pitch_rad=pitch,
        yaw_rad=yaw,
    )
