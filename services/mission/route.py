"""The walk to the door, as steering (pure): waypoints and the base pose in, gait commands out.

Pure pursuit: a forward speed, and a yaw rate proportional to the heading error toward a point
:data:`LOOK_AHEAD_M` ahead on the current leg between waypoints, so a sideways drift is walked back. At the
last waypoint the route ends (the walker stands), then :meth:`Route.align` turns in place to the last leg's
heading, and :func:`step_in_place` squares the stance when the stop left a foot out of line. Each steer is asked
for a command at every control tick, from the measured base; None means the phase is done. :func:`walk_route`
orders the phases once; whoever walks (the in-process chain or the mission service over the bus) brings the
clock, the robot and the drive.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from mulebot.robot.kinematics import foot_in_base_m
from mulebot.robot.names import LEGS, leg_joints
from mulebot.robot.pose import safe_stand_targets
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.commands import GaitName
from mulebot.services.arms.payload import payload_com_shift
from mulebot.services.gait.com import com_in_base_m, stand_com_x_m
from mulebot.services.gait.gaits import gait_named
from mulebot.services.gait.planner import Command

Vec3 = tuple[float, float, float]
XY = tuple[float, float]
Leg = tuple[XY, XY]
Steer = Callable[[Vec3, float], "Command | None"]
"""The command for the current base position (world, m) and yaw (rad), or None when this phase is done."""
HEADING_GAIN = 1.5
MAX_YAW_RATE_RAD_S = 0.4
LOOK_AHEAD_M = 0.2
"""Pure pursuit: steer at the point this far ahead on the current leg, so a sideways drift is walked back."""
STOP_TOLERANCE_M = 0.005
"""The walk ends when the base is this close to the last waypoint along x (the doorstep work needs the stop)."""
SETTLE_S = 1.5
"""After each phase the robot stands this long (sim time) before the next begins."""
ALIGN_ATTEMPTS = 3
"""The turn in place is retried this often: settling into the stand can turn the body again."""
HEADING_TOLERANCE_RAD = 0.02
"""At the last waypoint the robot turns in place until its heading is the last leg's within this."""
SQUARE_TOLERANCE_M = 0.02
"""A stop leaves each foot where its last step landed; the arms' paths to a doorstep pass close to the front
legs, so the walk ends with every foot's offset from its hip (base x) within this of the others'."""
SQUARE_ATTEMPTS = 2
IN_PLACE_GAIT: GaitName = "trot"
"""The robot turns and steps in place with this gait, whatever gait walked: a trot's diagonal pairs turn it and
land every foot under its hip (the touchdown rule at zero speed) in a fraction of a second with little sway; a
crawl in place must sway the body over each support triangle first, and that rocked a loaded robot back 10 cm
and over, with the stack's commands a tick late."""
SQUARE_CYCLES = 3.0
"""Stepping in place to square the stance lasts this many trot cycles."""
SPEEDS_M_S: dict[GaitName, float] = {"trot": 0.12, "walk": 0.04}
"""The forward speed of each gait a delivery may walk with."""


@dataclass(frozen=True)
class WalkPlan:
    """Where and how to walk: the waypoints (world x, y, m), the gait, the sim-time bound on the whole walk (s),
    and the parcel carried: its mass (kg) and its centre in the base frame (m)."""

    waypoints_m: tuple[XY, ...]
    gait: GaitName
    timeout_s: float
    payload_kg: float = 0.0
    payload_in_base_m: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class WalkResult:
    """Where the walk ended (world frame) and how long it took (s of sim time)."""

    arrived: bool
    position_m: Vec3
    yaw_rad: float
    duration_s: float
    com_x_m: float


@dataclass
class Route:
    """The steering of one walk, from where it starts (world x, y) through the plan's waypoints."""

    plan: WalkPlan
    start_xy_m: XY
    index: int = 0
    legs: list[Leg] = field(init=False)
    final_heading_rad: float = field(init=False)

    def __post_init__(self) -> None:
        points = self.plan.waypoints_m
        self.legs = list(zip((self.start_xy_m, *points[:-1]), points, strict=True))
        (x0, y0), (x1, y1) = (points[-2] if len(points) > 1 else (0.0, 0.0)), points[-1]
        self.final_heading_rad = math.atan2(y1 - y0, x1 - x0)

    def follow(self, position_m: Vec3, yaw_rad: float) -> Command | None:
        """The command that follows the route from this base pose; None once at the last waypoint."""
        x, y, _ = position_m
        while self.index < len(self.legs) - 1 and _along(self.legs[self.index], x, y) >= 1.0:
            self.index += 1
        leg = self.legs[self.index]
        if self.index == len(self.legs) - 1 and _along(leg, x, y) * _length(leg) >= _length(leg) - STOP_TOLERANCE_M:
            return None
        tx, ty = _look_ahead(leg, x, y)
        return Command(self.plan.gait, SPEEDS_M_S[self.plan.gait], _yaw_rate(math.atan2(ty - y, tx - x), yaw_rad))

    def heading_error_rad(self, yaw_rad: float) -> float:
        """How far the base's yaw is from the last leg's heading, rad (wrapped)."""
        return math.remainder(self.final_heading_rad - yaw_rad, math.tau)

    def align(self, position_m: Vec3, yaw_rad: float) -> Command | None:
        """The turn in place to the last leg's heading; None once within half the tolerance."""
        del position_m
        if abs(self.heading_error_rad(yaw_rad)) <= 0.5 * HEADING_TOLERANCE_RAD:
            return None
        return Command(IN_PLACE_GAIT, 0.0, _yaw_rate(self.final_heading_rad, yaw_rad))


def _length(leg: Leg) -> float:
    (x0, y0), (x1, y1) = leg
    return max(math.hypot(x1 - x0, y1 - y0), 1e-9)


def _along(leg: Leg, x: float, y: float) -> float:
    """How far along ``leg`` the point (x, y) projects, as a fraction of its length (may leave [0, 1])."""
    (x0, y0), (x1, y1) = leg
    return ((x - x0) * (x1 - x0) + (y - y0) * (y1 - y0)) / _length(leg) ** 2


def _look_ahead(leg: Leg, x: float, y: float) -> XY:
    """The point :data:`LOOK_AHEAD_M` beyond the robot's projection on the leg's line (pure pursuit)."""
    (x0, y0), (x1, y1) = leg
    t = _along(leg, x, y) + LOOK_AHEAD_M / _length(leg)
    return (x0 + t * (x1 - x0), y0 + t * (y1 - y0))


def _yaw_rate(heading_rad: float, yaw_rad: float) -> float:
    error = math.remainder(heading_rad - yaw_rad, math.tau)
    return max(-MAX_YAW_RATE_RAD_S, min(MAX_YAW_RATE_RAD_S, HEADING_GAIN * error))


def walking_com_x_m(plan: WalkPlan) -> float:
    """Where the gait should centre the feet along base x (m): the robot's stand CoM, shifted by the parcel."""
    robot_com = com_in_base_m(safe_stand_targets(DEFAULT_SPEC))
    shift = payload_com_shift(robot_com, DEFAULT_SPEC.total_mass_kg, plan.payload_kg, plan.payload_in_base_m)
    return stand_com_x_m() + shift[0]


def stance_spread_m(joint_positions_rad: Mapping[str, float]) -> float:
    """How far apart the feet's offsets from their hips are along base x (m): 0 for a square stance."""
    offsets = []
    for leg in LEGS:
        hip, knee = (joint_positions_rad[name] for name in leg_joints(leg))
        offsets.append(foot_in_base_m(leg, hip, knee)[0] - DEFAULT_SPEC.hip_in_base_m(leg)[0])
    return max(offsets) - min(offsets)


def step_in_place(now_s: Callable[[], float]) -> Steer:
    """Steer :data:`IN_PLACE_GAIT` at zero speed for :data:`SQUARE_CYCLES` of its cycles from now (sim time)."""
    end_s = now_s() + SQUARE_CYCLES * gait_named(IN_PLACE_GAIT).period_s

    def steer(position_m: Vec3, yaw_rad: float) -> Command | None:
        del position_m, yaw_rad
        return Command(IN_PLACE_GAIT, 0.0, 0.0) if now_s() < end_s else None

    return steer


@dataclass(frozen=True)
class Walking:
    """What :func:`walk_route` needs of whoever walks: ``drive(steer)`` runs a phase, True when it ended
    before the walk's deadline, and then stands for :data:`SETTLE_S`; the others sense the robot now."""

    drive: Callable[[Steer], bool]
    yaw_rad: Callable[[], float]
    joint_positions_rad: Callable[[], Mapping[str, float]]
    now_s: Callable[[], float]


def walk_route(route: Route, walking: Walking) -> bool:
    """The walk's phases in order: follow the route, turn to its last heading, square the stance; each phase
    retried while its check fails (a bounded number of times). True when every phase ended before the deadline."""
    arrived = walking.drive(route.follow)
    for _ in range(ALIGN_ATTEMPTS):
        if not arrived or abs(route.heading_error_rad(walking.yaw_rad())) <= HEADING_TOLERANCE_RAD:
            break
        arrived = walking.drive(route.align)
    for _ in range(SQUARE_ATTEMPTS):
        if not arrived or stance_spread_m(walking.joint_positions_rad()) <= SQUARE_TOLERANCE_M:
            break
        arrived = walking.drive(step_in_place(walking.now_s))
    return arrived
