"""The delivery in one process, lock-step: the services' own node code on an in-memory bus.

The sim node's outputs and command inbox around :class:`mulebot.sim.runner.SimRunner`, the gait, IK and arms
nodes' setups, and the mission's bus world (:class:`mulebot.services.mission.remote.BusWorld`, fed by the mission
node's own subscriptions) all run on one :class:`mulebot.bus.local.LocalBus`: only the transport differs from a
delivery through the stack. Nothing runs on its own clock: each time the mission waits, its port steps the sim
one tick (:meth:`LockstepPort.idle`), the state goes out, and every node's callbacks have answered before the
next tick, so the run is lock-step and repeatable. ``sim/control`` requests are carried out by the runner on
the same thread.
"""

from __future__ import annotations

import argparse
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import cast

import zenoh
from pydantic import BaseModel

from mulebot.bus.clock import ServiceClock
from mulebot.bus.context import ServiceContext
from mulebot.bus.local import LocalBus
from mulebot.bus.log import ServiceLogger
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.services.arms.node import setup_with as arms_setup
from mulebot.services.gait.node import build_setup as gait_setup
from mulebot.services.ik.node import setup as ik_setup
from mulebot.services.mission.node import subscribe_senses
from mulebot.services.mission.remote import BusWorld, Senses
from mulebot.services.sim.node import DEFAULT_PUBLISH_HZ, CommandInbox, Outputs, publish_every
from mulebot.sim.runner import RunnerConfig, SimIO, SimRunner, SystemClock
from mulebot.sim.world import SimWorld

NEVER_STALE_NS = 2**62
"""In lock-step the wall time between two sim clock samples says nothing about the sim: it never goes stale."""
ARMS_CONTROL_HZ = 250.0
ARMS_HOLD_EVERY = 25
GAIT_CONTROL_HZ = 250
GAIT_COMMAND_TIMEOUT_S = 1.0
"""The arms and gait services' defaults (their ``--control-hz``, ``--hold-every``, ``--command-timeout``)."""


class LockstepPort:
    """The mission's port on the in-memory bus: its waits step the sim, its sim requests run on the runner."""

    def __init__(self, ctx: ServiceContext, runner: SimRunner) -> None:
        self.ctx = ctx
        self.runner = runner

    def publish(self, key: str, message: BaseModel) -> None:
        self.ctx.publish(key, message)

    def sim_control(self, request: SimControlRequest) -> SimControlReply:
        return self.runner.execute(request)

    def alive(self, service: str) -> bool:
        del service  # every node lives in this process
        return True

    def idle(self, changed: threading.Condition) -> None:
        changed.release()
        try:
            self.runner.tick()
        finally:
            changed.acquire()


class _Stack:
    """The nodes on one in-memory bus, each on a context of its own, and the sim runner they answer."""

    def __init__(self, robot: str, seed: int, gui: bool) -> None:
        self.session = cast(zenoh.Session, LocalBus())  # the part of a session a context uses, in memory
        self.robot = robot
        self.log = ServiceLogger("in-process", robot, "warning")
        self.contexts: list[ServiceContext] = []
        sim = self.context("sim")
        self.world = SimWorld(seed=seed, gui=gui)
        inbox = CommandInbox(sim, time.monotonic_ns)
        config = RunnerConfig(mode="lockstep", publish_every=publish_every(DEFAULT_PUBLISH_HZ))
        self.runner = SimRunner(self.world, SimIO(Outputs(sim), inbox.pending, inbox), sim.log, config, SystemClock())
        gait_args = argparse.Namespace(control_hz=GAIT_CONTROL_HZ, command_timeout=GAIT_COMMAND_TIMEOUT_S)
        gait_setup(gait_args)[1](self.context("gait"))
        ik_setup(self.context("ik"))
        arms_setup(ARMS_CONTROL_HZ, ARMS_HOLD_EVERY)(self.context("arms", follow_clock=True))
        self.mission = self.context("mission")

    def context(self, name: str, follow_clock: bool = False) -> ServiceContext:
        ctx = ServiceContext(self.session, name, self.robot, self.log)
        ctx.clock = ServiceClock(stale_ns=NEVER_STALE_NS)
        if follow_clock:
            ctx.follow_sim_clock()
        self.contexts.append(ctx)
        return ctx

    def close(self) -> None:
        for ctx in reversed(self.contexts):
            ctx.stop.set()
            ctx.close()
        self.world.close()


@contextmanager
def lockstep_world(mission_id: str, robot: str, seed: int = 0, gui: bool = False) -> Iterator[BusWorld]:
    """The mission's bus world on a fresh in-memory stack (sim, gait, IK, arms), closed on exit."""
    stack = _Stack(robot, seed, gui)
    senses = Senses()
    subscribe_senses(stack.mission, senses)
    try:
        stack.runner.tick()  # the first state, so the mission has a clock and a base
        yield BusWorld(LockstepPort(stack.mission, stack.runner), senses, mission_id)
    finally:
        stack.close()
