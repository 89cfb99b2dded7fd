"""Pure: what the live bridge makes of a Foxglove client's input, and the dead man's switch on its twists.

A client publishes ``geometry_msgs/Twist`` as JSON (Foxglove's Teleop panel: ``{"linear": {"x": …}, "angular":
{"z": …}}``); :func:`velocity_from_twist` turns it into the planar command, bounded, or raises
:class:`BridgeInputError` saying what was wrong. :class:`TwistDeadMan` sends the zero once the twists stop.
The service arguments (:class:`ResetArgs`, :class:`SpawnParcelArgs`, :class:`SetGaitArgs`) become the bus's own
requests here, so a bad one is refused before anything is sent.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Final, TypeVar

from pydantic import Field, ValidationError

from mulebot.apps.live.teleop import Velocity
from mulebot.errors import MulebotError
from mulebot.schemas.base import StrictModel, Vec3
from mulebot.schemas.commands import GaitCommand, GaitName
from mulebot.schemas.sim import SimControlRequest

M = TypeVar("M", bound=StrictModel)

TWIST_TOPIC: Final = "/cmd_vel"
"""The client topic whose twists drive the robot (the Teleop panel's default topic)."""
TWIST_SCHEMAS: Final = frozenset({"geometry_msgs/Twist", "geometry_msgs/msg/Twist"})


class BridgeInputError(MulebotError):
    """A client's message or service call that the bridge cannot carry out; the message says why."""

    code = "bad_client_input"


class TwistVector(StrictModel):
    """A 3-vector of a twist; parts left out are zero (the Teleop panel sends all three)."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


class Twist(StrictModel):
    """``geometry_msgs/Twist`` as JSON: linear velocity (m/s) and angular velocity (rad/s), base frame."""

    linear: TwistVector = Field(default_factory=TwistVector)
    angular: TwistVector = Field(default_factory=TwistVector)


@dataclass(frozen=True)
class TwistLimits:
    """Bounds the bridge puts on a client's twist: forward speed (m/s) and yaw rate (rad/s), both signs."""

    max_speed_m_s: float = 0.5
    max_yaw_rate_rad_s: float = 1.0


def _errors(exc: ValidationError) -> str:
    return "; ".join(
        f"{'.'.join(str(p) for p in e['loc']) or 'message'}: {e['msg']}"
        for e in exc.errors(include_url=False, include_input=False)
    )


def velocity_from_twist(payload: bytes, limits: TwistLimits | None = None) -> Velocity:
    """The planar command of a JSON twist: linear.x and angular.z, each clamped to ``limits``.

    Raises :class:`BridgeInputError` for bytes that are not a JSON twist (or carry non-finite numbers).
    """
    try:
        twist = Twist.model_validate_json(payload)
    except ValidationError as exc:
        raise BridgeInputError(f"not a geometry_msgs/Twist in JSON: {_errors(exc)}") from exc
    limits = limits or TwistLimits()
    vx = min(limits.max_speed_m_s, max(-limits.max_speed_m_s, twist.linear.x))
    yaw = min(limits.max_yaw_rate_rad_s, max(-limits.max_yaw_rate_rad_s, twist.angular.z))
    return Velocity(vx, yaw)


class TwistDeadMan:
    """The last twist's time; :meth:`tick` answers the zero once no twist came for ``timeout_s``."""

    def __init__(self, timeout_s: float) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"the dead man's timeout must be positive, not {timeout_s}")
        self.timeout_s = timeout_s
        self.stops = 0
        self._last_s: float | None = None

    @property
    def armed(self) -> bool:
        """True from a twist until its stop."""
        return self._last_s is not None

    def on_twist(self, velocity: Velocity, now_s: float) -> Velocity:
        """Arm (or re-arm) with a twist that came at ``now_s``; a zero twist disarms. Returns what to send."""
        self._last_s = None if velocity.is_zero else now_s
        return velocity

    def tick(self, now_s: float) -> Velocity | None:
        """The zero to send when the twists stopped ``timeout_s`` ago (once), else ``None``."""
        if self._last_s is None or now_s - self._last_s < self.timeout_s:
            return None
        self._last_s = None
        self.stops += 1
        return Velocity()

    def release(self) -> Velocity | None:
        """The zero to send now when armed (the driving client went away), else ``None``."""
        if self._last_s is None:
            return None
        self._last_s = None
        return Velocity()


class ResetArgs(StrictModel):
    """``sim/reset``: put the robot back at its spawn point (or the given pose); reseed the terrain and parcels."""

    seed: int | None = Field(default=None, description="Seed of the terrain and parcels.")
    base_position_m: Vec3 | None = Field(default=None, description="Base origin in the world frame, m.")
    base_yaw_rad: float | None = Field(default=None, description="Base yaw about world z, rad.")


class SpawnParcelArgs(StrictModel):
    """``sim/spawn_parcel``: drop a box into the world."""

    size_m: Vec3 = Field(default=(0.2, 0.15, 0.1), description="Edge lengths, m.")
    mass_kg: float = Field(default=0.5, gt=0.0, description="Mass, kg.")
    position_m: Vec3 = Field(default=(0.6, 0.0, 0.1), description="Centre of the box in the world frame, m.")


class SetGaitArgs(StrictModel):
    """``gait/set``: the gait to run."""

    gait: GaitName = Field(description="stand, walk, trot, pace, bound, canter or gallop.")


def parse_args(model: type[M], payload: bytes, service: str) -> M:
    """``payload`` (empty: ``{}``) as ``model``, or :class:`BridgeInputError` naming ``service`` and each bad field."""
    text = payload.strip() or b"{}"
    try:
        return model.model_validate_json(text)
    except ValidationError as exc:
        raise BridgeInputError(f"{service}: bad arguments: {_errors(exc)}") from exc


def reset_request(payload: bytes) -> SimControlRequest:
    """The ``sim/control`` reset asked for by a ``sim/reset`` call (empty payload: the defaults)."""
    args = parse_args(ResetArgs, payload, "sim/reset")
    return SimControlRequest(
        op="reset", seed=args.seed, base_position_m=args.base_position_m, base_yaw_rad=args.base_yaw_rad
    )


def spawn_request(payload: bytes) -> SimControlRequest:
    """The ``sim/control`` spawn asked for by a ``sim/spawn_parcel`` call."""
    args = parse_args(SpawnParcelArgs, payload, "sim/spawn_parcel")
    try:
        return SimControlRequest(
            op="spawn_parcel",
            parcel_size_m=args.size_m,
            parcel_mass_kg=args.mass_kg,
            parcel_position_m=args.position_m,
        )
    except ValidationError as exc:
        raise BridgeInputError(f"sim/spawn_parcel: bad arguments: {_errors(exc)}") from exc


def gait_command(payload: bytes, stamp_ns: int) -> GaitCommand:
    """The ``cmd/gait`` asked for by a ``gait/set`` call."""
    return GaitCommand(stamp_ns=stamp_ns, gait=parse_args(SetGaitArgs, payload, "gait/set").gait)


def service_schema_text(model: type[StrictModel]) -> str:
    """The JSON Schema of a service's arguments (for the client's form)."""
    return json.dumps(model.model_json_schema())
