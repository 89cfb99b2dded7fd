"""The supervisor: restart policy and status table (pure), then ``mulebot up`` and ``mulebot health`` as
processes: tokens appear, a killed child comes back, SIGINT stops everything."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import psutil
import pytest
import zenoh
from mcap.reader import make_reader

from mulebot.bus import query_json
from mulebot.errors import ConfigError, UnknownNameError
from mulebot.schemas.health import ServiceHealth
from mulebot.services.recorder.reader import iter_messages
from mulebot.services.supervisor.catalog import CATALOG, default_services, select
from mulebot.services.supervisor.policy import ChildState, ChildStatus, RestartPolicy, status_table
from mulebot.services.supervisor.up import connect_endpoint
from tests.zenoh_fixtures import REPO, TokenWatch, client_session, free_endpoint, poll_until, python_env, stop_process

ROBOT = "suptest"
SERVICES = ("ik", "fk")
WAIT_S = 30.0
SIM_WAIT_S = 120.0
"""A sim and a recorder starting on a loaded machine."""


def test_restart_delay_is_zero_then_doubles_up_to_the_cap() -> None:
    """The first quick failure restarts at once; later ones wait 0.5, 1, 2, ... s, never more than the cap."""
    policy = RestartPolicy(base_delay_s=0.5, max_delay_s=4.0)
    assert [policy.delay_s(n) for n in range(1, 7)] == [0.0, 0.5, 1.0, 2.0, 4.0, 4.0]


def test_child_status_follows_start_token_exit_and_restart() -> None:
    """A child goes starting → ready (token) → backoff (exit) → starting (restart), counting restarts."""
    policy = RestartPolicy(stable_after_s=10.0)
    child = ChildStatus("ik")
    child.started(pid=100, now_s=0.0)
    child.token(alive=True)
    assert (child.state, child.restarts) == (ChildState.READY, 0)
    assert child.exited(-9, now_s=1.0, policy=policy) == 0.0
    assert (child.state, child.restart_due(1.0)) == (ChildState.BACKOFF, True)
    child.started(pid=101, now_s=1.0)
    assert child.exited(1, now_s=2.0, policy=policy) == policy.base_delay_s
    assert not child.restart_due(2.0) and child.restart_due(2.0 + policy.base_delay_s)
    child.started(pid=102, now_s=3.0)
    assert (child.restarts, child.pid, child.last_exit_code) == (2, 102, 1)
    assert child.exited(0, now_s=100.0, policy=policy) == 0.0  # stayed up long: healthy again


def test_status_table_lists_every_child() -> None:
    """The table has a header and one aligned row per child with pid, state, restarts and last exit."""
    a, b = ChildStatus("ik"), ChildStatus("sim")
    a.started(4242, 0.0)
    a.token(alive=True)
    lines = status_table([a, b]).splitlines()
    assert lines[0].split() == ["service", "pid", "state", "restarts", "last", "exit"]
    assert lines[1].split() == ["ik", "4242", "ready", "0", "-"]
    assert lines[2].split() == ["sim", "-", "starting", "0", "-"]
    assert lines[1].index("4242") == lines[0].index("pid")


def test_catalog_selection_and_endpoints() -> None:
    """Installed services are found without importing them; unknown names and port 0 are typed errors."""
    assert {"ik", "fk"} <= set(default_services()) <= set(CATALOG)
    assert [e.module for e in select(["fk", "ik"])] == ["mulebot.services.ik", "mulebot.services.fk"]
    with pytest.raises(UnknownNameError):
        select(["teleport"])
    assert connect_endpoint("tcp/0.0.0.0:7447") == "tcp/127.0.0.1:7447"
    with pytest.raises(ConfigError):
        connect_endpoint("tcp/127.0.0.1:0")


def _mulebot(*args: str) -> list[str]:
    return [sys.executable, "-m", "mulebot.cli", *args]


def _run_mulebot(*args: str) -> subprocess.CompletedProcess[str]:
    """``mulebot ARGS`` as a child process, its output captured; bounded by WAIT_S."""
    return subprocess.run(
        _mulebot(*args), cwd=REPO, env=python_env(), capture_output=True, text=True, timeout=WAIT_S, check=False
    )


@pytest.mark.integration
def test_health_without_services_exits_non_zero(router: str) -> None:
    """mulebot health on a router with no services says so and exits 1."""
    done = _run_mulebot("health", "--connect", router, "--timeout", "1")
    assert done.returncode == 1
    assert "no live services" in done.stdout


def test_up_fails_clearly_when_a_token_never_appears() -> None:
    """With a ready timeout too short for any service, mulebot up names the missing ones and exits 2."""
    endpoint = free_endpoint()
    done = _run_mulebot("up", "--listen", endpoint, "--robot", ROBOT, "--services", "ik", "--ready-timeout", "0.01")
    assert done.returncode == 2
    assert "no liveliness token from ['ik']" in done.stderr


def _health_lists_every_service(endpoint: str) -> None:
    health = _run_mulebot("health", "--connect", endpoint, "--json")
    assert health.returncode == 0
    assert all(f'"service": "{name}"' in health.stdout for name in SERVICES)


def _a_killed_ik_comes_back(session: zenoh.Session, tokens: TokenWatch, up_pid: int) -> None:
    ik_key = f"mulebot/{ROBOT}/alive/ik"
    old = query_json(session, ik_key, b"", reply_model=ServiceHealth)
    assert old.pid in {p.pid for p in psutil.Process(up_pid).children()}  # only a process this test started
    os.kill(old.pid, signal.SIGKILL)
    tokens.wait(ik_key, WAIT_S, appearances=2)
    new = query_json(session, ik_key, b"", reply_model=ServiceHealth)
    assert new.pid != old.pid and new.pid in {p.pid for p in psutil.Process(up_pid).children()}


@pytest.mark.integration
def test_up_supervises_restarts_and_stops_everything() -> None:
    """mulebot up: every token appears, health lists them, a SIGKILLed IK comes back, SIGINT stops all."""
    endpoint = free_endpoint()
    command = _mulebot("up", "--listen", endpoint, "--robot", ROBOT, "--services", ",".join(SERVICES))
    with tempfile.TemporaryFile() as out:
        up = subprocess.Popen(command, cwd=REPO, env=python_env(), stdout=out, stderr=subprocess.DEVNULL)
        try:
            with client_session(endpoint, wait_s=WAIT_S) as session:
                tokens = TokenWatch(session)
                for name in SERVICES:
                    tokens.wait(f"mulebot/{ROBOT}/alive/{name}", WAIT_S)

                _health_lists_every_service(endpoint)
                _a_killed_ik_comes_back(session, tokens, up.pid)
                tokens.close()

            children = psutil.Process(up.pid).children()
            os.kill(up.pid, signal.SIGINT)
            assert up.wait(WAIT_S) == 0
            gone, alive = psutil.wait_procs(children, timeout=WAIT_S)
            assert alive == [] and len(gone) == len(SERVICES)
        finally:
            stop_process(up)
        out.seek(0)
        printed = out.read().decode()
    assert "restarts" in printed and "ready" in printed


@pytest.mark.integration
def test_a_killed_supervisor_leaves_no_service_running() -> None:
    """SIGKILL to mulebot up (no chance to stop its children): the kernel stops each child for it."""
    endpoint = free_endpoint()
    command = _mulebot("up", "--listen", endpoint, "--robot", ROBOT, "--services", ",".join(SERVICES))
    up = subprocess.Popen(command, cwd=REPO, env=python_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    children: list[psutil.Process] = []
    try:
        with client_session(endpoint, wait_s=WAIT_S) as session:
            tokens = TokenWatch(session)
            for name in SERVICES:
                tokens.wait(f"mulebot/{ROBOT}/alive/{name}", WAIT_S)
            tokens.close()
        children = psutil.Process(up.pid).children()
        assert len(children) == len(SERVICES)
        os.kill(up.pid, signal.SIGKILL)
        up.wait(WAIT_S)
        gone, alive = psutil.wait_procs(children, timeout=WAIT_S)
        assert alive == [] and len(gone) == len(SERVICES)
    finally:
        stop_process(up)
        for child in children:  # only on failure: the processes this test started, by pid
            if child.is_running():
                child.kill()


@pytest.mark.integration
@pytest.mark.sim
def test_up_with_record_runs_the_recorder_as_a_peer_service(tmp_path: Path) -> None:
    """mulebot up --record: the recorder is one of the supervised services, a peer like the others, and writes
    the sim's state into recordings/ under the working directory; SIGINT finishes the file."""
    endpoint = free_endpoint()
    command = _mulebot("up", "--listen", endpoint, "--robot", ROBOT, "--services", "sim", "--record")
    up = subprocess.Popen(command, cwd=tmp_path, env=python_env(), stdout=subprocess.DEVNULL)
    try:
        with client_session(endpoint, wait_s=WAIT_S) as session:
            tokens = TokenWatch(session)
            for name in ("sim", "recorder"):
                tokens.wait(f"mulebot/{ROBOT}/alive/{name}", SIM_WAIT_S)
            tokens.close()
        recorder = next(c for c in psutil.Process(up.pid).children() if "mulebot.services.recorder" in c.cmdline())
        assert recorder.cmdline()[recorder.cmdline().index("--mode") + 1] == "peer"
        recordings = tmp_path / "recordings"
        base_key = f"mulebot/{ROBOT}/state/base"
        assert poll_until(lambda: any(recordings.glob("*.mcap")) and _recorded(recordings, base_key) > 0, SIM_WAIT_S)
        os.kill(up.pid, signal.SIGINT)
        assert up.wait(SIM_WAIT_S) == 0
    finally:
        stop_process(up)
    (path,) = recordings.glob(f"{ROBOT}-*.mcap")
    with path.open("rb") as stream:
        assert make_reader(stream).get_summary() is not None  # finished: indexed, with its summary
    assert _recorded(recordings, base_key) > 0


def _recorded(recordings: Path, key: str) -> int:
    return sum(1 for path in recordings.glob("*.mcap") for m in iter_messages(path) if m.key == key)
