"""Commands: joint targets for the sim, foot targets for IK, and motion requests for the gait."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from mulebot.robot.names import GROUP_JOINTS, JointGroup, LegName
from mulebot.schemas.base import JointPositions, StampNs, StrictModel, Vec3

LegBranch = Literal["forward", "backward"]
"""Knee branch of a two-link leg: the knee points forward (+x) or backward (-x)."""

GaitName = Literal["stand", "walk", "trot", "pace", "bound", "canter", "gallop"]


class JointCommand(StrictModel):
    """Position targets for some joints of one group; joints left out keep their previous target."""

    stamp_ns: StampNs = Field(description="Sim time at which the command was made, ns.")
    group: JointGroup = Field(description="The joint group; every key of position_rad must belong to it.")
    position_rad: JointPositions = Field(
        min_length=1, description="Joint -> target position, rad (prismatic gripper joints: m)."
    )
    source: str = Field(min_length=1, description="Who sent the command, e.g. 'ik' or 'arms'.")
    velocity_rad_s: JointPositions | None = Field(
        default=None,
        description="Joint -> target velocity at stamp_ns, rad/s, for some of position_rad's joints: the receiver "
        "may carry the target on along it until the next command comes (a trajectory streamed with its slope).",
    )

    @model_validator(mode="after")
    def _joints_in_group(self) -> JointCommand:
        valid = GROUP_JOINTS[self.group]
        wrong = sorted(set(self.position_rad) - set(valid))
        if wrong:
            raise PydanticCustomError(
                "wrong_group",
                "joint(s) {wrong} are not in group {group!r}; its joints: {valid}",
                {"wrong": ", ".join(wrong), "group": self.group, "valid": ", ".join(valid)},
            )
        stray = sorted(set(self.velocity_rad_s or {}) - set(self.position_rad))
        if stray:
            raise PydanticCustomError(
                "velocity_without_position",
                "velocity_rad_s names joints with no position: {stray}",
                {"stray": ", ".join(stray)},
            )
        return self


class FootTargets(StrictModel):
    """Foot-centre targets for some legs, in the base frame, for the IK service to turn into joints."""

    stamp_ns: StampNs = Field(description="Sim time at which the targets were made, ns.")
    feet_in_base_m: dict[LegName, Vec3] = Field(
        min_length=1, description="Leg -> foot centre in the base frame, m; any non-empty subset of legs."
    )
    branch: LegBranch | None = Field(
        default=None, description="Knee branch for every leg; None: nearest to the current joints."
    )
    swing: dict[LegName, bool] | None = Field(
        default=None, description="Leg -> True while the leg swings; keys must be among feet_in_base_m."
    )

    @model_validator(mode="after")
    def _swing_subset(self) -> FootTargets:
        if self.swing is not None:
            extra = sorted(set(self.swing) - set(self.feet_in_base_m))
            if extra:
                raise PydanticCustomError(
                    "swing_without_target",
                    "swing names leg(s) {extra} that have no foot target",
                    {"extra": ", ".join(extra)},
                )
        return self


class VelocityCommand(StrictModel):
    """Desired planar velocity of the base for the gait."""

    stamp_ns: StampNs = Field(description="Sim time at which the command was made, ns.")
    vx_m_s: float = Field(description="Forward speed along base x, m/s (negative: backwards).")
    yaw_rate_rad_s: float = Field(description="Turn rate about world z, rad/s (positive: to the left).")


class BodyPoseCommand(StrictModel):
    """Desired height and pitch of the base while standing or walking."""

    stamp_ns: StampNs = Field(description="Sim time at which the command was made, ns.")
    height_m: float = Field(gt=0.0, description="Base origin height above the ground, m.")
    pitch_rad: float = Field(description="Base pitch about y, rad (positive: nose down, REP-103).")
    com_x_m: float | None = Field(
        default=None,
        ge=-0.1,
        le=0.1,
        description="The robot's CoM along base x with what it carries, m; the gait centres the feet under it "
        "(null: the robot's own).",
    )


class GaitCommand(StrictModel):
    """Which gait the gait service should run."""

    stamp_ns: StampNs = Field(description="Sim time at which the command was made, ns.")
    gait: GaitName = Field(description="The gait; 'stand' holds the feet still.")
