"""The gait chain in one process, for tuning gaits quickly, for the benches and the plots: the in-process stack
(:class:`mulebot.apps.lockstep.LockstepStack`, the sim, gait and IK nodes on an in-memory bus) stepped one state
at a time, with a client's commands.

:class:`CommandSchedule` is the client's side, the same for every lock-step walk (this chain and ``mulebot walk
--in-process`` or ``--sim-mode lockstep``): the gait when it changes, the velocity when it changes and every
:data:`VELOCITY_EVERY_S` of sim time (the gait's dead man's switch), each stamped with the state it follows.
:func:`run_chain` yields every message the bus carried, tick by tick, as ``(key, model, stamp_ns)`` in stamp
order, for :mod:`mulebot.services.analysis`: while a tick's messages are yielded the world holds that tick's
state (``stack.world``), so a caller may read more of it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator

from pydantic import BaseModel

from mulebot.apps.lockstep import WALK, LockstepStack, StackOptions
from mulebot.bus.local import LocalBus
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.registry import CMD_GAIT, CMD_VELOCITY
from mulebot.services.analysis.summary import USED_SUFFIXES, decode
from mulebot.services.gait.planner import Command, PlannerConfig

NS_PER_S = 1_000_000_000
VELOCITY_EVERY_S = 0.2
"""How often a client repeats the velocity command, s of sim time: well inside the gait's dead man's timeout."""
STAMP_ORDER = ("/state/joints", "/state/base", "/state/contacts", "/cmd/feet", "/cmd/gait", "/cmd/velocity")
"""A lock-step stream within one stamp: the sim's publication order, the chain's answer, the client's commands."""
Message = tuple[str, BaseModel, int]
CommandAt = Callable[[float], Command]
"""The command at a sim time (s)."""


class CommandSchedule:
    """A lock-step client's commands by sim time (see the module's docstring)."""

    def __init__(self) -> None:
        self.last: Command | None = None
        self.velocity_due_ns: int | None = None

    def due(self, command: Command, now_ns: int) -> list[tuple[str, BaseModel]]:
        """The (key pattern, message) pairs to send at sim time ``now_ns`` for ``command``."""
        out: list[tuple[str, BaseModel]] = []
        last = self.last
        if last is None or command.gait != last.gait:
            out.append((CMD_GAIT, GaitCommand(stamp_ns=now_ns, gait=command.gait)))
        changed = last is None or (command.vx_m_s, command.yaw_rate_rad_s) != (last.vx_m_s, last.yaw_rate_rad_s)
        if changed or self.velocity_due_ns is None or now_ns >= self.velocity_due_ns:
            velocity = VelocityCommand(stamp_ns=now_ns, vx_m_s=command.vx_m_s, yaw_rate_rad_s=command.yaw_rate_rad_s)
            out.append((CMD_VELOCITY, velocity))
            self.velocity_due_ns = now_ns + round(VELOCITY_EVERY_S * NS_PER_S)
        self.last = command
        return out


def in_stamp_order(stream: list[tuple[str, BaseModel]]) -> list[Message]:
    """A lock-step stream as the analysis core takes it: by stamp, then in :data:`STAMP_ORDER` (stable); messages
    without a stamp are left out."""

    def rank(key: str) -> int:
        return next((i for i, suffix in enumerate(STAMP_ORDER) if key.endswith(suffix)), len(STAMP_ORDER))

    stamped = [(key, message, getattr(message, "stamp_ns", None)) for key, message in stream]
    kept = [(key, message, stamp) for key, message, stamp in stamped if isinstance(stamp, int)]
    return sorted(kept, key=lambda item: (item[2], rank(item[0])))


def chain_stack(
    terrain: str = "flat", seed: int = 0, config: PlannerConfig | None = None, bus: LocalBus | None = None
) -> LockstepStack:
    """The in-process stack of a walk: the sim (``terrain``, ``seed``), gait (planner ``config``) and IK nodes,
    on ``bus`` (default: a plain in-memory bus)."""
    options = StackOptions(seed=seed, terrain=terrain, services=WALK, gait_config=config)
    return LockstepStack(DEFAULT_ROBOT, options, bus)


def run_chain(stack: LockstepStack, command_at: CommandAt, duration_s: float) -> Iterator[Message]:
    """Walk ``stack`` for ``duration_s`` of sim time after its first state, commanded by ``command_at``; yield
    the state, foot targets and commands of every tick, in stamp order."""
    heard: list[tuple[str, BaseModel]] = []
    client = stack.context("chain-client")
    listener = stack.session.declare_subscriber(
        f"mulebot/{stack.robot}/**", lambda sample: _keep(heard, str(sample.key_expr), sample.payload.to_bytes())
    )
    try:
        schedule = CommandSchedule()
        now = stack.tick()
        end_ns = now + round(duration_s * NS_PER_S)
        while True:
            yield from in_stamp_order(heard)
            heard.clear()
            if now >= end_ns:
                return
            for pattern, message in schedule.due(command_at(now / NS_PER_S), now):
                client.publish(pattern, message)
            now = stack.tick()
    finally:
        listener.undeclare()  # type: ignore[no-untyped-call]


def _keep(heard: list[tuple[str, BaseModel]], key: str, payload: bytes) -> None:
    if key.endswith(USED_SUFFIXES):
        heard.append((key, decode(key, payload)))
