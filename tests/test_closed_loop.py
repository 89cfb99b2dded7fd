"""The closed loop over real Zenoh: stand-pose foot targets → IK service → sim service, under ``mulebot up``.

The robot stands at its nominal height; a SIGKILLed IK service leaves the sim's watchdog holding the
stand, ``mulebot up`` restarts it, and the loop resumes (a commanded crouch takes effect).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator

import psutil
import pytest
import zenoh

from mulebot.bus import query_json
from mulebot.robot.names import LEGS
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.commands import FootTargets
from mulebot.schemas.health import ServiceHealth
from mulebot.schemas.registry import CMD_FEET, SIM_CONTROL, STATE_BASE, key_for
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import BaseState
from tests.zenoh_fixtures import REPO, TokenWatch, client_session, free_endpoint, python_env, stop_process

ROBOT = "looptest"
WAIT_S = 30.0
NS = 1_000_000_000


def _feet(foot_z_m: float) -> dict[str, tuple[float, float, float]]:
    return {leg: (DEFAULT_SPEC.hip_in_base_m(leg)[0], DEFAULT_SPEC.hip_in_base_m(leg)[1], foot_z_m) for leg in LEGS}


class Loop:
    """The test's side of the loop: a 100 Hz stand-pose publisher and a recorder of base states."""

    def __init__(self, session: zenoh.Session, *, publish: bool = True) -> None:
        self.session = session
        self.foot_z_m = DEFAULT_SPEC.stance.foot_z_in_base_m
        self.bases: list[BaseState] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._publisher = session.declare_publisher(
            key_for(CMD_FEET, robot=ROBOT), congestion_control=zenoh.CongestionControl.BLOCK
        )
        self._subscriber = session.declare_subscriber(key_for(STATE_BASE, robot=ROBOT), self._on_base)
        self._thread = threading.Thread(target=self._publish, daemon=True)
        if publish:
            self._thread.start()

    def _on_base(self, sample: zenoh.Sample) -> None:
        base = BaseState.model_validate_json(sample.payload.to_bytes())
        with self._lock:
            self.bases.append(base)

    def _publish(self) -> None:
        while not self._stop.wait(0.01):
            with self._lock:  # a controller's answer carries the stamp of the newest state it has seen
                stamp = self.bases[-1].stamp_ns if self.bases else 0
            message = FootTargets(stamp_ns=stamp, feet_in_base_m=_feet(self.foot_z_m))  # type: ignore[arg-type]
            self._publisher.put(message.model_dump_json())

    def wait_sim_time(self, seconds: float) -> list[BaseState]:
        """Block until ``seconds`` more of sim time have been published; the base states over that window."""
        waiter = threading.Event()
        start: tuple[int, int] | None = None  # (index, stamp) of the window's first sample
        for _ in range(int((WAIT_S + 2 * seconds) / 0.05)):  # bounded: real time plus a margin
            with self._lock:
                if start is None and self.bases:
                    start = (len(self.bases) - 1, self.bases[-1].stamp_ns)
                if start is not None and self.bases[-1].stamp_ns - start[1] >= seconds * NS:
                    return self.bases[start[0] :]
            waiter.wait(0.05)
        raise AssertionError(f"sim time did not advance {seconds} s within the bound")

    def sim_status(self) -> SimControlReply:
        """The sim's control status."""
        reply = query_json(
            self.session, key_for(SIM_CONTROL, robot=ROBOT), SimControlRequest(op="status"), reply_model=SimControlReply
        )
        assert isinstance(reply, SimControlReply)
        return reply

    def close(self) -> None:
        """Stop publishing and undeclare."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(5)
        self._subscriber.undeclare()  # type: ignore[no-untyped-call]
        self._publisher.undeclare()  # type: ignore[no-untyped-call]


@pytest.fixture(scope="module")
def stack() -> Iterator[tuple[subprocess.Popen[bytes], zenoh.Session, TokenWatch]]:
    """``mulebot up --services sim,ik`` on a free port, a client session on it, and a token watch."""
    endpoint = free_endpoint()
    command = [
        sys.executable,
        "-m",
        "mulebot.cli",
        "up",
        "--listen",
        endpoint,
        "--robot",
        ROBOT,
        "--services",
        "sim,ik",
    ]
    with tempfile.TemporaryFile() as out:
        up = subprocess.Popen(command, cwd=REPO, env=python_env(), stdout=out, stderr=subprocess.DEVNULL)
        try:
            with client_session(endpoint, wait_s=WAIT_S) as session:
                tokens = TokenWatch(session)
                for name in ("sim", "ik"):
                    tokens.wait(f"mulebot/{ROBOT}/alive/{name}", WAIT_S)
                yield up, session, tokens
                tokens.close()
        finally:
            stop_process(up)


def test_stands_at_nominal_height_then_survives_an_ik_kill(
    stack: tuple[subprocess.Popen[bytes], zenoh.Session, TokenWatch],
) -> None:
    """5 s of sim time within 5 mm of the stand height; IK SIGKILLed → watchdog stand → restart → resumes."""
    up, session, tokens = stack
    loop = Loop(session)
    try:
        loop.wait_sim_time(1.0)  # settle from the spawn pose
        window = loop.wait_sim_time(5.0)
        heights = [b.position_m[2] for b in window]
        assert len(heights) > 1000  # 250 Hz of sim time
        assert max(abs(h - DEFAULT_SPEC.stand_height_m) for h in heights) <= 0.005
        assert not loop.sim_status().holding_stand  # the loop, not the watchdog, holds it

        ik_key = f"mulebot/{ROBOT}/alive/ik"
        old = query_json(session, ik_key, b"", reply_model=ServiceHealth)
        assert isinstance(old, ServiceHealth)
        assert old.pid in {p.pid for p in psutil.Process(up.pid).children()}  # ours, through mulebot up
        os.kill(old.pid, signal.SIGKILL)
        tokens.wait(ik_key, WAIT_S, appearances=2)  # restarted; how soon is the policy's rule, unit-tested

        loop.foot_z_m = DEFAULT_SPEC.stance.foot_z_in_base_m + 0.01  # crouch 1 cm: only a live loop does this
        crouched = loop.wait_sim_time(2.0)[-50:]
        assert all(abs(b.position_m[2] - (DEFAULT_SPEC.stand_height_m - 0.01)) <= 0.005 for b in crouched)
        assert not loop.sim_status().holding_stand
    finally:
        loop.close()


def test_watchdog_holds_the_stand_without_commands(
    stack: tuple[subprocess.Popen[bytes], zenoh.Session, TokenWatch],
) -> None:
    """With no foot targets (so no joint commands), the sim's watchdog holds the stand at the stand height."""
    _, session, _ = stack
    ik_key = f"mulebot/{ROBOT}/alive/ik"
    watcher = Loop(session, publish=False)  # no foot targets: the IK service sends nothing, the watchdog must act
    try:
        watcher.wait_sim_time(1.0)
        status = watcher.sim_status()
        assert status.holding_stand
        heights = [b.position_m[2] for b in watcher.wait_sim_time(1.0)]
        assert max(abs(h - DEFAULT_SPEC.stand_height_m) for h in heights) <= 0.005
        assert query_json(session, ik_key, b"", reply_model=ServiceHealth)  # the IK service itself is alive
    finally:
        watcher.close()
