"""The stack in one process, lock-step: the services' own node code on an in-memory bus.

The sim node's world, runner, outputs and command inbox (:func:`mulebot.services.sim.node.build_runner`), the
gait and IK nodes' setups, for a delivery the arms node's and the mission node itself
(:class:`mulebot.services.mission.node.MissionNode`: its request handling, stages, stage and result
messages), and with a recording the FK, viz and recorder nodes, all run on one
:class:`mulebot.bus.local.LocalBus`, each with its service's flag defaults: only the transport differs from
a run through the stack. The recorder stamps in sim time.

Nothing runs on its own clock: :meth:`LockstepStack.tick` steps the sim to its next state, the state goes
out, and every node's callbacks have answered before it returns, so a run is lock-step and repeatable. A
delivery's mission (:mod:`mulebot.apps.delivery.in_process`) ticks the sim each time it waits
(:meth:`LockstepPort.idle`); ``sim/control`` requests are carried out by the runner on the thread that
drives it.
"""

from __future__ import annotations

import argparse
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Final, cast

import zenoh
from pydantic import BaseModel

from mulebot.bus.clock import ServiceClock
from mulebot.bus.context import ServiceContext
from mulebot.bus.local import LocalBus
from mulebot.bus.log import ServiceLogger
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.services.arms import node as arms_node
from mulebot.services.fk import node as fk_node
from mulebot.services.gait import node as gait_node
from mulebot.services.gait.planner import PlannerConfig
from mulebot.services.ik.node import setup as ik_setup
from mulebot.services.mission.node import MissionNode, declare, subscribe_senses
from mulebot.services.mission.remote import BusWorld, Senses
from mulebot.services.recorder.node import RecorderNode
from mulebot.services.recorder.node import configure as recorder_configure
from mulebot.services.sim import node as sim_node
from mulebot.services.viz import node as viz_node
from mulebot.sim.runner import SimRunner
from mulebot.terrain import parse_terrain

NEVER_STALE_NS = 2**62
"""In lock-step the wall time between two sim clock samples says nothing about the sim: it never goes stale."""
DELIVERY: Final = ("gait", "ik", "arms", "mission")
WALK: Final = ("gait", "ik")
"""The nodes beside the sim for a delivery and for a walk."""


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


@dataclass(frozen=True)
class StackOptions:
    """What an in-process stack runs: the world's seed, terrain and GUI; ``services``, the nodes beside the sim
    (:data:`DELIVERY`, :data:`WALK`); ``record``, also the FK, viz and recorder nodes, recording ``mulebot/**``
    into that file (never over one); ``gait_config``, the gait planner's config in place of its defaults (a
    bench's tuned or payload-shifted one)."""

    seed: int = 0
    terrain: str = "flat"
    gui: bool = False
    services: tuple[str, ...] = DELIVERY
    record: Path | None = None
    gait_config: PlannerConfig | None = None


class LockstepStack:
    """The nodes on one in-memory bus (``bus``: a :class:`LocalBus` of the caller's, e.g. one that delays some
    keys), each on a context of its own, and the sim runner they answer. Use as a context manager; :meth:`close`
    finishes the recording."""

    def __init__(self, robot: str, options: StackOptions = StackOptions(), bus: LocalBus | None = None) -> None:
        self.session = cast(zenoh.Session, bus or LocalBus())  # the part of a session a context uses, in memory
        self.robot = robot
        self.log = ServiceLogger("in-process", robot, "warning")
        self.contexts: list[ServiceContext] = []
        self.runner = self._sim(options)
        self.world = self.runner.world
        self.mission: MissionNode | None = None
        try:
            if options.record is not None:
                self._recording(options.record, options.terrain)
            self._nodes(options)
        except BaseException:
            self.close()
            raise

    def _sim(self, options: StackOptions) -> SimRunner:
        """The sim node's world and runner, lock-step, on a context of its own."""
        flags = ["--sim-mode", "lockstep", "--seed", str(options.seed), "--terrain", options.terrain]
        sim = self.context("sim")
        try:
            args = service_args(sim_node.configure, self.robot, *flags, *(["--gui"] if options.gui else []))
            return sim_node.build_runner(sim, args, parse_terrain(options.terrain))
        except BaseException:
            sim.close()
            raise

    def _recording(self, path: Path, terrain: str) -> None:
        """The recorder node, stamping in sim time, and the FK and viz nodes whose output it records."""
        robot = self.robot
        recorder = RecorderNode(service_args(recorder_configure, robot, "--out", str(path)), lambda: self.world.time_ns)
        recorder.setup(self.context("recorder"))
        fk_node.build_setup(service_args(fk_node.configure, robot))(self.context("fk"))
        viz_node.build_setup(service_args(viz_node.configure, robot, "--terrain", terrain))(self.context("viz"))

    def _nodes(self, options: StackOptions) -> None:
        """The nodes of ``options.services``, each with its service's defaults."""
        robot, services = self.robot, options.services
        if "gait" in services:
            _node, gait_setup = gait_node.build_setup(service_args(gait_node.configure, robot), options.gait_config)
            gait_setup(self.context("gait"))
        if "ik" in services:
            ik_setup(self.context("ik"))
        if "arms" in services:
            arms = service_args(arms_node.configure, robot)
            arms_node.setup_with(arms.control_hz, arms.hold_every)(self.context("arms"))
        if "mission" in services:
            mission = self.context("mission")
            self.mission = MissionNode(mission, LockstepPort(mission, self.runner))
            declare(mission, self.mission)

    def tick(self) -> int:
        """Step the sim to its next state and publish it; every node has answered when this returns. The state's
        stamp, ns of sim time."""
        self.runner.tick()
        return self.world.time_ns

    def context(self, name: str) -> ServiceContext:
        """A new node's context on the bus (its clock never goes stale: a lock-step run may pause for long)."""
        ctx = ServiceContext(self.session, name, self.robot, self.log)
        ctx.clock = ServiceClock(stale_ns=NEVER_STALE_NS)
        self.contexts.append(ctx)
        return ctx

    def bus_world(self, mission_id: str) -> BusWorld:
        """A mission's world on this stack, for driving the nodes stage by stage (its senses of its own)."""
        senses = Senses()
        ctx = self.context(f"world-{mission_id}")
        subscribe_senses(ctx, senses)
        self.tick()
        return BusWorld(LockstepPort(ctx, self.runner), senses, mission_id)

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
