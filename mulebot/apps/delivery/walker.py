"""The walk stage: follow waypoints with the gait's own chain (planner → IK stream → sim world), then stand.

It drives :func:`mulebot.apps.simloop.run_chain`, the same cores the gait and IK services run, in this
process, with a closed-loop command: a forward speed, and a yaw rate proportional to the heading error toward
a point :data:`LOOK_AHEAD_M` ahead on the current leg between waypoints (pure pursuit, so sideways drift is
walked back). At the last waypoint it stands, then turns in place to the last leg's heading. The planner is told
where the CoM is (``PlannerConfig.com_x_m``): the robot's own stand CoM plus the parcel's shift from
:func:`mulebot.services.arms.payload.payload_com_shift`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pydantic import BaseModel

from mulebot.apps.simloop import ChainOptions, run_chain
from mulebot.robot.pose import safe_stand_targets
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.commands import GaitName
from mulebot.schemas.registry import CMD_FEET, CMD_GAIT, CMD_VELOCITY, key_for
from mulebot.services.arms.payload import payload_com_shift
from mulebot.services.gait.com import com_in_base_m, stand_com_x_m
from mulebot.services.gait.planner import Command, PlannerConfig
from mulebot.sim.readouts import BaseReadout
from mulebot.sim.world import SimWorld

Vec3 = tuple[float, float, float]
Steer = Callable[[BaseReadout], "Command | None"]
"""The command for the current base state, or None when this phase is done."""
Sink = Callable[[str, BaseModel, int], None]
"""Takes the chain's command messages (key, message, sim stamp ns): foot targets, gait and velocity commands."""
COMMAND_KEYS = (CMD_FEET, CMD_GAIT, CMD_VELOCITY)
ALIGN_ATTEMPTS = 3
HEADING_GAIN = 1.5
MAX_YAW_RATE_RAD_S = 0.4
LOOK_AHEAD_M = 0.2
"""Pure pursuit: steer at the point this far ahead on the current leg, so a sideways drift is walked back."""
STOP_TOLERANCE_M = 0.005
"""The walk ends when the base is this close to the last waypoint along x (the doorstep work needs the stop)."""
SETTLE_S = 1.5
HEADING_TOLERANCE_RAD = 0.02
"""At the last waypoint the robot turns in place until its heading is the last leg's within this."""
SPEEDS_M_S: dict[GaitName, float] = {"trot": 0.12, "walk": 0.04}


@dataclass(frozen=True)
class WalkPlan:
    """Where and how to walk: the waypoints (world x, y, m), the gait, the sim-time bound on the whole walk (s),
    and the parcel carried: its mass (kg) and its centre in the base frame (m)."""

    waypoints_m: tuple[tuple[float, float], ...]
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


def walk_waypoints(world: SimWorld, plan: WalkPlan, sink: Sink | None = None, robot: str = DEFAULT_ROBOT) -> WalkResult:
    """Walk through the plan's waypoints with its gait, stand, and turn in place to the last leg's heading.

    The turn is retried (up to :data:`ALIGN_ATTEMPTS`) because settling into the stand can turn the body again.
    Everything is bounded by the plan's timeout of sim time. ``sink`` (if given) gets the chain's command messages
    on ``robot``'s keys; the state messages are left to the world (:mod:`mulebot.apps.delivery.recorded_world`).
    """
    waypoints_m, gait = plan.waypoints_m, plan.gait
    robot_com = com_in_base_m(safe_stand_targets(DEFAULT_SPEC))
    shift = payload_com_shift(robot_com, DEFAULT_SPEC.total_mass_kg, plan.payload_kg, plan.payload_in_base_m)
    config = PlannerConfig(com_x_m=stand_com_x_m() + shift[0])
    start_s = world.time_ns / 1e9
    chain = _Chain(world, config, start_s + plan.timeout_s, sink, robot)
    (x0, y0), (x1, y1) = (waypoints_m[-2] if len(waypoints_m) > 1 else (0.0, 0.0)), waypoints_m[-1]
    final_heading = math.atan2(y1 - y0, x1 - x0)
    progress = {"index": 0}

    start_xy = world.base_state().position_m[:2]
    legs = list(zip(((start_xy[0], start_xy[1]), *waypoints_m[:-1]), waypoints_m, strict=True))

    def route(base: BaseReadout) -> Command | None:
        x, y, _ = base.position_m
        while progress["index"] < len(legs) - 1 and _along(legs[progress["index"]], x, y) >= 1.0:
            progress["index"] += 1
        leg = legs[progress["index"]]
        if progress["index"] == len(legs) - 1 and _along(leg, x, y) * _length(leg) >= _length(leg) - STOP_TOLERANCE_M:
            return None
        tx, ty = _look_ahead(leg, x, y)
        return Command(gait, SPEEDS_M_S[gait], _yaw_rate(math.atan2(ty - y, tx - x), base.yaw_rad))

    def align(base: BaseReadout) -> Command | None:
        if abs(math.remainder(final_heading - base.yaw_rad, math.tau)) <= 0.5 * HEADING_TOLERANCE_RAD:
            return None
        return Command(gait, 0.0, _yaw_rate(final_heading, base.yaw_rad))

    arrived = _drive(chain, route)
    for _ in range(ALIGN_ATTEMPTS):
        error = math.remainder(final_heading - world.base_state().yaw_rad, math.tau)
        if not arrived or abs(error) <= HEADING_TOLERANCE_RAD:
            break
        arrived = _drive(chain, align)
    base = world.base_state()
    return WalkResult(arrived, base.position_m, base.yaw_rad, world.time_ns / 1e9 - start_s, config.com_x_m)


Leg = tuple[tuple[float, float], tuple[float, float]]


def _length(leg: Leg) -> float:
    (x0, y0), (x1, y1) = leg
    return max(math.hypot(x1 - x0, y1 - y0), 1e-9)


def _along(leg: Leg, x: float, y: float) -> float:
    """How far along ``leg`` the point (x, y) projects, as a fraction of its length (may leave [0, 1])."""
    (x0, y0), (x1, y1) = leg
    return ((x - x0) * (x1 - x0) + (y - y0) * (y1 - y0)) / _length(leg) ** 2


def _look_ahead(leg: Leg, x: float, y: float) -> tuple[float, float]:
    """The point :data:`LOOK_AHEAD_M` beyond the robot's projection on the leg's line (pure pursuit)."""
    (x0, y0), (x1, y1) = leg
    t = _along(leg, x, y) + LOOK_AHEAD_M / _length(leg)
    return (x0 + t * (x1 - x0), y0 + t * (y1 - y0))


def _yaw_rate(heading_rad: float, yaw_rad: float) -> float:
    error = math.remainder(heading_rad - yaw_rad, math.tau)
    return max(-MAX_YAW_RATE_RAD_S, min(MAX_YAW_RATE_RAD_S, HEADING_GAIN * error))


@dataclass(frozen=True)
class _Chain:
    """What every drive of one walk shares: the world, the planner's config, the sim-time deadline (s), and where
    the chain's command messages go (``sink``, on ``robot``'s keys)."""

    world: SimWorld
    config: PlannerConfig
    deadline_s: float
    sink: Sink | None
    robot: str


def _drive(chain: _Chain, steer: Steer) -> bool:
    """Run the gait chain with ``steer``'s commands until it returns None, then stand for :data:`SETTLE_S`.

    False when the deadline (sim time) comes first. The chain's command messages go to its sink.
    """
    world, sink = chain.world, chain.sink
    done_s = [-1.0]
    command_keys = frozenset(key_for(name, robot=chain.robot) for name in COMMAND_KEYS)

    def command_at(t_s: float) -> Command:
        if done_s[0] < 0.0:
            command = steer(world.base_state())
            if command is not None:
                return command
            done_s[0] = t_s
        return Command("stand")

    remaining = chain.deadline_s - world.time_ns / 1e9
    if remaining <= 0.0:
        return False
    for key, message, stamp_ns in run_chain(
        world, command_at, remaining, chain.config, ChainOptions(robot=chain.robot)
    ):
        if sink is not None and key in command_keys:
            sink(key, message, stamp_ns)
        if 0.0 <= done_s[0] <= world.time_ns / 1e9 - SETTLE_S:
            return True
    return False
