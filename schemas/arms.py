"""Messages of the arm-control service: Cartesian goals for one or both arms, and their progress."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mulebot.robot.names import ArmName
from mulebot.schemas.base import StampNs, StrictModel, Vec3

PathKind = Literal["joint", "line"]
GoalState = Literal["moving", "done", "failed"]


class ToolTarget(StrictModel):
    """Where one arm's tool should go, in the base frame."""

    tool_in_base_m: Vec3 = Field(description="Tool position in the base frame, m; y must be the arm's plane.")
    pitch_rad: float | None = Field(default=None, description="Tool pitch about +y, rad; None: pointing down (π/2).")


class ArmGoal(StrictModel):
    """A goal for the arms: plan from where they are, move, report."""

    stamp_ns: StampNs = Field(description="Sim time at which the goal was made, ns.")
    goal_id: str = Field(min_length=1, description="Echoed in every status of this goal.")
    tools: dict[ArmName, ToolTarget] = Field(min_length=1, description="Arm -> tool target; arms left out hold.")
    path: PathKind = Field(default="joint", description="'joint': straight in joint space; 'line': straight tools.")
    speed_fraction: float = Field(default=0.5, gt=0.0, le=1.0, description="Fraction of the joints' speed limits.")
    payload_kg: float = Field(default=0.0, ge=0.0, description="Mass carried between the two pads, kg.")
    gripper_m: dict[ArmName, float] | None = Field(
        default=None, description="Arm -> gripper target, m (0 open, 0.04 closed), sent when the goal starts."
    )
    clamp_width_m: float | None = Field(
        default=None, gt=0.0, description="Width of the parcel clamped between the pads, m; set: watch for slips."
    )


class ArmStatus(StrictModel):
    """Progress of one goal."""

    stamp_ns: StampNs = Field(description="Sim time of the status, ns.")
    goal_id: str = Field(min_length=1, description="The goal this reports on.")
    state: GoalState = Field(description="moving, done, or failed (error says why).")
    progress: float = Field(ge=0.0, le=1.0, description="Elapsed fraction of the planned duration.")
    duration_s: float = Field(ge=0.0, description="Planned duration, s (0 when planning failed).")
    error: str | None = Field(default=None, description="Error code when failed: unreachable, grasp_slipped, ...")
    message: str = Field(default="", description="What happened, for people.")
