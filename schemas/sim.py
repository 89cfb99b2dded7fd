"""Control of the simulator: the request and reply of ``mulebot/<robot>/sim/control``."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from mulebot.schemas.base import StampNs, StrictModel, Vec3

SimOp = Literal["status", "reset", "pause", "resume", "step", "set_mode", "spawn_parcel", "add_doorstep"]
SimMode = Literal["realtime", "free", "lockstep"]
"""realtime: paced to the wall clock; free: as fast as possible; lockstep: one step per ``step`` op."""

_FIELDS_OF_OP: dict[str, frozenset[str]] = {
    "step": frozenset({"steps"}),
    "set_mode": frozenset({"mode"}),
    "reset": frozenset({"seed", "base_position_m", "base_yaw_rad"}),
    "spawn_parcel": frozenset({"parcel_size_m", "parcel_mass_kg", "parcel_position_m", "parcel_yaw_rad"}),
    "add_doorstep": frozenset({"step_height_m", "step_edge_x_m"}),
}
_OPTIONAL = (
    "steps",
    "mode",
    "seed",
    "base_position_m",
    "base_yaw_rad",
    "parcel_size_m",
    "parcel_mass_kg",
    "parcel_position_m",
    "parcel_yaw_rad",
    "step_height_m",
    "step_edge_x_m",
)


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
    parcel_size_m: Vec3 | None = Field(default=None, description="op=spawn_parcel: box edge lengths, m (required).")
    parcel_mass_kg: float | None = Field(default=None, gt=0.0, description="op=spawn_parcel: mass, kg (required).")
    parcel_position_m: Vec3 | None = Field(
        default=None, description="op=spawn_parcel: centre of the box in the world frame, m (required)."
    )
    parcel_yaw_rad: float | None = Field(default=None, description="op=spawn_parcel: yaw about world z, rad (0).")
    step_height_m: float | None = Field(
        default=None, gt=0.0, le=0.2, description="op=add_doorstep: height of the step's top, m (required)."
    )
    step_edge_x_m: float | None = Field(
        default=None, description="op=add_doorstep: world x of the step's near edge, m; it spans y = ±0.5 (required)."
    )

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
        if self.op == "spawn_parcel" and None in (self.parcel_size_m, self.parcel_mass_kg, self.parcel_position_m):
            raise PydanticCustomError(
                "missing_parcel", "op='spawn_parcel' needs parcel_size_m, parcel_mass_kg and parcel_position_m"
            )
        if self.op == "add_doorstep" and None in (self.step_height_m, self.step_edge_x_m):
            raise PydanticCustomError("missing_doorstep", "op='add_doorstep' needs step_height_m and step_edge_x_m")
        if self.parcel_size_m is not None and min(self.parcel_size_m) <= 0.0:
            raise PydanticCustomError("bad_parcel_size", "parcel_size_m must be positive on every axis")
        return self


class SimTiming(StrictModel):
    """The real-time loop's deadline record since the last reset, while a controller was in the loop: each tick
    should have, by its end, a leg command answering the state of its start (sense → act within one tick)."""

    ticks: int = Field(default=0, ge=0, description="Real-time ticks counted.")
    deadline_misses: int = Field(default=0, ge=0, description="Ticks whose leg command had not arrived in time.")
    acted_next_tick: int = Field(
        default=0,
        ge=0,
        description="Ticks whose command came in time but after the tick's physics had started, so it "
        "acted from the next tick on.",
    )
    sync_wait: bool = Field(default=False, description="True when the loop waits for late commands (--sync-wait-ms).")
    latency_samples: int = Field(default=0, ge=0, description="Leg commands in the latency window.")
    latency_p50_ms: float | None = Field(default=None, ge=0.0, description="Sense → act latency, median, ms.")
    latency_p90_ms: float | None = Field(default=None, ge=0.0, description="Sense → act latency, 90th percentile, ms.")
    latency_p99_ms: float | None = Field(default=None, ge=0.0, description="Sense → act latency, 99th percentile, ms.")
    latency_max_ms: float | None = Field(default=None, ge=0.0, description="Sense → act latency, largest, ms.")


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
    timing: SimTiming = Field(default_factory=SimTiming, description="The real-time loop's deadlines and latency.")
