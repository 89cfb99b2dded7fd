"""Control of the simulator: the request and reply of ``mulebot/<robot>/sim/control``."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from schemas.base import StampNs, StrictModel, Vec3

SimOp = Literal["status", "reset", "pause", "resume", "step", "set_mode"]
SimMode = Literal["realtime", "free", "lockstep"]
"""realtime: paced to the wall clock; free: as fast as possible; lockstep: one step per ``step`` op."""

_FIELDS_OF_OP: dict[str, frozenset[str]] = {
    "step": frozenset({"steps"}),
    "set_mode": frozenset({"mode"}),
    "reset": frozenset({"seed", "base_position_m", "base_yaw_rad"}),
}
_OPTIONAL = ("steps", "mode", "seed", "base_position_m", "base_yaw_rad")


class SimControlRequest(StrictModel):
    """One operation on the simulator; only the fields of that operation may be set."""

    op: SimOp = Field(description="The operation.")
    steps: int | None = Field(default=None, ge=1, description="op=step: physics steps to run (default 1).")
    mode: SimMode | None = Field(default=None, description="op=set_mode: the new mode (required).")
    seed: int | None = Field(default=None, description="op=reset: seed of the terrain and parcels.")
    base_position_m: Vec3 | None = Field(
        default=None, description="op=reset: base origin in the world frame, m (default: the spawn point)."
    )
    base_yaw_rad: float | None = Field(default=None, description="op=reset: base yaw about world z, rad.")

    @model_validator(mode="after")
    def _fields_match_op(self) -> SimControlRequest:
        allowed = _FIELDS_OF_OP.get(self.op, frozenset())
        stray = [name for name in _OPTIONAL if getattr(self, name) is not None and name not in allowed]
        if stray:
            raise PydanticCustomError(
                "field_not_for_op", "{fields} cannot be set with op={op!r}", {"fields": ", ".join(stray), "op": self.op}
            )
        if self.op == "set_mode" and self.mode is None:
            raise PydanticCustomError("missing_mode", "op='set_mode' needs mode")
        return self


class SimControlReply(StrictModel):
    """The simulator's state after a SimControlRequest."""

    ok: bool = Field(description="True when the operation was carried out.")
    mode: SimMode = Field(description="The current mode.")
    paused: bool = Field(description="True while physics is paused.")
    step: int = Field(ge=0, description="Physics steps since the last reset.")
    stamp_ns: StampNs = Field(description="Sim time now, ns since the last reset.")
    holding_stand: bool = Field(
        default=False, description="True while the command watchdog holds the safe stand (no command for 0.25 s)."
    )
    message: str = Field(default="", description="What was done, or why not.")
