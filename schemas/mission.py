"""Messages of the delivery mission: the request and its reply, stage transitions, status, cancel, result."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from mulebot.schemas.base import StampNs, StrictModel, Vec3
from mulebot.schemas.commands import GaitName

MissionStageName = Literal["spawn", "pick_up", "place_on_platform", "walk", "take_off", "set_down", "safe_stance"]
StageOutcome = Literal["ok", "failed", "skipped"]
StageEvent = Literal["start", "ok", "failed", "skipped"]


class MissionStage(StrictModel):
    """One stage transition of the delivery mission: a stage starts, or ends with its outcome."""

    stamp_ns: StampNs = Field(description="Sim time of the transition, ns.")
    stage: MissionStageName = Field(description="The stage: spawn, pick_up, ..., set_down, safe_stance.")
    event: StageEvent = Field(description="start, or how the stage ended: ok, failed, skipped.")
    duration_s: float = Field(ge=0.0, description="Sim time the stage took, s (0 at its start).")
    error: str | None = Field(default=None, description="Error code when it failed.")
    message: str = Field(default="", description="What happened, for people.")


MissionState = Literal["idle", "running", "done", "failed", "cancelled"]
DeliverError = Literal["busy", "invalid_request", "unreachable"]
MAX_DOOR_DISTANCE_M = 3.0
"""The farthest door a delivery walks to: the sim's ground plane is flat and bare that far out."""


class DeliverRequest(StrictModel):
    """A delivery for the mission service (query ``mission/deliver``): the scenario of ``seed``, which places
    the parcel in front of the robot and the doorstep ahead, with any of its seeded values overridden."""

    seed: int = Field(default=0, description="Seed of the scenario: the parcel's offsets, the door and step.")
    gait: GaitName | None = Field(
        default="walk", description="The gait walked to the door; null: the doorstep work runs in place."
    )
    parcel_size_m: Vec3 | None = Field(default=None, description="Parcel edges (x, y, z), m (default 0.1×0.2×0.12).")
    parcel_mass_kg: float | None = Field(default=None, gt=0.0, le=2.0, description="Parcel mass, kg (default 0.5).")
    step_height_m: float | None = Field(default=None, gt=0.0, le=0.1, description="Doorstep height, m (seeded).")
    door_distance_m: float | None = Field(
        default=None, ge=0.0, description="How far ahead the robot stops at the door, m (seeded; 0: in place)."
    )
    reset: bool = Field(default=True, description="Reset the sim first: the robot at the origin, nothing else.")

    @model_validator(mode="after")
    def _size_positive(self) -> DeliverRequest:
        if self.parcel_size_m is not None and min(self.parcel_size_m) <= 0.0:
            raise PydanticCustomError("bad_parcel_size", "parcel_size_m must be positive on every axis")
        return self


class DeliverReply(StrictModel):
    """The mission service's answer to a delivery request: accepted with the mission's id, or refused."""

    accepted: bool = Field(description="True: the mission runs; follow mission/stage and mission/result.")
    mission_id: str | None = Field(default=None, description="The accepted mission's id.")
    error: DeliverError | None = Field(default=None, description="Why it was refused: busy, invalid_request, ...")
    message: str = Field(default="", description="What happened, for people.")
    distance_m: float | None = Field(default=None, description="unreachable: the door's distance, m.")
    beyond_m: float | None = Field(default=None, description="unreachable: how far the door is beyond the reach, m.")


class MissionStatus(StrictModel):
    """Where the mission service is (reply of ``mission/status`` and ``mission/cancel``)."""

    stamp_ns: StampNs = Field(description="Sim time of the status, ns.")
    state: MissionState = Field(description="idle (never ran), running, or how the last mission ended.")
    mission_id: str | None = Field(default=None, description="The current or last mission.")
    stage: MissionStageName | None = Field(default=None, description="The stage running now.")
    message: str = Field(default="", description="What happened, for people.")


class MissionCancel(StrictModel):
    """Cancel the running mission (query ``mission/cancel``): the robot stands and the arms set down or hold."""

    mission_id: str | None = Field(default=None, description="Only this mission (default: whichever runs).")


class MissionStatusRequest(StrictModel):
    """Ask the mission service where it is (query ``mission/status``); no fields."""


class MissionResult(StrictModel):
    """How a mission ended (``mission/result``): the same summary ``mulebot deliver --json`` prints."""

    stamp_ns: StampNs = Field(description="Sim time at the end, ns.")
    mission_id: str = Field(min_length=1, description="The mission.")
    state: MissionState = Field(description="done, failed or cancelled.")
    success: bool = Field(description="True when every stage succeeded.")
    summary: dict[str, Any] = Field(description="Stages with their measurements, scenario, the parcel's end pose.")
