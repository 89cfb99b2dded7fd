"""The gait chain in one process: the sim world stepped lock-step with the gait and IK nodes on an in-memory bus.

For tuning gait parameters quickly, for the benches and for the in-process delivery's walk. The gait and IK
services' own setup code (:func:`mulebot.services.gait.node.build_setup`, :func:`mulebot.services.ik.node.setup`)
runs on a :class:`mulebot.bus.local.LocalBus`: each tick publishes the sim's base state and contacts, the gait
node's callbacks tick the planner and publish ``cmd/feet``, the IK node's turn them into ``cmd/joints/legs``,
and those targets are set before the world steps; a put returns once that chain has run, so no tick waits
and the run repeats exactly. What crosses the bus is the services' JSON, decoded and validated as in a service.
The messages are yielded as ``(key, model, stamp_ns)``, as the bus carried them, for
:mod:`mulebot.services.analysis`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import cast

import zenoh
from pydantic import BaseModel

from mulebot.bus.context import ServiceContext
from mulebot.bus.local import LocalBus
from mulebot.bus.log import ServiceLogger
from mulebot.errors import ConfigError
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.commands import FootTargets, GaitCommand, JointCommand, VelocityCommand
from mulebot.schemas.registry import (
    CMD_FEET,
    CMD_GAIT,
    CMD_JOINTS,
    CMD_VELOCITY,
    STATE_BASE,
    STATE_CONTACTS,
    STATE_JOINTS,
    key_for,
)
from mulebot.schemas.state import BaseState, FootContacts, JointState
from mulebot.services.gait.node import build_setup as gait_setup
from mulebot.services.gait.planner import Command, PlannerConfig
from mulebot.services.ik.node import setup as ik_setup
from mulebot.sim.messages import base_state_message, contacts_message, joint_state_message
from mulebot.sim.world import SimWorld

NS_PER_S = 1_000_000_000
Message = tuple[str, BaseModel, int]
CommandAt = Callable[[float], Command]
"""The command at a sim time (s)."""


def _messages(world: SimWorld) -> tuple[BaseState, FootContacts, JointState]:
    return (
        base_state_message(world.base_state()),
        contacts_message(world.foot_contacts()),
        joint_state_message(world.joint_state()),
    )


@dataclass(frozen=True)
class ChainOptions:
    """How the chain runs: the control rate (Hz; it must divide the world's physics rate), every how many ticks a
    joint state goes out (joint states are the bulk of the data), and the robot whose keys the messages carry."""

    control_hz: int = 250
    joints_every: int = 4
    robot: str = DEFAULT_ROBOT


class _Nodes:
    """The gait and IK nodes on one in-memory bus, and the sim's side of it: what it publishes, what comes back."""

    def __init__(self, options: ChainOptions, config: PlannerConfig, command_timeout_s: float) -> None:
        session = cast(zenoh.Session, LocalBus())  # the part of a session a context uses, in memory
        log = ServiceLogger("chain", options.robot, "warning")
        gait_args = argparse.Namespace(control_hz=options.control_hz, command_timeout=command_timeout_s)
        _node, setup_gait = gait_setup(gait_args, config)
        self.contexts = [ServiceContext(session, name, options.robot, log) for name in ("gait", "ik", "sim")]
        gait, ik, self.sim = self.contexts
        setup_gait(gait)
        ik_setup(ik)
        self.feet: list[FootTargets] = []
        self.legs: list[JointCommand] = []
        self.sim.subscribe(CMD_FEET, FootTargets, self.feet.append)
        self.sim.subscribe(CMD_JOINTS["legs"], JointCommand, self.legs.append)

    def publish(self, key: str, message: BaseModel) -> None:
        """Put ``message`` on the bus; the nodes' callbacks have run when this returns."""
        self.sim.publish(key, message)

    def answers(self) -> tuple[list[FootTargets], list[JointCommand]]:
        """The foot targets and leg commands published since the last call."""
        feet, legs = list(self.feet), list(self.legs)
        self.feet.clear()
        self.legs.clear()
        return feet, legs

    def close(self) -> None:
        for ctx in reversed(self.contexts):
            ctx.close()


def run_chain(
    world: SimWorld,
    command_at: CommandAt,
    duration_s: float,
    config: PlannerConfig | None = None,
    options: ChainOptions = ChainOptions(),
) -> Iterator[Message]:
    """Walk ``world`` for ``duration_s`` of sim time; yield base, contacts and foot targets every control tick.

    Gait and velocity commands go out when they change (the gait node's dead man's timeout outlasts the run: the
    in-process client is never late), joint states every ``options.joints_every``-th tick.
    """
    steps_per_tick = _steps_per_tick(world, options.control_hz)
    names = (STATE_BASE, STATE_CONTACTS, STATE_JOINTS, CMD_FEET, CMD_GAIT, CMD_VELOCITY)
    keys = {name: key_for(name, robot=options.robot) for name in names}
    nodes = _Nodes(options, config or PlannerConfig(), duration_s + 1.0)
    try:
        last: Command | None = None
        for tick in range(round(duration_s * options.control_hz)):
            base, contacts, joints = _messages(world)
            stamp = world.time_ns
            command = command_at(stamp / NS_PER_S)
            for key, message, at_ns in _command_messages(keys, last, command, stamp):
                nodes.publish(key, message)
                yield key, message, at_ns
            last = command
            nodes.publish(keys[STATE_BASE], base)
            yield keys[STATE_BASE], base, stamp
            nodes.publish(keys[STATE_CONTACTS], contacts)
            yield keys[STATE_CONTACTS], contacts, stamp
            if tick % options.joints_every == 0:
                yield keys[STATE_JOINTS], joints, stamp
            feet, legs = nodes.answers()
            for targets in feet:
                yield keys[CMD_FEET], targets, stamp
            for leg_command in legs:
                world.set_joint_targets(leg_command.position_rad)
            world.step(steps_per_tick)
    finally:
        nodes.close()


def _steps_per_tick(world: SimWorld, control_hz: int) -> int:
    """Physics steps per control tick; the control rate must divide the physics rate."""
    if world.physics_hz % control_hz:
        raise ConfigError(
            f"control rate {control_hz} Hz must divide the physics rate {world.physics_hz} Hz",
            control_hz=control_hz,
            physics_hz=world.physics_hz,
        )
    return world.physics_hz // control_hz


def _command_messages(keys: dict[str, str], last: Command | None, command: Command, stamp_ns: int) -> Iterator[Message]:
    """The gait and velocity commands a client would send for ``command``: each only when it differs from ``last``."""
    if last is None or command.gait != last.gait:
        yield keys[CMD_GAIT], GaitCommand(stamp_ns=stamp_ns, gait=command.gait), stamp_ns
    if last is None or (command.vx_m_s, command.yaw_rate_rad_s) != (last.vx_m_s, last.yaw_rate_rad_s):
        velocity = VelocityCommand(stamp_ns=stamp_ns, vx_m_s=command.vx_m_s, yaw_rate_rad_s=command.yaw_rate_rad_s)
        yield keys[CMD_VELOCITY], velocity, stamp_ns
