"""Messages of the arm-control service: goals for one or both arms (tool targets or joint targets) and their
grippers, and their progress."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from mulebot.robot.names import ArmName
from mulebot.schemas.base import StampNs, StrictModel, Vec3

PathKind = Literal["joint", "line"]
GoalState = Literal["moving", "done", "failed"]


class ToolTarget(StrictModel):
    """Where one arm's tool should go, in the base frame."""

    tool_in_base_m: Vec3 = Field(description="Tool position in the base frame, m; y must be the arm's plane.")
    pitch_rad: float | None = Field(default=None, description="Tool pitch about +y, rad; None: pointing down (π/2).")


class ArmGoal(StrictModel):
    """A goal for the arms: plan from where they are, move, report.

    Exactly one of ``tools`` (tool targets, reached by IK on the nearest branch) and ``joints_rad`` (joint
    targets) names where the arms go, or neither when the goal only works the grippers (``gripper_m``). The
    goal is done when the arm move, the gripper ramp and then ``hold_s`` have all run their course.
    """

    stamp_ns: StampNs = Field(description="Sim time at which the goal was made, ns.")
    goal_id: str = Field(min_length=1, description="Echoed in every status of this goal.")
    tools: dict[ArmName, ToolTarget] = Field(
        default_factory=dict, description="Arm -> tool target; arms left out hold (empty: see joints_rad)."
    )
    joints_rad: dict[str, float] = Field(
        default_factory=dict, description="Arm joint -> target, rad, moved in joint space (instead of tools)."
    )
    path: PathKind = Field(default="joint", description="'joint': straight in joint space; 'line': straight tools.")
    speed_fraction: float = Field(default=0.5, gt=0.0, le=1.0, description="Fraction of the joints' speed limits.")
    payload_kg: float = Field(default=0.0, ge=0.0, description="Mass carried between the two pads, kg.")
    gripper_m: dict[ArmName, float] | None = Field(
        default=None, description="Arm -> gripper target, m (0 open, 0.04 closed), reached over gripper_ramp_s."
    )
    gripper_ramp_s: float = Field(
        default=0.0, ge=0.0, le=10.0, description="Time over which the grippers move to gripper_m (smooth), s."
    )
    hold_s: float = Field(default=0.0, ge=0.0, le=10.0, description="Time held at the goal before it is done, s.")
    clamp_width_m: float | None = Field(
        default=None, gt=0.0, description="Width of the parcel clamped between the pads, m; set: watch for slips."
    )

    @model_validator(mode="after")
    def _one_target(self) -> ArmGoal:
        if self.tools and self.joints_rad:
            raise PydanticCustomError("two_targets", "set tools or joints_rad, not both")
        if not (self.tools or self.joints_rad or self.gripper_m):
            raise PydanticCustomError("no_target", "set tools, joints_rad or gripper_m")
        if self.joints_rad and self.path != "joint":
            raise PydanticCustomError("joints_need_joint_path", "joints_rad moves in joint space: path must be 'joint'")
        return self


class ArmStatus(StrictModel):
    """Progress of one goal."""

    stamp_ns: StampNs = Field(description="Sim time of the status, ns.")
    goal_id: str = Field(min_length=1, description="The goal this reports on.")
    state: GoalState = Field(description="moving, done, or failed (error says why).")
    progress: float = Field(ge=0.0, le=1.0, description="Elapsed fraction of the planned duration.")
    duration_s: float = Field(ge=0.0, description="Planned duration, s (0 when planning failed).")
    error: str | None = Field(default=None, description="Error code when failed: unreachable, grasp_slipped, ...")
    message: str = Field(default="", description="What happened, for people.")
