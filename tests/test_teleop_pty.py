"""``mulebot teleop`` driven through a pseudo-terminal: keys in, ``cmd/velocity`` and ``cmd/gait`` out on a real
router, the measured speed on the screen, and the dead man's switch's zero when the keys stop."""

from __future__ import annotations

import os
import queue
import select
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager

import pytest
import zenoh

from mulebot.schemas.base import Pose
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.registry import CMD_GAIT, CMD_VELOCITY, STATE_BASE, key_for
from mulebot.schemas.state import BaseState
from tests.zenoh_fixtures import REPO, python_env, stop_process

pytestmark = pytest.mark.integration

ROBOT = "teleoptest"
WAIT_S = 30.0


class Screen:
    """Everything the teleop wrote to its terminal, read from the pty's master side on a thread."""

    def __init__(self, master: int) -> None:
        self.master = master
        self.text = ""
        self._changed = threading.Condition()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while True:
            ready, _, _ = select.select([self.master], [], [], 1.0)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:  # the child closed the slave side
                return
            if not data:
                return
            with self._changed:
                self.text += data.decode(errors="replace")
                self._changed.notify_all()

    def wait_for(self, fragment: str, timeout_s: float = WAIT_S) -> None:
        """Block until ``fragment`` has been written after what was seen so far is consumed."""
        with self._changed:
            if not self._changed.wait_for(lambda: fragment in self.text, timeout_s):
                raise AssertionError(f"{fragment!r} not on the teleop's screen; it shows:\n{self.text[-2000:]}")


@contextmanager
def teleop(router: str, *extra: str) -> Iterator[tuple[subprocess.Popen[bytes], Screen]]:
    """``mulebot teleop`` on a fresh pty, yielded once it has printed its header (its publishers are declared)."""
    master, slave = os.openpty()
    command = [sys.executable, "-m", "mulebot.cli", "teleop", "--connect", router, "--robot", ROBOT, *extra]
    with tempfile.TemporaryFile() as log:
        process = subprocess.Popen(command, cwd=REPO, env=python_env(), stdin=slave, stdout=slave, stderr=log)
        os.close(slave)
        screen = Screen(master)
        try:
            try:
                screen.wait_for(f"mulebot teleop, robot {ROBOT}")
            except AssertionError as exc:
                log.seek(0)
                raise AssertionError(f"{exc}\nexit {process.poll()}; stderr:\n{log.read()[-3000:].decode()}") from exc
            yield process, screen
        finally:
            stop_process(process)
            os.close(master)


def _subscribe(session: zenoh.Session, key: str) -> tuple[zenoh.Subscriber[None], queue.Queue[bytes]]:
    received: queue.Queue[bytes] = queue.Queue()
    subscriber = session.declare_subscriber(key_for(key, robot=ROBOT), lambda s: received.put(s.payload.to_bytes()))
    return subscriber, received


def _next_velocity(received: queue.Queue[bytes], want_zero: bool) -> list[VelocityCommand]:
    """The velocity commands up to and including the first that is zero (``want_zero``) or not."""
    seen = []
    while True:
        command = VelocityCommand.model_validate_json(received.get(timeout=WAIT_S))
        seen.append(command)
        if (command.vx_m_s == 0.0 and command.yaw_rate_rad_s == 0.0) == want_zero:
            return seen


def test_keys_drive_and_the_dead_mans_switch_stops(router: str, zenoh_client: zenoh.Session) -> None:
    """``w`` sends the forward speed, repeatedly while it is held; once the keys stop, a zero follows."""
    subscriber, received = _subscribe(zenoh_client, CMD_VELOCITY)
    try:
        with teleop(router, "--speed", "0.2", "--deadman-s", "0.5") as (process, screen):
            os.write(screen.master, b"w")
            driving = _next_velocity(received, want_zero=False)[-1]
            assert driving.vx_m_s == pytest.approx(0.2) and driving.yaw_rate_rad_s == 0.0
            stopping = _next_velocity(received, want_zero=True)
            assert all(c.vx_m_s == pytest.approx(0.2) for c in stopping[:-1])
            os.write(screen.master, b"\x1b[A\x1b[D")  # up, then left: forward and turning
            turning = _next_velocity(received, want_zero=False)[-1]
            while turning.yaw_rate_rad_s == 0.0:
                turning = _next_velocity(received, want_zero=False)[-1]
            assert turning.vx_m_s == pytest.approx(0.2) and turning.yaw_rate_rad_s > 0.0
            os.write(screen.master, b" ")  # space: stop now
            assert _next_velocity(received, want_zero=True)[-1].vx_m_s == 0.0
            os.write(screen.master, b"q")
            assert process.wait(WAIT_S) == 0
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]


def test_gait_keys_and_the_measured_speed(router: str, zenoh_client: zenoh.Session) -> None:
    """``3`` publishes the trot; base states on the bus show as the measured speed; ``q`` stops and quits."""
    gaits, gait_received = _subscribe(zenoh_client, CMD_GAIT)
    velocities, velocity_received = _subscribe(zenoh_client, CMD_VELOCITY)
    base_publisher = zenoh_client.declare_publisher(key_for(STATE_BASE, robot=ROBOT))
    bases = [  # 0.37 m of progress along +x in one second of sim time
        BaseState.build(
            stamp_ns=stamp_ns,
            pose=Pose(position_m=(x_m, 0.0, 0.3), orientation_xyzw=(0.0, 0.0, 0.0, 1.0)),
            linear_velocity_m_s=(0.37, 0.0, 0.0),
            angular_velocity_rad_s=(0.0, 0.0, 0.0),
            linear_acceleration_m_s2=(0.0, 0.0, 9.81),
        )
        for stamp_ns, x_m in ((1_000_000_000, 0.0), (2_000_000_000, 0.37))
    ]
    try:
        with teleop(router) as (process, screen):
            os.write(screen.master, b"3")
            assert GaitCommand.model_validate_json(gait_received.get(timeout=WAIT_S)).gait == "trot"
            for base in bases:
                base_publisher.put(base.model_dump_json())
            screen.wait_for("measured vx +0.37 m/s")
            screen.wait_for("gait trot")
            os.write(screen.master, b"q")
            assert process.wait(WAIT_S) == 0
            assert _next_velocity(velocity_received, want_zero=True)[-1].vx_m_s == 0.0  # the stop on the way out
    finally:
        base_publisher.undeclare()  # type: ignore[no-untyped-call]
        gaits.undeclare()  # type: ignore[no-untyped-call]
        velocities.undeclare()  # type: ignore[no-untyped-call]
