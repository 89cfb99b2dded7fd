"""The gait scheduler service: commands and robot state in, foot targets out at a fixed rate of sim time.

Subscribes ``cmd/velocity``, ``cmd/body``, ``cmd/gait``, ``state/base`` and ``state/contacts``; publishes
``cmd/feet`` (FootTargets) for the IK service. The control tick is driven by the base state's stamps (sim
time): whenever a base sample reaches the next tick of a fixed schedule (every 4 ms at 250 Hz), the planner
steps by the sim time elapsed since the last tick, so the rate follows the simulation whether it runs in
real time, faster or in lock-step. The default 250 Hz matches the sim's 4 ms base samples, so every sample is
a tick: a rate the sample rate is not a multiple of ticks at uneven intervals, and that jitter slows the gait.
A velocity command older than ``--command-timeout`` seconds of sim time counts as zero (a dead man's
switch); the gait, body height and pitch commands latch, and so does the CoM a body command gives (the
feet are centred under it: a carried parcel shifts it). When the sim's time goes back (a reset put the robot
back in its stand), the planner starts over from the stand.

Only the base state has a callback, run on the Zenoh thread that received it
(:meth:`~mulebot.bus.ServiceContext.subscribe_in_order`). The commands and the contacts are queued by Zenoh as
they come (:meth:`~mulebot.bus.ServiceContext.queued`) and taken when a base sample comes, before it is used:
the samples of one link are taken in the order they came. In lock-step every sample comes through the router
on one link, after what caused it, so a command sent after the answer to a state acts from the next state on,
as on the in-memory bus. (With a thread for each subscription, a command could overtake the state it followed
or be overtaken by the state it preceded, and a lock-step walk through the stack differed from the same walk
in process.) A tick costs one wake-up of the process, not one for each stream.

A tick uses the contacts of its own base sample. The sim publishes the contacts, then the base state, on one
link, so the contacts of a base sample are queued when it comes. Should they not be (another publisher), the
sample waits for them (:meth:`GaitNode.on_base`, :meth:`GaitNode.on_contacts`: the next base sample takes
them), unless the contacts are more than :data:`CONTACTS_WAIT_TICKS` ticks old (no contact stream: it ticks
with what it has); a waiting sample whose contacts have not come when the next base sample does ticks then,
so no tick is lost.
"""

from __future__ import annotations

import argparse
import threading
from dataclasses import replace
from typing import Final

from mulebot.bus import Service, ServiceContext, add_service_flags
from mulebot.bus.service import Setup
from mulebot.schemas.commands import BodyPoseCommand, FootTargets, GaitCommand, VelocityCommand
from mulebot.schemas.registry import CMD_BODY, CMD_FEET, CMD_GAIT, CMD_VELOCITY, STATE_BASE, STATE_CONTACTS
from mulebot.schemas.state import BaseState, FootContacts
from mulebot.services.gait.adapters import base_estimate, contact_flags, foot_targets
from mulebot.services.gait.com import stand_com_x_m
from mulebot.services.gait.planner import Command, PlannerConfig, PlannerState, Sensing, initial_state, step

NAME: Final = "gait"
NS_PER_S = 1_000_000_000
MAX_DT_S = 0.05
"""The longest step the planner takes at once (after a pause the sim's time may jump)."""
UNSTAMPED = -1
CONTACTS_WAIT_TICKS = 2


class GaitNode:
    """The node's state between callbacks (the callbacks hold ``lock``)."""

    def __init__(self, control_hz: int, command_timeout_s: float, config: PlannerConfig) -> None:
        self.tick_ns = NS_PER_S // control_hz
        self.timeout_ns = round(command_timeout_s * NS_PER_S)
        self.config = config
        self.command = Command()
        self.state: PlannerState = initial_state()
        self.velocity_at_ns: int | None = None
        self.contacts: FootContacts | None = None
        self.base: BaseState | None = None
        self.pending: BaseState | None = None
        self.last_tick_ns: int | None = None
        self.next_tick_ns = 0
        self.lock = threading.Lock()

    def restart(self) -> None:
        """Start over from the sim's stand, as after the node's start: the planner's state, its schedule, the
        samples held (the latched commands stay)."""
        self.state = initial_state()
        self.contacts, self.base, self.pending, self.last_tick_ns, self.next_tick_ns = None, None, None, None, 0
        if self.velocity_at_ns is not None:
            self.velocity_at_ns = UNSTAMPED

    def on_body(self, msg: BodyPoseCommand) -> None:
        """Latch the body height and pitch, and the CoM the feet are centred under (the robot's own when unset)."""
        self.command = replace(self.command, height_m=msg.height_m, pitch_rad=msg.pitch_rad)
        self.config = replace(self.config, com_x_m=stand_com_x_m() if msg.com_x_m is None else msg.com_x_m)

    def on_velocity(self, msg: VelocityCommand) -> None:
        """Latch a velocity command with the sim time it came at (the next base sample's, before any)."""
        self.command = replace(self.command, vx_m_s=msg.vx_m_s, yaw_rate_rad_s=msg.yaw_rate_rad_s)
        self.velocity_at_ns = UNSTAMPED if self.base is None else self.base.stamp_ns

    def on_base(self, base: BaseState) -> list[FootTargets]:
        """The ticks this base sample lets out: an older sample still waiting for its contacts goes first, with the
        contacts in hand; then this one, now if its contacts are in (or no contact stream is live), else it waits."""
        if self.base is not None and base.stamp_ns < self.base.stamp_ns - self.tick_ns:
            self.restart()  # the sim's time went back: a reset put the robot back in the stand
        out = []
        waiting = self.pending
        if waiting is not None and waiting.stamp_ns < base.stamp_ns:
            out.append(self.tick(waiting))
        self.pending = None
        contacts = self.contacts
        if contacts is not None and 0 < base.stamp_ns - contacts.stamp_ns <= CONTACTS_WAIT_TICKS * self.tick_ns:
            self.pending = base
        else:
            out.append(self.tick(base))
        return [t for t in out if t is not None]

    def on_contacts(self, contacts: FootContacts) -> list[FootTargets]:
        """Latch ``contacts``; the tick of the base sample that waited for them, if any."""
        self.contacts = contacts
        waiting = self.pending
        if waiting is None or waiting.stamp_ns > contacts.stamp_ns:
            return []
        self.pending = None
        targets = self.tick(waiting)
        return [] if targets is None else [targets]

    def tick(self, base: BaseState) -> FootTargets | None:
        """The foot targets for this base sample if a control tick is due, else None."""
        self.base = base
        stamp = base.stamp_ns
        if self.velocity_at_ns == UNSTAMPED:
            self.velocity_at_ns = stamp
        if self.last_tick_ns is not None and stamp < self.last_tick_ns:  # the sim was reset: start over
            self.state, self.last_tick_ns, self.next_tick_ns = initial_state(self.command), None, 0
        if self.last_tick_ns is not None and stamp < self.next_tick_ns:
            return None
        dt_s = 0.0 if self.last_tick_ns is None else min(MAX_DT_S, (stamp - self.last_tick_ns) / NS_PER_S)
        # ticks on a fixed schedule of sim time: a late sample does not push the later ones back
        self.next_tick_ns = max(self.next_tick_ns + self.tick_ns, stamp - self.tick_ns // 2)
        self.last_tick_ns = stamp
        command = self.command
        if self.velocity_at_ns is None or stamp - self.velocity_at_ns > self.timeout_ns:
            command = replace(command, vx_m_s=0.0, yaw_rate_rad_s=0.0)
        contacts = None if self.contacts is None else contact_flags(self.contacts)
        self.state, plan = step(self.state, command, Sensing(base_estimate(base), contacts), dt_s, self.config)
        return foot_targets(plan, stamp)


def build_setup(args: argparse.Namespace, config: PlannerConfig | None = None) -> tuple[GaitNode, Setup]:
    """The node and its ``setup(ctx)``, from the parsed flags; ``config`` replaces the planner's defaults (the
    in-process chain passes a tuned or payload-shifted one)."""
    node = GaitNode(args.control_hz, args.command_timeout, config or PlannerConfig(com_x_m=stand_com_x_m()))

    def setup(ctx: ServiceContext) -> None:
        gaits, bodies = ctx.queued(CMD_GAIT, GaitCommand), ctx.queued(CMD_BODY, BodyPoseCommand)
        velocities, contacts = ctx.queued(CMD_VELOCITY, VelocityCommand), ctx.queued(STATE_CONTACTS, FootContacts)

        def take_commands() -> None:  # under the lock, before a state sample is used
            for gait in gaits.drain():
                node.command = replace(node.command, gait=gait.gait)
                ctx.log.info("gait", gait=gait.gait)
            for body in bodies.drain():
                node.on_body(body)
            for velocity in velocities.drain():
                node.on_velocity(velocity)

        def publish(ticks: list[FootTargets]) -> None:
            for targets in ticks:
                ctx.publish(CMD_FEET, targets)

        def on_base(msg: BaseState) -> None:
            with node.lock:
                take_commands()
                for sample in contacts.drain():
                    publish(node.on_contacts(sample))
                publish(node.on_base(msg))

        ctx.publisher(CMD_FEET)
        ctx.subscribe_in_order(STATE_BASE, BaseState, on_base)

    return node, setup


def configure(parser: argparse.ArgumentParser) -> None:
    """The gait service's flags: the shared service flags, the control rate and the dead man's timeout."""
    add_service_flags(parser)
    group = parser.add_argument_group("gait")
    group.add_argument("--control-hz", type=int, default=250, help="foot-target rate in sim time (default: 250)")
    group.add_argument(
        "--command-timeout",
        type=float,
        default=1.0,
        metavar="S",
        help="sim seconds after the last cmd/velocity before the speed counts as zero (default: 1)",
    )


def service(args: argparse.Namespace) -> Service:
    """The gait service; its time is the sim's, taken from the base state stamps, so it follows no clock."""
    _node, setup = build_setup(args)
    return Service(NAME, args, setup, follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Run the gait service until stopped."""
    return service(args).run()
