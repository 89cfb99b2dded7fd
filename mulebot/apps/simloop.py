"""The gait chain in one process, without Zenoh: planner → IK stream → :class:`mulebot.sim.world.SimWorld` → step.

For tuning gait parameters quickly and for the acceptance bench. It runs exactly the cores the services
run (the planner, ``mulebot.services.ik.stream.FootStream``, the sim world) at the same control rate, and yields
the same messages the bus would carry, as ``(key, model, stamp_ns)``, for :mod:`mulebot.services.analysis`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

from pydantic import BaseModel

from mulebot.errors import ConfigError
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.registry import CMD_FEET, CMD_GAIT, CMD_VELOCITY, STATE_BASE, STATE_CONTACTS, STATE_JOINTS, key_for
from mulebot.schemas.state import BaseState, FootContacts, JointState
from mulebot.services.gait.adapters import base_estimate, contact_flags, foot_targets
from mulebot.services.gait.planner import Command, PlannerConfig, Sensing, initial_state, step
from mulebot.services.ik.stream import FootStream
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


def run_chain(
    world: SimWorld,
    command_at: CommandAt,
    duration_s: float,
    config: PlannerConfig | None = None,
    options: ChainOptions = ChainOptions(),
) -> Iterator[Message]:
    """Walk ``world`` for ``duration_s`` of sim time; yield base, contacts and foot targets every control tick.

    Gait and velocity commands go out when they change, joint states every ``options.joints_every``-th tick.
    """
    steps_per_tick = _steps_per_tick(world, options.control_hz)
    dt_s = steps_per_tick / world.physics_hz
    names = (STATE_BASE, STATE_CONTACTS, STATE_JOINTS, CMD_FEET, CMD_GAIT, CMD_VELOCITY)
    keys = {name: key_for(name, robot=options.robot) for name in names}
    planner = config or PlannerConfig()
    state = initial_state(command_at(0.0))
    ik = FootStream()
    last: Command | None = None
    for tick in range(round(duration_s * options.control_hz)):
        base, contacts, joints = _messages(world)
        stamp = world.time_ns
        command = command_at(stamp / NS_PER_S)
        yield from _command_messages(keys, last, command, stamp)
        last = command
        yield keys[STATE_BASE], base, stamp
        yield keys[STATE_CONTACTS], contacts, stamp
        if tick % options.joints_every == 0:
            yield keys[STATE_JOINTS], joints, stamp
        state, plan = step(state, command, Sensing(base_estimate(base), contact_flags(contacts)), dt_s, planner)
        targets = foot_targets(plan, stamp)
        yield keys[CMD_FEET], targets, stamp
        joint_command, _failures = ik.step(targets)
        if joint_command is not None:
            world.set_joint_targets(joint_command.position_rad)
        world.step(steps_per_tick)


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
