"""The public IK/FK query API: requests and replies of ``mulebot/ik/*`` and ``mulebot/fk``.

Every position is in the base frame (REP-103: x forward, y left, z up), in metres; every angle in
radians. A failed query answers :class:`~mulebot.schemas.error_reply.ErrorReply` instead of its reply model.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Annotated, Literal

from pydantic import Field, Strict, model_validator
from pydantic_core import PydanticCustomError

from mulebot.robot.names import ArmName, LegName, arm_joints, leg_joints
from mulebot.schemas.base import FramePoses, JointPositions, StrictModel, Vec3
from mulebot.schemas.commands import LegBranch
from mulebot.schemas.error_reply import ErrorReply as ErrorReply  # re-exported: every query may answer it

MAX_BATCH = 1_000_000
"""The most targets one batch request may hold."""

ArmBranch = Literal["up", "down"]
"""Elbow branch of an arm: the elbow above (+z) or below the shoulder-wrist line."""

LegAngles = Annotated[tuple[float, float], Strict(False)]
"""(hip, knee), rad; like Vec3, any sequence of two strict floats is accepted."""

ArmAngles = Annotated[tuple[float, float, float], Strict(False)]
"""(shoulder, elbow, wrist), rad."""

Residual = Annotated[float, Field(ge=0.0, description="Distance between FK(joints) and the target, m.")]


def _require_joints(joints: Iterable[str] | None, expected: tuple[str, ...], field: str) -> None:
    """Raise unless ``joints`` (when given) names exactly ``expected``."""
    if joints is not None and set(joints) != set(expected):
        raise PydanticCustomError(
            "joint_mismatch",
            "{field} must name exactly the joints {expected}, got {got}",
            {"field": field, "expected": ", ".join(expected), "got": ", ".join(sorted(joints))},
        )


def _require_order(names: tuple[str, ...], expected: tuple[str, ...]) -> None:
    """Raise unless ``names`` is exactly ``expected``, in order."""
    if names != expected:
        raise PydanticCustomError(
            "joint_mismatch",
            "joint_names must be {expected}, got {got}",
            {"expected": ", ".join(expected), "got": ", ".join(names)},
        )


def _check_batch(positions: Sequence[object | None], failures: Sequence[BatchFailure]) -> None:
    """Raise unless ``failures`` lists exactly the indices whose position is None."""
    failed = {f.index for f in failures}
    missing = {i for i, p in enumerate(positions) if p is None}
    if failed != missing or len(failed) != len(failures):
        raise PydanticCustomError(
            "batch_mismatch", "failures must list each index whose position is null, once and only those"
        )


class IkLegRequest(StrictModel):
    """Hip and knee angles that put one foot centre at a point.

    Minimal form: ``{"leg": "left_front", "foot": [0.1016, 0.1038, -0.16]}``.
    """

    leg: LegName = Field(description="The leg.")
    foot: Vec3 = Field(description="Target foot centre in the base frame, m.")
    branch: LegBranch | None = Field(default=None, description="Knee branch; None: nearest to current.")
    current: JointPositions | None = Field(
        default=None, description="The leg's own hip and knee now, rad; picks the nearest branch."
    )

    @model_validator(mode="after")
    def _current_is_this_leg(self) -> IkLegRequest:
        _require_joints(self.current, leg_joints(self.leg), "current")
        return self


class IkLegReply(StrictModel):
    """The joint angles that reach an IkLegRequest's target."""

    leg: LegName = Field(description="The leg.")
    joints: JointPositions = Field(description="The leg's hip and knee, rad.")
    branch: LegBranch = Field(description="The knee branch that was used.")
    residual_m: Residual

    @model_validator(mode="after")
    def _joints_are_this_leg(self) -> IkLegReply:
        _require_joints(self.joints, leg_joints(self.leg), "joints")
        return self


class BatchFailure(StrictModel):
    """Why one item of a batch has no solution (the same code and details as an ErrorReply)."""

    index: int = Field(ge=0, description="Index of the item in the request.")
    error: str = Field(description="Error code, e.g. 'unreachable'.")
    message: str = Field(description="What went wrong with this item.")
    distance_m: float | None = Field(default=None, description="How far out of reach or plane, m.")


class IkLegBatchRequest(StrictModel):
    """IK for many foot targets of one leg at once."""

    leg: LegName = Field(description="The leg.")
    feet: list[Vec3] = Field(min_length=1, max_length=MAX_BATCH, description="Foot centres in base, m.")
    branch: LegBranch | None = Field(default=None, description="Knee branch; None: the solver's default.")


class IkLegBatchReply(StrictModel):
    """Joint angles for each item of an IkLegBatchRequest, in request order."""

    leg: LegName = Field(description="The leg.")
    joint_names: Annotated[tuple[str, str], Strict(False)] = Field(
        description="Order of the angles in each position: (hip, knee)."
    )
    positions_rad: list[LegAngles | None] = Field(description="(hip, knee) per item, rad; null: failed.")
    failures: list[BatchFailure] = Field(description="One entry per null position.")

    @model_validator(mode="after")
    def _consistent(self) -> IkLegBatchReply:
        _require_order(self.joint_names, leg_joints(self.leg))
        _check_batch(self.positions_rad, self.failures)
        return self


class IkArmRequest(StrictModel):
    """Shoulder, elbow and wrist angles that put one arm's tool frame at a point with a given pitch."""

    arm: ArmName = Field(description="The arm.")
    tool: Vec3 = Field(description="Target tool-frame origin in the base frame, m.")
    pitch_rad: float | None = Field(
        default=None, description="Tool pitch about +y, rad; None: the ik service's documented default."
    )
    branch: ArmBranch | None = Field(default=None, description="Elbow branch; None: nearest to current.")
    current: JointPositions | None = Field(
        default=None, description="The arm's own shoulder, elbow and wrist now, rad; picks the nearest branch."
    )

    @model_validator(mode="after")
    def _current_is_this_arm(self) -> IkArmRequest:
        _require_joints(self.current, arm_joints(self.arm), "current")
        return self


class IkArmReply(StrictModel):
    """The joint angles that reach an IkArmRequest's target."""

    arm: ArmName = Field(description="The arm.")
    joints: JointPositions = Field(description="The arm's shoulder, elbow and wrist, rad.")
    branch: ArmBranch = Field(description="The elbow branch that was used.")
    pitch_rad: float = Field(description="The tool pitch that was used, rad.")
    residual_m: Residual

    @model_validator(mode="after")
    def _joints_are_this_arm(self) -> IkArmReply:
        _require_joints(self.joints, arm_joints(self.arm), "joints")
        return self


class IkArmBatchRequest(StrictModel):
    """IK for many tool targets of one arm at once."""

    arm: ArmName = Field(description="The arm.")
    tools: list[Vec3] = Field(min_length=1, max_length=MAX_BATCH, description="Tool origins in base, m.")
    pitch_rad: list[float] | float | None = Field(
        default=None, description="Tool pitch, rad: one per tool, one for all, or None for the default."
    )
    branch: ArmBranch | None = Field(default=None, description="Elbow branch; None: the solver's default.")

    @model_validator(mode="after")
    def _one_pitch_per_tool(self) -> IkArmBatchRequest:
        if isinstance(self.pitch_rad, list) and len(self.pitch_rad) != len(self.tools):
            raise PydanticCustomError(
                "length_mismatch",
                "pitch_rad has {n} items for {m} tools",
                {"n": len(self.pitch_rad), "m": len(self.tools)},
            )
        return self


class IkArmBatchReply(StrictModel):
    """Joint angles for each item of an IkArmBatchRequest, in request order."""

    arm: ArmName = Field(description="The arm.")
    joint_names: Annotated[tuple[str, str, str], Strict(False)] = Field(
        description="Order of the angles: (shoulder, elbow, wrist)."
    )
    positions_rad: list[ArmAngles | None] = Field(description="Angles per item, rad; null: failed.")
    failures: list[BatchFailure] = Field(description="One entry per null position.")

    @model_validator(mode="after")
    def _consistent(self) -> IkArmBatchReply:
        _require_order(self.joint_names, arm_joints(self.arm))
        _check_batch(self.positions_rad, self.failures)
        return self


class FkRequest(StrictModel):
    """Forward kinematics: the reply holds the frames of each limb whose joints are all given."""

    joints: JointPositions = Field(min_length=1, description="Joint -> position, rad (gripper: m).")


class FkReply(StrictModel):
    """Foot and tool frames in the base frame for an FkRequest."""

    frames: FramePoses = Field(description="Frame name -> pose in the base frame.")
