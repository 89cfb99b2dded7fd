"""The walk stage in process: the route's steering (:class:`mulebot.services.mission.route.Route`) through the
gait's own chain (the gait and IK nodes on the in-memory bus, :func:`mulebot.apps.simloop.run_chain`), lock-step.

The planner is told where the CoM is (``PlannerConfig.com_x_m``): the robot's own stand CoM plus the parcel's
shift (:func:`mulebot.services.mission.route.walking_com_x_m`), as the mission service tells the gait service.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from pydantic import BaseModel

from mulebot.apps.simloop import ChainOptions, run_chain
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.registry import CMD_FEET, CMD_GAIT, CMD_VELOCITY, key_for
from mulebot.services.gait.planner import Command, PlannerConfig
from mulebot.services.mission.route import (
    SETTLE_S,
    Route,
    Steer,
    Walking,
    WalkPlan,
    WalkResult,
    walk_route,
    walking_com_x_m,
)
from mulebot.sim.world import SimWorld

Vec3 = tuple[float, float, float]
Sink = Callable[[str, BaseModel, int], None]
"""Takes the chain's command messages (key, message, sim stamp ns): foot targets, gait and velocity commands."""
COMMAND_KEYS = (CMD_FEET, CMD_GAIT, CMD_VELOCITY)


def walk_waypoints(world: SimWorld, plan: WalkPlan, sink: Sink | None = None, robot: str = DEFAULT_ROBOT) -> WalkResult:
    """Walk the plan's phases (:func:`mulebot.services.mission.route.walk_route`) with its gait.

    Everything is bounded by the plan's timeout of sim time. ``sink`` (if given) gets the chain's command messages
    on ``robot``'s keys; the state messages are left to the world (:mod:`mulebot.apps.delivery.recorded_world`).
    """
    config = PlannerConfig(com_x_m=walking_com_x_m(plan))
    start_s = world.time_ns / 1e9
    chain = _Chain(world, config, start_s + plan.timeout_s, sink, robot)
    x, y, _ = world.base_state().position_m
    walking = Walking(
        lambda steer: _drive(chain, steer),
        lambda: world.base_state().yaw_rad,
        lambda: world.joint_state().position_rad,
        lambda: world.time_ns / 1e9,
    )
    arrived = walk_route(Route(plan, (x, y)), walking)
    base = world.base_state()
    return WalkResult(arrived, base.position_m, base.yaw_rad, world.time_ns / 1e9 - start_s, config.com_x_m)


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
    """Run the gait chain with ``steer``'s commands until it returns None, then stand for the route's settle time.

    False when the deadline (sim time) comes first. The chain's command messages go to its sink.
    """
    world, sink = chain.world, chain.sink
    done_s = [-1.0]
    command_keys = frozenset(key_for(name, robot=chain.robot) for name in COMMAND_KEYS)

    def command_at(t_s: float) -> Command:
        if done_s[0] < 0.0:
            base = world.base_state()
            command = steer(base.position_m, base.yaw_rad)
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
