"""The delivery in one process, lock-step: the services' own node code on an in-memory bus.

The sim node's outputs and command inbox around :class:`mulebot.sim.runner.SimRunner`, the gait, IK and arms
nodes' setups, and the mission node itself (:class:`mulebot.services.mission.node.MissionNode`, the service's
request handling, stages, stage and result messages) all run on one :class:`mulebot.bus.local.LocalBus`, each
with the flags' defaults of its service: only the transport differs from a delivery through the stack. With a
recording, the FK and viz nodes and the recorder node join them, the recorder stamping in sim time.

Nothing runs on its own clock: each time the mission waits, its port steps the sim one tick
(:meth:`LockstepPort.idle`), the state goes out, and every node's callbacks have answered before the next
tick, so the run is lock-step and repeatable. ``sim/control`` requests are carried out by the runner on the
mission's thread, the only one that drives it.
"""

from __future__ import annotations

import argparse
import threading
import time
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any, cast

import zenoh
from pydantic import BaseModel

from mulebot.apps.delivery.client import Say, accepted, stage_line
from mulebot.bus.clock import ServiceClock
from mulebot.bus.context import ServiceContext
from mulebot.bus.local import LocalBus
from mulebot.bus.log import ServiceLogger
from mulebot.errors import ServiceError
from mulebot.schemas.mission import DeliverRequest, MissionResult, MissionStage
from mulebot.schemas.registry import MISSION_RESULT, MISSION_STAGE
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.services.arms import node as arms_node
from mulebot.services.fk import node as fk_node
from mulebot.services.gait import node as gait_node
from mulebot.services.ik.node import setup as ik_setup
from mulebot.services.mission.node import MissionNode, declare, subscribe_senses
from mulebot.services.mission.remote import BusWorld, Senses
from mulebot.services.recorder.node import RecorderNode
from mulebot.services.recorder.node import configure as recorder_configure
from mulebot.services.sim.node import DEFAULT_PUBLISH_HZ, CommandInbox, Outputs, publish_every
from mulebot.services.viz import node as viz_node
from mulebot.sim.runner import RunnerConfig, SimIO, SimRunner, SystemClock
from mulebot.sim.world import SimWorld

NEVER_STALE_NS = 2**62
"""In lock-step the wall time between two sim clock samples says nothing about the sim: it never goes stale."""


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


def service_args(configure: Callable[[argparse.ArgumentParser], None], robot: str, *argv: str) -> argparse.Namespace:
    """A service's parsed flags: its defaults, on ``robot``, plus ``argv``."""
    parser = argparse.ArgumentParser(add_help=False)
    configure(parser)
    return parser.parse_args([*argv, "--robot", robot])


class LockstepStack:
    """The nodes on one in-memory bus, each on a context of its own, and the sim runner they answer.

    ``record``: also the FK, viz and recorder nodes, recording ``mulebot/**`` into that file (never over one).
    Use as a context manager; :meth:`close` finishes the recording.
    """

    def __init__(self, robot: str, seed: int = 0, gui: bool = False, record: Path | None = None) -> None:
        self.session = cast(zenoh.Session, LocalBus())  # the part of a session a context uses, in memory
        self.robot = robot
        self.log = ServiceLogger("in-process", robot, "warning")
        self.contexts: list[ServiceContext] = []
        self.world = SimWorld(seed=seed, gui=gui)
        try:
            sim = self.context("sim")
            inbox = CommandInbox(sim, time.monotonic_ns)
            config = RunnerConfig(mode="lockstep", publish_every=publish_every(DEFAULT_PUBLISH_HZ))
            io = SimIO(Outputs(sim), inbox.pending, inbox)
            self.runner = SimRunner(self.world, io, sim.log, config, SystemClock())
            if record is not None:
                recorder = RecorderNode(
                    service_args(recorder_configure, robot, "--out", str(record)), lambda: self.world.time_ns
                )
                recorder.setup(self.context("recorder"))
                fk_node.build_setup(service_args(fk_node.configure, robot))(self.context("fk"))
                viz_node.build_setup(service_args(viz_node.configure, robot))(self.context("viz", True))
            gait_node.build_setup(service_args(gait_node.configure, robot))[1](self.context("gait"))
            ik_setup(self.context("ik"))
            arms = service_args(arms_node.configure, robot)
            arms_node.setup_with(arms.control_hz, arms.hold_every)(self.context("arms", True))
            mission = self.context("mission")
            self.mission = MissionNode(mission, LockstepPort(mission, self.runner))
            declare(mission, self.mission)
            self.runner.tick()  # the first state, so the mission has a clock and a base
        except BaseException:
            self.close()
            raise

    def context(self, name: str, follow_clock: bool = False) -> ServiceContext:
        """A new node's context on the bus; ``follow_clock``: its clock follows the sim's ``clock``."""
        ctx = ServiceContext(self.session, name, self.robot, self.log)
        ctx.clock = ServiceClock(stale_ns=NEVER_STALE_NS)
        if follow_clock:
            ctx.follow_sim_clock()
        self.contexts.append(ctx)
        return ctx

    def deliver(self, request: DeliverRequest, say: Say) -> dict[str, Any]:
        """Run one delivery through the mission node, its stages told to ``say``; the mission's summary."""
        results: list[MissionResult] = []
        client = self.context("deliver")
        client.subscribe(MISSION_STAGE, MissionStage, lambda stage: say(stage_line(stage)))
        client.subscribe(MISSION_RESULT, MissionResult, results.append)
        reply = accepted(self.mission.on_deliver(request))
        say(f"mission {reply.mission_id} accepted")
        thread = self.mission.thread
        if thread is None:
            raise ServiceError(f"mission {reply.mission_id} was accepted but did not start")
        try:
            thread.join()
        finally:
            if thread.is_alive() and self.mission.world is not None:  # interrupted: stop the mission's stages
                self.mission.world.cancel()
                thread.join()
        if not results:
            raise ServiceError(f"mission {reply.mission_id} ended without a result", mission_id=reply.mission_id)
        return dict(results[-1].summary)

    def bus_world(self, mission_id: str) -> BusWorld:
        """A mission's world on this stack, for driving the nodes stage by stage (its senses of its own)."""
        senses = Senses()
        subscribe_senses(self.context(f"world-{mission_id}"), senses)
        self.runner.tick()
        return BusWorld(LockstepPort(self.mission.ctx, self.runner), senses, mission_id)

    def close(self) -> None:
        """Close every node's context (the recorder finishes its file), then the world."""
        for ctx in reversed(self.contexts):
            ctx.stop.set()
            ctx.close()
        self.world.close()

    def __enter__(self) -> LockstepStack:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, value: BaseException | None, traceback: TracebackType | None
    ) -> None:
        self.close()
