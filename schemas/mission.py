"""Messages of the delivery mission: its stage transitions."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mulebot.schemas.base import StampNs, StrictModel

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
