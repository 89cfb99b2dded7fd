"""`mulebot drive`: a bus client that walks the robot of a running `mulebot up`, then stops it.

The stack is `mulebot up --services sim,ik,gait` on a free port; the test watches `state/base` itself, so what
it checks is where the robot went, not what the client says.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator
from dataclasses import dataclass

import pytest
import zenoh

from mulebot.schemas.registry import STATE_BASE, key_for
from mulebot.schemas.state import BaseState, xyzw_from_rpy
from mulebot.services.analysis.window import SpeedWindow
from tests.zenoh_fixtures import (
    REPO,
    TokenWatch,
    client_session,
    free_endpoint,
    poll_until,
    python_env,
    router_session,
    stop_process,
)

ROBOT = "drivetest"
WAIT_S = 60.0
NS = 1_000_000_000


def _base(t_s: float, x_m: float, y_m: float, yaw_rad: float) -> BaseState:
    return BaseState(
        stamp_ns=round(t_s * NS),
        position_m=(x_m, y_m, 0.17),
        orientation_xyzw=xyzw_from_rpy(0.0, 0.0, yaw_rad),
        linear_velocity_m_s=(0.0, 0.0, 0.0),
        angular_velocity_rad_s=(0.0, 0.0, 0.0),
        linear_acceleration_m_s2=(0.0, 0.0, 9.81),
        roll_rad=0.0,
        pitch_rad=0.0,
        yaw_rad=yaw_rad,
    )


def test_speed_window_measures_along_the_heading_over_the_last_second() -> None:
    """The live line's speed is travel along the heading over the last second; backwards is negative; the turn
    rate is unwrapped through ±π."""
    heading = 3.0
    forward, turning = SpeedWindow(window_s=1.0), SpeedWindow(window_s=1.0)
    for i in range(31):  # 3 s at 10 Hz
        t = i / 10
        forward.feed(_base(t, -0.2 * t * math.cos(heading), -0.2 * t * math.sin(heading), heading))
        turning.feed(_base(t, 0.0, 0.0, math.remainder(math.pi - 0.05 + 0.1 * t, math.tau)))
    assert forward.speeds() == pytest.approx((-0.2, 0.0), abs=1e-9)
    assert turning.speeds() == pytest.approx((0.0, 0.1), abs=1e-9)
    assert forward.samples[0].stamp_ns == 2 * NS  # only the last second is kept


def _drive(*args: str, **popen: object) -> subprocess.Popen[str]:
    command = [sys.executable, "-m", "mulebot.cli", "drive", *args]
    return subprocess.Popen(command, cwd=REPO, env=python_env(), text=True, **popen)  # type: ignore[call-overload,no-any-return]


def test_bad_command_is_refused() -> None:
    """A non-positive --for is a config error, before any connection."""
    result = subprocess.run(
        [sys.executable, "-m", "mulebot.cli", "drive", "--for", "0"],
        cwd=REPO, env=python_env(), capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert result.returncode == 2 and "config_error" in result.stderr


@pytest.mark.integration
def test_without_a_stack_it_says_so() -> None:
    """With a router but no gait service, drive gives up after --ready-timeout and says what is missing."""
    endpoint = free_endpoint()
    with router_session(endpoint):
        process = _drive("--connect", endpoint, "--robot", ROBOT, "--ready-timeout", "2",
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
        out, err = process.communicate(timeout=WAIT_S)
    assert process.returncode == 2 and out == ""
    assert "gait service's token" in err and "mulebot up" in err


class BaseWatch:
    """The test's own view of the robot: every `state/base`."""

    def __init__(self, session: zenoh.Session) -> None:
        self.bases: list[BaseState] = []
        self.lock = threading.Lock()
        self.subscriber = session.declare_subscriber(key_for(STATE_BASE, robot=ROBOT), self._on_base)

    def _on_base(self, sample: zenoh.Sample) -> None:
        base = BaseState.model_validate_json(sample.payload.to_bytes())
        with self.lock:
            self.bases.append(base)

    def last(self) -> BaseState:
        """The latest base state (waits, bounded, for one)."""
        assert poll_until(lambda: bool(self.bases), WAIT_S)
        with self.lock:
            return self.bases[-1]

    def after(self, seconds: float) -> BaseState:
        """The first base state ``seconds`` of sim time after the latest one (waits, bounded); only states that
        come later count, since a reset starts the sim's time again."""
        with self.lock:
            assert self.bases, "no state/base yet"
            index, start = len(self.bases) - 1, self.bases[-1].stamp_ns
        target = start + round(seconds * NS)

        def later() -> BaseState | None:
            with self.lock:
                return next((b for b in self.bases[index:] if b.stamp_ns >= target), None)

        assert poll_until(lambda: later() is not None, WAIT_S + 3 * seconds), f"sim time did not pass {seconds} s"
        found = later()
        assert found is not None
        return found

    def close(self) -> None:
        """Undeclare."""
        self.subscriber.undeclare()  # type: ignore[no-untyped-call]


@dataclass
class Stack:
    """`mulebot up` for the test robot, and the test's view of its base."""

    endpoint: str
    watch: BaseWatch


@pytest.fixture(scope="module")
def stack() -> Iterator[Stack]:
    """`mulebot up --services sim,ik,gait` on a free port, with a client session watching `state/base`."""
    endpoint = free_endpoint()
    # a loaded machine starts three services slowly: readiness is checked, not its speed
    command = [sys.executable, "-m", "mulebot.cli", "up", "--listen", endpoint, "--robot", ROBOT,
               "--services", "sim,ik,gait", "--ready-timeout", "300"]  # fmt: skip
    with tempfile.TemporaryFile() as out:
        up = subprocess.Popen(command, cwd=REPO, env=python_env(), stdout=out, stderr=subprocess.DEVNULL)
        try:
            with client_session(endpoint, wait_s=WAIT_S) as session:
                tokens = TokenWatch(session)
                for name in ("sim", "ik", "gait"):
                    tokens.wait(f"mulebot/{ROBOT}/alive/{name}", 300.0)
                watch = BaseWatch(session)
                yield Stack(endpoint, watch)
                watch.close()
                tokens.close()
        finally:
            stop_process(up)


def _forward_m(a: BaseState, b: BaseState) -> float:
    """How far ``b`` is ahead of ``a`` along ``a``'s heading."""
    dx, dy = b.position_m[0] - a.position_m[0], b.position_m[1] - a.position_m[1]
    return dx * math.cos(a.yaw_rad) + dy * math.sin(a.yaw_rad)


def _assert_stands(watch: BaseWatch) -> None:
    """After a second for the gait to settle into the stand, the base stays put over the next second."""
    settled = watch.after(1.0)
    later = watch.after(1.0)
    moved = math.dist(settled.position_m[:2], later.position_m[:2])
    assert moved < 0.01, f"still moving after the drive: {moved:.3f} m in 1 s"


@pytest.mark.integration
@pytest.mark.sim
def test_drive_walks_the_robot_then_stands_it(stack: Stack) -> None:
    """`mulebot drive --gait trot --speed 0.25 --for 4` moves the robot forward as `state/base` shows, prints one
    JSON summary, and leaves it standing."""
    before = stack.watch.last()
    process = _drive("--connect", stack.endpoint, "--robot", ROBOT, "--gait", "trot", "--speed", "0.25",
                     "--for", "4", stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    out, err = process.communicate(timeout=WAIT_S + 10)
    assert process.returncode == 0, err[-2000:]
    summary = json.loads(out)
    assert summary["command"] == {"gait": "trot", "speed_m_s": 0.25, "yaw_rate_rad_s": 0.0, "for_s": 4.0,
                                  "robot": ROBOT}  # fmt: skip
    assert summary["stopped_by"] == "time" and summary["stop_acknowledged"] and summary["gait"] == "trot"
    assert "m/s (cmd +0.25)" in err  # the status line, on stderr
    assert _forward_m(before, stack.watch.last()) > 0.1
    assert summary["distance_m"] > 0.0 and summary["mean_speed_m_s"] > 0.0
    _assert_stands(stack.watch)


@pytest.mark.integration
@pytest.mark.sim
def test_ctrl_c_stops_the_robot(stack: Stack) -> None:
    """SIGINT ends a long drive early: the robot is stopped, and the summary says the signal ended it."""
    before = stack.watch.last()
    process = _drive("--connect", stack.endpoint, "--robot", ROBOT, "--for", "600",
                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    try:
        assert poll_until(lambda: _forward_m(before, stack.watch.last()) > 0.05, WAIT_S), "the robot never moved"
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=WAIT_S)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, err[-2000:]
    summary = json.loads(out)
    assert summary["stopped_by"] == "signal" and summary["stop_acknowledged"]
    _assert_stands(stack.watch)


@pytest.mark.integration
@pytest.mark.sim
def test_reset_starts_the_drive_from_the_spawn_point(stack: Stack) -> None:
    """`mulebot drive --reset` first resets the sim: the drive starts at the spawn point, sim time from zero."""
    before = stack.watch.last()
    process = _drive("--connect", stack.endpoint, "--robot", ROBOT, "--reset", "--for", "2",
                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    out, err = process.communicate(timeout=WAIT_S + 10)
    assert process.returncode == 0, err[-2000:]
    summary = json.loads(out)
    assert math.dist(summary["start_position_m"][:2], (0.0, 0.0)) < 0.05  # settling into the stand moves it a little
    with stack.watch.lock:
        assert any(b.stamp_ns < before.stamp_ns for b in stack.watch.bases[-500:])  # the sim's time started again
    _assert_stands(stack.watch)
