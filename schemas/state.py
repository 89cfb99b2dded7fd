"""Robot state streams: joints, floating base, foot contacts, sim clock and FK frames."""

from __future__ import annotations

import math

from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from mulebot.robot.names import LEGS, LegName
from mulebot.schemas.base import FramePoses, JointPositions, Pose, Quat, StampNs, StrictModel, Vec3

RPY_TOLERANCE_RAD = 1e-6
"""How far (as a rotation angle) roll/pitch/yaw may disagree with the quaternion of a BaseState."""
_GIMBAL_LOCK_COS = 1e-9


def rpy_from_xyzw(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad) of a quaternion, REP-103 fixed axes: R = Rz(yaw) Ry(pitch) Rx(roll).

    Well conditioned everywhere; at gimbal lock (pitch = +-pi/2) roll is taken as 0.
    """
    norm = math.sqrt(sum(c * c for c in q))
    x, y, z, w = (c / norm for c in q)
    r21, r22 = 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
    cos_pitch = math.hypot(r21, r22)
    pitch = math.atan2(-2.0 * (x * z - w * y), cos_pitch)
    if cos_pitch < _GIMBAL_LOCK_COS:
        return 0.0, pitch, math.atan2(-2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z))
    return math.atan2(r21, r22), pitch, math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))


def xyzw_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """The unit quaternion (x, y, z, w) of roll, pitch, yaw (rad), the inverse of :func:`rpy_from_xyzw`."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


class JointState(StrictModel):
    """Measured joint positions, velocities and efforts (sim or hardware), keyed by joint name."""

    stamp_ns: StampNs = Field(description="Sim time of the measurement, ns.")
    position_rad: JointPositions = Field(min_length=1, description="Joint position, rad (prismatic gripper joints: m).")
    velocity_rad_s: JointPositions = Field(
        default_factory=dict,
        description="Joint velocity, rad/s (gripper: m/s); empty, or the same joints as position_rad.",
    )
    effort_nm: JointPositions = Field(
        default_factory=dict,
        description="Joint torque, N·m (gripper: force, N); empty, or the same joints as position_rad.",
    )

    @model_validator(mode="after")
    def _same_joints(self) -> JointState:
        for name, values in (("velocity_rad_s", self.velocity_rad_s), ("effort_nm", self.effort_nm)):
            if values and values.keys() != self.position_rad.keys():
                raise PydanticCustomError(
                    "joint_mismatch",
                    "{field} must be empty or name the same joints as position_rad",
                    {"field": name},
                )
        return self


class BaseState(StrictModel):
    """The floating base (trunk) state, as a motion-capture system plus an IMU would report it."""

    stamp_ns: StampNs = Field(description="Sim time of the measurement, ns.")
    position_m: Vec3 = Field(description="Base origin in the world frame, m.")
    orientation_xyzw: Quat = Field(description="Orientation of the base in the world frame, (x, y, z, w).")
    linear_velocity_m_s: Vec3 = Field(description="Velocity of the base origin in the world frame, m/s.")
    angular_velocity_rad_s: Vec3 = Field(description="Angular velocity in the base frame (gyro), rad/s.")
    linear_acceleration_m_s2: Vec3 = Field(
        description="Specific force in the base frame, m/s²: what an accelerometer reads, gravity included "
        "(+9.81 on z when level and still)."
    )
    roll_rad: float = Field(ge=-math.pi, le=math.pi, description="Roll of orientation_xyzw (about x), rad.")
    pitch_rad: float = Field(ge=-math.pi / 2, le=math.pi / 2, description="Pitch of orientation_xyzw (about y), rad.")
    yaw_rad: float = Field(ge=-math.pi, le=math.pi, description="Yaw of orientation_xyzw (about z), rad.")

    @model_validator(mode="after")
    def _rpy_matches_quaternion(self) -> BaseState:
        q = self.orientation_xyzw
        norm = math.sqrt(sum(c * c for c in q))
        r = xyzw_from_rpy(self.roll_rad, self.pitch_rad, self.yaw_rad)
        dot = min(1.0, abs(sum(a * b for a, b in zip(q, r, strict=True))) / norm)
        angle = 2.0 * math.acos(dot)
        if angle > RPY_TOLERANCE_RAD:
            raise PydanticCustomError(
                "rpy_mismatch",
                "roll/pitch/yaw disagree with orientation_xyzw by {angle} rad; use BaseState.build()",
                {"angle": angle},
            )
        return self

    @classmethod
    def build(
        cls,
        *,
        stamp_ns: int,
        pose: Pose,
        linear_velocity_m_s: Vec3,
        angular_velocity_rad_s: Vec3,
        linear_acceleration_m_s2: Vec3,
    ) -> BaseState:
        """A BaseState at ``pose`` (the base in the world frame), roll/pitch/yaw computed from its orientation."""
        roll, pitch, yaw = rpy_from_xyzw(pose.orientation_xyzw)
        return cls(
            stamp_ns=stamp_ns,
            position_m=pose.position_m,
            orientation_xyzw=pose.orientation_xyzw,
            linear_velocity_m_s=linear_velocity_m_s,
            angular_velocity_rad_s=angular_velocity_rad_s,
            linear_acceleration_m_s2=linear_acceleration_m_s2,
            roll_rad=roll,
            pitch_rad=pitch,
            yaw_rad=yaw,
        )


class FootContact(StrictModel):
    """Contact of one spherical foot with the ground or an obstacle."""

    in_contact: bool = Field(description="True when the foot touches anything.")
    normal_force_n: float = Field(ge=0.0, description="Sum of contact normal forces on the foot, N.")


class FootContacts(StrictModel):
    """Contacts of all four feet at one instant."""

    stamp_ns: StampNs = Field(description="Sim time of the measurement, ns.")
    feet: dict[LegName, FootContact] = Field(description="Contact per leg; all four legs are required.")

    @model_validator(mode="after")
    def _all_four(self) -> FootContacts:
        missing = [leg for leg in LEGS if leg not in self.feet]
        if missing:
            raise PydanticCustomError(
                "missing_leg", "feet must hold all four legs; missing {missing}", {"missing": ", ".join(missing)}
            )
        return self


class SimClock(StrictModel):
    """The simulation clock, published by the sim as it steps; the time base of every service."""

    stamp_ns: StampNs = Field(description="Sim time, ns since the last reset.")
    step: int = Field(ge=0, description="Physics steps since the last reset.")
    real_time_factor: float = Field(ge=0.0, description="Sim time / wall time over the last second.")


class FrameStates(StrictModel):
    """FK output streamed from measured joints: foot and tool frames in the base frame."""

    stamp_ns: StampNs = Field(description="Stamp of the JointState these frames were computed from, ns.")
    frames: FramePoses = Field(min_length=1, description="Frame name -> pose in the base frame.")


class ObjectPose(StrictModel):
    """A free box in the world (a parcel): its size and pose."""

    size_m: Vec3 = Field(description="Edge lengths along the box's own x, y, z, m.")
    position_m: Vec3 = Field(description="Centre of the box in the world frame, m.")
    orientation_xyzw: Quat = Field(description="Orientation of the box in the world frame, (x, y, z, w).")


class ObjectStates(StrictModel):
    """The free objects the sim tracks (parcels), at one instant."""

    stamp_ns: StampNs = Field(description="Sim time of the measurement, ns.")
    objects: dict[str, ObjectPose] = Field(description="Object name (e.g. parcel_0) -> size and pose.")


class StateSnapshot(StrictModel):
    """The sim's state at one instant in one message, for the services that only observe it (FK, the viz) at
    their rate: the base, the joints, the contacts and the tracked objects, each stamped with this stamp.

    The sim sends it at its snapshot rate (``--snapshot-hz`` of sim time) while some subscriber takes it, beside
    the per-stream keys that the controller, the recorder and outside clients take at the full rate: an observer
    then wakes a few times less often, and once for the lot.
    """

    stamp_ns: StampNs = Field(description="Sim time of the measurement, ns (the stamp of each part).")
    base: BaseState = Field(description="As on state/base.")
    joints: JointState = Field(description="As on state/joints.")
    contacts: FootContacts = Field(description="As on state/contacts.")
    objects: ObjectStates | None = Field(default=None, description="As on state/objects; none while none is tracked.")

    @model_validator(mode="after")
    def _one_instant(self) -> StateSnapshot:
        parts = {"base": self.base, "joints": self.joints, "contacts": self.contacts, "objects": self.objects}
        off = [name for name, part in parts.items() if part is not None and part.stamp_ns != self.stamp_ns]
        if off:
            message = "every part must carry the snapshot's stamp; {parts} do not"
            raise PydanticCustomError("stamp_mismatch", message, {"parts": ", ".join(off)})
        return self
