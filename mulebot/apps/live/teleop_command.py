"""``mulebot teleop``: drive the robot from the keyboard, in the terminal.

A client of the bus: it publishes ``cmd/velocity`` and ``cmd/gait`` and reads ``state/base`` for the measured
speed, through the router of ``mulebot up`` (or any other: the usual ``--connect``/``--config`` flags). The
keys and the dead man's switch are :mod:`mulebot.apps.live.teleop`'s; this module holds the terminal and the
session. On the way out (``q``, Ctrl-C, an error) it sends a zero velocity.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

import zenoh

from mulebot.apps.live.teleop import HELP, Step, TeleopConfig, TeleopCore, Velocity, status_line
from mulebot.apps.live.terminal import KeyTerminal
from mulebot.bus import ServiceContext, ServiceLogger, add_service_flags, open_session
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.registry import ALIVE, CMD_GAIT, CMD_VELOCITY, STATE_BASE
from mulebot.schemas.state import BaseState
from mulebot.services.analysis.window import SpeedWindow

SCREEN_RATE_HZ = 10.0


def configure(parser: argparse.ArgumentParser) -> None:
    """The bus flags, the speeds and the dead man's timeout."""
    add_service_flags(parser)
    parser.set_defaults(log_level="warning")
    defaults = TeleopConfig()
    parser.add_argument("--speed", type=float, default=defaults.speed_m_s, help="forward speed setting, m/s")
    parser.add_argument("--max-speed", type=float, default=defaults.max_speed_m_s, help="bound of +/-, m/s")
    parser.add_argument("--yaw-rate", type=float, default=defaults.yaw_rate_rad_s, help="turn rate, rad/s")
    parser.add_argument(
        "--deadman-s",
        type=float,
        default=defaults.deadman_s,
        help=f"stop when no drive key came for this long, s (default {defaults.deadman_s})",
    )
    parser.epilog = HELP


class _Teleop:
    """The core between the terminal loop and the bus (the base callback runs on a Zenoh thread)."""

    def __init__(self, ctx: ServiceContext, core: TeleopCore) -> None:
        self.ctx = ctx
        self.core = core
        self.window = SpeedWindow()
        self.sensed: Velocity | None = None
        """The robot's speed and yaw rate from ``state/base`` over the last second (None before any)."""
        self.gait_service_up = False
        self._lock = threading.Lock()

    def on_gait_token(self, sample: zenoh.Sample) -> None:
        """Follow the gait service's liveliness token (its appearance re-sends the chosen gait)."""
        up = sample.kind == zenoh.SampleKind.PUT
        with self._lock:
            self.gait_service_up = up
        if up and self.core.gait is not None:
            self.send(Step(gait=self.core.gait))

    def on_base(self, base: BaseState) -> None:
        """The measured speed and yaw rate over the last second of sim time (anew after a sim reset)."""
        with self._lock:
            if self.window.samples and base.stamp_ns < self.window.samples[-1].stamp_ns:
                self.window = SpeedWindow()
            self.window.feed(base)
            self.sensed = Velocity(*self.window.speeds())

    def send(self, step: Step) -> None:
        """Publish what ``step`` asks for."""
        if step.gait is not None:
            self.ctx.publish(CMD_GAIT, GaitCommand(stamp_ns=self.ctx.now_ns(), gait=step.gait))
        if step.velocity is not None:
            self.send_velocity(step.velocity)

    def send_velocity(self, velocity: Velocity) -> None:
        """Publish ``velocity`` on ``cmd/velocity``, stamped with the sim's clock (wall time without it)."""
        command = VelocityCommand(
            stamp_ns=self.ctx.now_ns(), vx_m_s=velocity.vx_m_s, yaw_rate_rad_s=velocity.yaw_rate_rad_s
        )
        self.ctx.publish(CMD_VELOCITY, command)

    def status(self) -> str:
        """The status line now."""
        with self._lock:
            sensed, gait_up = self.sensed, self.gait_service_up
        return status_line(self.core, sensed, gait_up)

    def loop(self, terminal: KeyTerminal) -> None:
        """Read keys and tick until a quit key (or end of input)."""
        next_screen = 0.0
        while True:
            now = time.monotonic()
            wait = min(self.core.next_deadline_s(now), next_screen) - now
            for key in terminal.read_keys(wait):
                step = self.core.on_key(key, time.monotonic())
                self.send(step)
                if step.quit:
                    return
            now = time.monotonic()
            self.send(self.core.tick(now))
            if now >= next_screen:
                terminal.show(self.status())
                next_screen = now + 1.0 / SCREEN_RATE_HZ


def run(args: argparse.Namespace) -> int:
    """Drive until ``q``; a zero velocity is the last thing sent."""
    config = TeleopConfig(
        speed_m_s=args.speed, max_speed_m_s=args.max_speed, yaw_rate_rad_s=args.yaw_rate, deadman_s=args.deadman_s
    )
    log = ServiceLogger("teleop", args.robot, args.log_level)
    with KeyTerminal(sys.stdin, sys.stdout) as terminal, open_session(args) as session:  # keys unechoed from now
        ctx = ServiceContext(session, "client", args.robot, log)
        teleop = _Teleop(ctx, TeleopCore(config))
        try:
            ctx.follow_sim_clock()
            ctx.publisher(CMD_VELOCITY)
            ctx.publisher(CMD_GAIT)
            ctx.subscribe(STATE_BASE, BaseState, teleop.on_base)
            gait_token = ctx.key(ALIVE, service="gait")
            ctx.keep(session.liveliness().declare_subscriber(gait_token, teleop.on_gait_token, history=True))
            sys.stdout.write(f"mulebot teleop, robot {args.robot}\r\n{HELP}\r\n")
            try:
                teleop.loop(terminal)
            finally:
                teleop.send_velocity(Velocity())
        finally:
            ctx.close()
            log.close()
    return 0
