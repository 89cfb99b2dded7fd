"""Every command the README shows is run: here (in README order, as a user would), by CI, or, where this machine
cannot (no Docker engine, no zenohd), checked statically by the deploy tests, which this file names.

Runs use a free loopback port: ``mulebot up`` gets ``--listen``, clients ``--connect``, and the stock
``zenoh`` command's ``tcp/127.0.0.1:7447`` is rewritten to the same endpoint.
"""

from __future__ import annotations

import json
import re
import shlex
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from mulebot.bus import query_json
from mulebot.errors import ServiceError
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.schemas.registry import RECORDER_CONTROL, key_for
from mulebot.services.supervisor.catalog import default_services
from tests.zenoh_fixtures import REPO, client_session, free_endpoint, python_env, router_session, stop_process

README = REPO / "README.md"
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
WAIT_S = 90.0
COMMAND_S = 300.0
"""The bound on one README command's run: only a failing run meets it (the delivery alone takes minutes on a
loaded machine)."""
UP_READY_S = 300.0
"""`mulebot up`'s readiness bound here: on a loaded machine seven services take longer than its default 60 s to
start, and the test checks that they start, not how fast."""
PAUSE = threading.Event()  # never set: its wait() is a bounded pause between polls

RUN_BY_CI = {"make demo", "make test"}
COMPOSE_TEST = REPO / "deploy" / "ci" / "compose_test.sh"
"""`make compose-test`, the last stage of .ci/run: it runs the README's `docker compose` commands for real."""
STATIC_ONLY = {
    "curl -s -H 'Content-Type: application/json' -d": "tests/test_deploy_secured.py",
}
"""Commands no run can make here (no zenohd: the REST plugin), and the test that checks them instead."""


def readme_commands() -> list[str]:
    """The commands in the README's ``sh`` blocks, comments stripped, in order."""
    commands = []
    for block in re.findall(r"```sh\n(.*?)```", README.read_text(), flags=re.S):
        for line in block.splitlines():
            command = line.split(" #")[0].strip()
            if command:
                commands.append(command)
    return commands


def readme_python_blocks() -> list[str]:
    """The README's ``python`` blocks, each a whole program."""
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def readme_error_reply() -> dict[str, object]:
    """The IK error reply the README shows (its one ``json`` block with an ``error``)."""
    blocks = [json.loads(b) for b in re.findall(r"```json\n(.*?)```", README.read_text(), flags=re.S)]
    (reply,) = [b for b in blocks if "error" in b]
    return reply  # type: ignore[no-any-return]


def _static(command: str) -> str | None:
    return next((test for prefix, test in STATIC_ONLY.items() if command.startswith(prefix)), None)


def _mulebot(command: str, endpoint: str) -> list[str]:
    """A README ``mulebot ...`` command as argv, pointed at ``endpoint``."""
    words = shlex.split(command)
    assert words[0] == "mulebot"
    flag = "--listen" if words[1] == "up" else "--connect"
    needs_endpoint = words[1] in ("up", "record", "drive", "replay", "health")
    slow = ["--ready-timeout", str(UP_READY_S)] if words[1] == "up" else []
    return [sys.executable, "-m", "mulebot.cli", *words[1:], *([flag, endpoint] if needs_endpoint else []), *slow]


def _run(argv: list[str], cwd: Path, **kwargs: object) -> subprocess.CompletedProcess[str]:
    result = subprocess.run(
        argv, cwd=cwd, env=python_env(), capture_output=True, text=True, timeout=COMMAND_S, check=False, **kwargs
    )  # type: ignore[call-overload]
    assert result.returncode == 0, f"{argv}: {result.stderr[-2000:]}"
    return result  # type: ignore[no-any-return]


def test_every_command_is_accounted_for() -> None:
    """Each README command is run below, run by .ci/run (a `docker compose` one by its `make compose-test`, word
    for word), or checked by a named deploy test; and the two Python
    clients the README shows are the IK query (run after the stock client's) and the delivery (run before
    `mulebot deliver`, against `mulebot up`)."""
    ik, delivery = readme_python_blocks()
    assert "mulebot/ik/leg" in ik and "mission/deliver" in delivery
    ci_lines = [line.strip() for line in (REPO / ".ci" / "run").read_text().splitlines()]
    for command in readme_commands():
        if command in RUN_BY_CI:
            assert command in ci_lines, f".ci/run must run {command!r}"
        elif command.startswith("docker compose "):
            assert "make compose-test" in ci_lines, ".ci/run must run make compose-test"
            run = f"compose {command.removeprefix('docker compose ')} >"  # as the script calls it, output logged
            assert run in COMPOSE_TEST.read_text(), f"{COMPOSE_TEST.name} does not run {command!r}"
        elif (test := _static(command)) is not None:
            assert (REPO / test).is_file()
        else:
            assert command.startswith(("mulebot ", "zenoh ")), command


@pytest.mark.integration
@pytest.mark.sim
@pytest.mark.realtime
@pytest.mark.timeout(1800)  # a dozen commands, a walk and a delivery among them; only a failing run meets it
def test_readme_session(tmp_path: Path) -> None:
    """The README's plain-process commands, in order: up, record, drive (recorded), stock-client IK queries,
    the zenoh-python delivery against up, deliver (recorded), info, replay, plot, recover, urdf, walk,
    validate."""
    commands = [
        c for c in readme_commands() if c not in RUN_BY_CI and _static(c) is None and not c.startswith("docker ")
    ]
    session = _Session(cwd=tmp_path, endpoint=free_endpoint())  # tmp_path: the user's working directory
    try:
        for command in commands:
            words = shlex.split(command)
            step = _STEPS.get(words[0] if words[0] == "zenoh" else words[1])
            if step is None:
                pytest.fail(f"README command not run by this test: {command}")
            step(session, command)
    finally:
        session.close()


@dataclass
class _Session:
    """A user's README session: the working directory, the endpoint, and the processes left running."""

    cwd: Path
    endpoint: str
    up: subprocess.Popen[bytes] | None = None
    recorder: subprocess.Popen[bytes] | None = None

    def mulebot(self, command: str) -> str:
        """Run a README ``mulebot`` command against the session's endpoint; its stdout."""
        return _run(_mulebot(command, self.endpoint), self.cwd).stdout

    def start(self, command: str) -> subprocess.Popen[bytes]:
        """Start a long-running README ``mulebot`` command against the session's endpoint."""
        argv = _mulebot(command, self.endpoint)
        return subprocess.Popen(
            argv, cwd=self.cwd, env=python_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )

    def stop_recorder(self) -> None:
        """End the recording as the user's Ctrl-C does (SIGINT): the recorder finishes the file and exits 0."""
        if self.recorder is not None and self.recorder.poll() is None:
            self.recorder.send_signal(signal.SIGINT)
            assert self.recorder.wait(WAIT_S) == 0

    def close(self) -> None:
        """Stop what is still running."""
        for process in (self.recorder, self.up):
            if process is not None:
                stop_process(process)


def _up(session: _Session, command: str) -> None:
    session.up = session.start(command)
    _wait_health(session.endpoint, session.cwd)


def _zenoh(session: _Session, command: str) -> None:
    argv = shlex.split(command.replace(DEFAULT_ENDPOINT, session.endpoint))
    argv[0] = str(Path(sys.executable).parent / "zenoh")
    result = _run(argv, session.cwd)
    if "Received error" in result.stderr:  # the out-of-reach query: the reply the README shows
        payload = re.search(r"Received error \(b'(.*?)'\)", result.stderr)
        assert payload is not None, result.stderr
        reply, shown = json.loads(payload.group(1)), readme_error_reply()
        assert set(reply) == set(shown) and reply["message"] == shown["message"]
        for key in ("distance_m", "reach_min_m", "reach_max_m"):
            assert reply[key] == pytest.approx(shown[key], abs=1e-12), key
        return
    reply = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(reply["joints"]) == {"left_front_hip", "left_front_knee"}
    ik_client = readme_python_blocks()[0]  # the same query from zenoh-python, as the README shows it next
    printed = _run([sys.executable, "-c", ik_client.replace(DEFAULT_ENDPOINT, session.endpoint)], session.cwd).stdout
    assert "'left_front_hip'" in printed and "'left_front_knee'" in printed


def _record(session: _Session, command: str) -> None:
    """Start the recorder and leave it running (the README's second terminal), once it records."""
    session.recorder = session.start(command)
    _wait_recorded(session.endpoint, messages=300)


def _drive(session: _Session, command: str) -> None:
    """The robot walks forward under `mulebot drive` and is stopped at the end; the recorder records it."""
    summary = json.loads(session.mulebot(command))
    assert summary["command"]["gait"] == "trot" and summary["stopped_by"] == "time" and summary["stop_acknowledged"]
    start, end = summary["start_position_m"], summary["end_position_m"]
    assert end[0] - start[0] > 0.1 and summary["distance_m"] > 0.0, summary


def _info(session: _Session, command: str) -> None:
    session.stop_recorder()  # the user ends the recording before looking at it
    out = session.mulebot(command)
    assert "state/joints" in out
    if shlex.split(command)[2] == "delivery.mcap":
        assert "mission/stage" in out and "cmd/arms/goal" in out
    assert "log time:" in out


def _replay(session: _Session, command: str) -> None:
    assert session.up is not None
    stop_process(session.up)  # replay onto a bus without the sim, which would publish the same keys
    replay_endpoint = free_endpoint()
    with router_session(replay_endpoint):
        _run(_mulebot(command, replay_endpoint), session.cwd)


def _plot(session: _Session, command: str) -> None:
    session.mulebot(command)
    assert len(list((session.cwd / "plots").glob("*.png"))) >= 3


def _recover(session: _Session, command: str) -> None:
    data = (session.cwd / "session.mcap").read_bytes()
    (session.cwd / "broken.mcap").write_bytes(data[: len(data) * 2 // 3])
    session.mulebot(command)
    assert "state/joints" in session.mulebot("mulebot info fixed.mcap")


def _urdf(session: _Session, _command: str) -> None:
    _run(["sh", "-c", f"{shlex.quote(sys.executable)} -m mulebot.cli urdf > mulebot.urdf"], session.cwd)
    assert (session.cwd / "mulebot.urdf").read_text().startswith("<?xml")


def _walk(session: _Session, command: str) -> None:
    summary = json.loads(session.mulebot(command))
    assert summary["command"]["gait"] == "trot" and "mean_speed_m_s" in summary and not summary["fell"]


def _deliver(session: _Session, command: str) -> None:
    """First the README's zenoh-python delivery against `mulebot up` (it ends done), then `mulebot deliver` on a
    stack of its own, recorded."""
    client = readme_python_blocks()[1].replace(DEFAULT_ENDPOINT, session.endpoint)
    printed = _run([sys.executable, "-c", client], session.cwd).stdout
    assert "accepted=True" in printed and "set_down: ok" in printed and "done {" in printed, printed
    summary = json.loads(session.mulebot(command))
    assert summary["success"] and summary["transport"] == "stack" and (session.cwd / summary["recording"]).is_file()


def _validate(session: _Session, command: str) -> None:
    assert "Largest errors" in session.mulebot(command)


_STEPS: dict[str, Callable[[_Session, str], None]] = {
    "up": _up,
    "zenoh": _zenoh,
    "record": _record,
    "drive": _drive,
    "info": _info,
    "replay": _replay,
    "plot": _plot,
    "recover": _recover,
    "urdf": _urdf,
    "walk": _walk,
    "deliver": _deliver,
    "validate": _validate,
}
"""How the session runs each README command (by its subcommand, or ``zenoh`` for the stock client) and checks it."""


def _wait_health(endpoint: str, cwd: Path) -> None:
    """Bounded: until `mulebot health --service ...` passes for every default service of `mulebot up`."""
    argv = [*_mulebot("mulebot health", endpoint), "--timeout", "5"]
    for service in default_services():
        argv += ["--service", service]
    for _ in range(60):
        if subprocess.run(argv, cwd=cwd, env=python_env(), capture_output=True, timeout=WAIT_S).returncode == 0:
            return
        PAUSE.wait(1.0)
    pytest.fail("the services of `mulebot up` never all became live")


def _wait_recorded(endpoint: str, messages: int) -> None:
    """Bounded: until the recorder's status counts ``messages``."""
    with client_session(endpoint, wait_s=WAIT_S) as session:
        for _ in range(300):
            try:
                status = query_json(
                    session,
                    key_for(RECORDER_CONTROL, robot="mule1"),
                    RecorderControlRequest(op="status"),
                    reply_model=RecorderStatus,
                    timeout_s=2.0,
                )
            except ServiceError:  # the recorder's queryable is not routed yet
                status = None
            if isinstance(status, RecorderStatus) and status.messages >= messages:
                return
            PAUSE.wait(0.2)
    pytest.fail(f"the recorder did not reach {messages} messages")
