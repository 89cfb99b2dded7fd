"""The walk-analysis core: feed it the message stream (live or recorded), read a summary with units in names.

Input: ``(key, message, stamp_ns)`` with the message a model of ``schemas`` or its JSON (str, bytes or
dict); keys it does not use are skipped. The summary covers the base motion (distance along the initial
heading, lateral drift, speeds, heading error against the commanded yaw rate), attitude extremes, a fall
flag, the static stability margin when three or more feet are down, and the gait measured from contacts.

The static stability margin means something only for a gait whose pattern keeps three or more feet down
through its whole cycle (the crawl, the stand: :func:`keeps_three_feet_down`). A trot, pace, bound, canter or
gallop stands on two feet or fewer for part of every cycle and stays up by its motion, so its summary gives the
margin as ``None``, with ``stability_margin_applies`` false.
"""

from __future__ import annotations

import itertools
import math
import queue
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field
from typing import Any

from pydantic import BaseModel

from mulebot.robot.names import LEGS, LegName
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.schemas.commands import FootTargets, GaitCommand, VelocityCommand
from mulebot.schemas.registry import model_for_key
from mulebot.schemas.state import BaseState, FootContacts, JointState
from mulebot.services.analysis.footfalls import FootfallTracker, offset_error_cycles
from mulebot.services.analysis.geometry import feet_and_com_in_world
from mulebot.services.gait.feedback import wrap_rad
from mulebot.services.gait.gaits import GAITS, Gait
from mulebot.services.gait.stability import stability_margin_m

NS_PER_S = 1e9
FALL_ATTITUDE_RAD = math.radians(45.0)
FALL_HEIGHT_FRACTION = 0.5
PATH_SAMPLE_S = 0.1
SUPPORT_HOLD_S = 0.0
"""The support measures (feet down, the margin) take the contact flags as they are: a foot that lost contact
in a sample is not down then. Only the footfall timing filters chatter (``footfalls.DEFAULT_HOLD_S``)."""
USED_SUFFIXES = ("/state/base", "/state/contacts", "/state/joints", "/cmd/feet", "/cmd/velocity", "/cmd/gait")


@dataclass
class Sample:
    """One base sample kept for plots: time (s), world position (m), roll/pitch/yaw (rad), forward speed (m/s)."""

    time_s: float
    position_m: tuple[float, float, float]
    rpy_rad: tuple[float, float, float]
    forward_speed_m_s: float


@dataclass
class StabilitySample:
    """One stability evaluation: time (s), CoM and support feet in world xy (m), margin (m)."""

    time_s: float
    com_xy_m: tuple[float, float]
    support_xy_m: list[tuple[float, float]]
    margin_m: float


@dataclass
class WalkSummary:
    """The numbers of one walk. Offsets are in cycles relative to left_front; ``None``: not measurable."""

    gait: str
    duration_s: float
    distance_m: float
    path_length_m: float
    mean_speed_m_s: float
    mean_speed_body_lengths_s: float
    lateral_drift_m: float
    lateral_drift_fraction: float | None
    heading_error_rad: float
    mean_yaw_rate_rad_s: float
    max_roll_rad: float
    max_pitch_rad: float
    min_height_m: float
    fell: bool
    fall_time_s: float | None
    min_feet_down: int | None
    under_three_feet_s: float
    stability_margin_applies: bool
    """Whether the gait's pattern keeps three feet down all cycle, so that the static margin means something."""
    min_stability_margin_m: float | None
    period_s: float | None
    footfall_offsets_cycles: dict[LegName, float] = field(default_factory=dict)
    duty_factors: dict[LegName, float] = field(default_factory=dict)
    offset_errors_cycles: dict[LegName, float] = field(default_factory=dict)
    touchdowns: dict[LegName, int] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The summary as a JSON-ready dict (infinities become None)."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


def keeps_three_feet_down(gait: Gait) -> bool:
    """Whether ``gait``'s pattern has three or more feet down at every phase of its cycle.

    The count of feet down changes only where a foot lands (its offset) or lifts (offset + duty), so checking
    the middle of each interval between those phases checks the whole cycle."""
    edges = sorted({gait.offset(leg) for leg in LEGS} | {(gait.offset(leg) + gait.duty) % 1.0 for leg in LEGS})
    middles = [(a + b) / 2 for a, b in itertools.pairwise([*edges, edges[0] + 1.0])]
    return min(gait.stance_count(phase) for phase in middles) >= 3


def decode(key: str, message: BaseModel | str | bytes | dict[str, Any]) -> BaseModel:
    """The message as its model: models pass through, JSON is validated against the key's registered model."""
    if isinstance(message, BaseModel):
        return message
    model = model_for_key(key)
    if isinstance(message, dict):
        return model.model_validate(message)
    return model.model_validate_json(message)


def drained(inbox: queue.Queue[tuple[str, bytes]]) -> Iterator[tuple[str, BaseModel]]:
    """Each (key, payload) waiting in ``inbox`` now, decoded (:func:`decode`); ends when the queue is empty."""
    while True:
        try:
            key, payload = inbox.get_nowait()
        except queue.Empty:
            return
        yield key, decode(key, payload)


class WalkAnalyzer:
    """Accumulates a walk from its messages; :meth:`summary` at any time.

    Motion before ``start_s`` (sim time, s) is not counted, and footfalls only from ``gait_settle_s``
    after the last gait command (a gait change blends over a cycle).
    """

    def __init__(self, spec: RobotSpec = DEFAULT_SPEC, start_s: float = 1.0, gait_settle_s: float = 1.0) -> None:
        self.spec = spec
        self.start_s = start_s
        self.gait_settle_s = gait_settle_s
        self.footfalls = FootfallTracker()
        self.support = FootfallTracker(hold_s=SUPPORT_HOLD_S)
        self.samples: list[Sample] = []
        self.stability: list[StabilitySample] = []
        self.targets: list[tuple[float, FootTargets]] = []
        self.feet_in_base: list[tuple[float, JointState]] = []
        self.gait = "stand"
        self.commanded_speed_m_s = 0.0
        """The last commanded forward speed, m/s (for plot titles)."""
        self._yaw_rate_cmd = 0.0
        self._expected_yaw_delta = 0.0
        self._last_base: BaseState | None = None
        self._start: BaseState | None = None
        self._path_m = 0.0
        self._path_anchor: tuple[float, float, float] | None = None
        self._max_roll = self._max_pitch = 0.0
        self._min_height = math.inf
        self._min_feet_down: int | None = None
        self._under_three_s = 0.0
        self._last_contacts_s: float | None = None
        self._fall_time_s: float | None = None
        self._fell = False
        self._gait_since_s = 0.0

    def feed_all(self, stream: Iterable[tuple[str, Any, int]]) -> WalkAnalyzer:
        """Feed every message of ``stream``; returns self."""
        for key, message, stamp_ns in stream:
            self.feed(key, message, stamp_ns)
        return self

    def feed(self, key: str, message: BaseModel | str | bytes | dict[str, Any], stamp_ns: int) -> None:
        """One message of the stream, in time order."""
        if not key.endswith(USED_SUFFIXES):
            return
        msg = decode(key, message)
        t = stamp_ns / NS_PER_S
        if isinstance(msg, BaseState):
            self._base(msg, t)
        elif isinstance(msg, FootContacts):
            flags = {leg: msg.feet[leg].in_contact for leg in LEGS}
            self.footfalls.feed(t, flags)
            self.support.feed(t, flags)
            if t >= self.start_s:
                down = sum(self.support.down().values())
                self._min_feet_down = down if self._min_feet_down is None else min(self._min_feet_down, down)
                if down < 3 and self._last_contacts_s is not None:
                    self._under_three_s += t - self._last_contacts_s
            self._last_contacts_s = t
        elif isinstance(msg, JointState):
            self._joints(msg, t)
        elif isinstance(msg, FootTargets):
            self.targets.append((t, msg))
        elif isinstance(msg, VelocityCommand):
            self._yaw_rate_cmd = msg.yaw_rate_rad_s
            self.commanded_speed_m_s = msg.vx_m_s
        elif isinstance(msg, GaitCommand) and msg.gait != self.gait:
            self.gait, self._gait_since_s = msg.gait, t

    def _base(self, msg: BaseState, t: float) -> None:
        last = self._last_base
        if last is not None and t >= self.start_s:
            self._expected_yaw_delta += self._yaw_rate_cmd * (msg.stamp_ns - last.stamp_ns) / NS_PER_S
        self._last_base = msg
        if t < self.start_s:
            return
        if self._start is None:
            self._start = msg
        yaw = msg.yaw_rad
        vx, vy, _ = msg.linear_velocity_m_s
        self.samples.append(
            Sample(t, msg.position_m, (msg.roll_rad, msg.pitch_rad, yaw), vx * math.cos(yaw) + vy * math.sin(yaw))
        )
        self._max_roll = max(self._max_roll, abs(msg.roll_rad))
        self._max_pitch = max(self._max_pitch, abs(msg.pitch_rad))
        if max(abs(msg.roll_rad), abs(msg.pitch_rad)) > FALL_ATTITUDE_RAD:
            self._fall(t)
        anchor = self._path_anchor
        if anchor is None or t - anchor[0] >= PATH_SAMPLE_S:
            if anchor is not None:
                self._path_m += math.hypot(msg.position_m[0] - anchor[1], msg.position_m[1] - anchor[2])
            self._path_anchor = (t, msg.position_m[0], msg.position_m[1])

    def _fall(self, t: float) -> None:
        if not self._fell:
            self._fell, self._fall_time_s = True, t

    def _joints(self, msg: JointState, t: float) -> None:
        base = self._last_base
        self.feet_in_base.append((t, msg))
        if base is None or t < self.start_s:
            return
        feet, com = feet_and_com_in_world(base.position_m, base.orientation_xyzw, msg.position_rad, self.spec)
        lowest = min(p[2] for p in feet.values()) - self.spec.leg.foot_radius_m
        height = base.position_m[2] - lowest
        self._min_height = min(self._min_height, height)
        if height < FALL_HEIGHT_FRACTION * self.spec.stand_height_m:
            self._fall(t)
        down = self.support.down()
        support = [(feet[leg][0], feet[leg][1]) for leg in LEGS if down[leg]]
        if len(support) >= 3:
            margin = stability_margin_m((com[0], com[1]), support)
            self.stability.append(StabilitySample(t, (com[0], com[1]), support, margin))

    def summary(self) -> WalkSummary:
        """The summary of everything fed so far."""
        start, end = self._start, self._last_base
        duration = distance = drift = heading_error = yaw_rate = 0.0
        if start is not None and end is not None and end.stamp_ns > start.stamp_ns:
            duration = (end.stamp_ns - start.stamp_ns) / NS_PER_S
            dx, dy = end.position_m[0] - start.position_m[0], end.position_m[1] - start.position_m[1]
            c, s = math.cos(start.yaw_rad), math.sin(start.yaw_rad)
            distance, drift = dx * c + dy * s, -dx * s + dy * c
            turned = self._unwrapped_yaw_change()
            heading_error = turned - self._expected_yaw_delta
            yaw_rate = turned / duration
        measured = self.footfalls.measure(since_s=max(self.start_s, self._gait_since_s + self.gait_settle_s))
        errors: dict[LegName, float] = {}
        planned = GAITS.get(self.gait)  # type: ignore[call-overload]
        if planned is not None and planned.name != "stand":
            errors = {leg: offset_error_cycles(v, planned.offset(leg)) for leg, v in measured.offsets_cycles.items()}
        margin_applies = keeps_three_feet_down(planned if planned is not None else GAITS["stand"])
        margins = [s.margin_m for s in self.stability] if margin_applies else []
        speed = distance / duration if duration > 0 else 0.0
        return WalkSummary(
            gait=self.gait,
            duration_s=duration,
            distance_m=distance,
            path_length_m=self._path_m,
            mean_speed_m_s=speed,
            mean_speed_body_lengths_s=speed / self.spec.body.length_m,
            lateral_drift_m=drift,
            lateral_drift_fraction=abs(drift) / abs(distance) if abs(distance) > 1e-6 else None,
            heading_error_rad=heading_error,
            mean_yaw_rate_rad_s=yaw_rate,
            max_roll_rad=self._max_roll,
            max_pitch_rad=self._max_pitch,
            min_height_m=self._min_height,
            fell=self._fell,
            fall_time_s=self._fall_time_s,
            min_feet_down=self._min_feet_down,
            under_three_feet_s=self._under_three_s,
            stability_margin_applies=margin_applies,
            min_stability_margin_m=min(margins) if margins else None,
            period_s=measured.period_s,
            footfall_offsets_cycles=dict(measured.offsets_cycles),
            duty_factors=dict(measured.duty),
            offset_errors_cycles=errors,
            touchdowns=dict(measured.touchdowns),
        )

    @property
    def commanded_yaw_rate_rad_s(self) -> float:
        """The last commanded yaw rate, rad/s."""
        return self._yaw_rate_cmd

    def _unwrapped_yaw_change(self) -> float:
        total = 0.0
        for a, b in itertools.pairwise(self.samples):
            total += wrap_rad(b.rpy_rad[2] - a.rpy_rad[2])
        return total
