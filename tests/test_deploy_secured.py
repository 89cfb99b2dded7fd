"""The deployment's topologies as real processes on loopback: the committed plain routers meshed as two
hosts, and the secured robot router (TLS, user/password, access control) opened in this process with the
secrets that deploy/setup_secrets.py generates, the real IK and sim services logging in as themselves."""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import subprocess
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml
import zenoh

from mulebot.bus import open_session, query_json, router_config
from mulebot.errors import ConfigError
from mulebot.robot.names import LEGS
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.commands import FootTargets, JointCommand, VelocityCommand
from mulebot.schemas.kinematics import IkLegReply
from mulebot.schemas.registry import ALIVE, CMD_FEET, CMD_JOINTS, CMD_VELOCITY, SIM_CONTROL, STATE_JOINTS, key_for
from mulebot.schemas.sim import SimControlReply
from mulebot.schemas.state import JointState
from tests.zenoh_fixtures import Inbox, TokenWatch, free_endpoint, has_match, python_env, service_process

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parent.parent
HEALTHCHECK = ROOT / "deploy" / "healthcheck.py"
ZENOH_DIR = ROOT / "deploy" / "zenoh"
SECURED_DIR = ZENOH_DIR / "secured"
MOUNT = "/etc/mulebot/secrets/"
ROBOT = "mule1"
OPERATED = "optest"
"""A robot id no other test uses: publisher matching then means the very subscriber under test."""
WAIT_S = 20.0
BURST = 10
CROUCH_FOOT_Z_M = -0.13
TRACKING_RAD = 0.02
INTRUDERS = ("viewer", "gait", "fk", "sim", "arms", "client", "mission", "recorder", "replay", "viz")
"""Every user but ``ik`` (and the operator router, which is a router): none may command the legs."""


def _args(config: Path, connect: list[str]) -> argparse.Namespace:
    return argparse.Namespace(config=config, mode=None, connect=connect, listen=[])


def tls_endpoint() -> str:
    """A ``tls/127.0.0.1:<free port>`` endpoint."""
    return free_endpoint().replace("tcp/", "tls/", 1)


def mounted(conf: zenoh.Config, secrets_dir: Path) -> zenoh.Config:
    """``conf`` with every ``/etc/mulebot/secrets/`` path (TLS files, users) moved to ``secrets_dir``."""
    for key in ("transport/link/tls/" + name for name in json.loads(conf.get_json("transport/link/tls"))):
        value = json.loads(conf.get_json(key))
        if isinstance(value, str) and value.startswith(MOUNT):
            conf.insert_json5(key, json.dumps(str(secrets_dir / value.removeprefix(MOUNT))))
    users = json.loads(conf.get_json("transport/auth/usrpwd/dictionary_file"))
    if isinstance(users, str):
        conf.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(secrets_dir / "users.txt")))
    return conf


def matched_publisher(session: zenoh.Session, key: str) -> zenoh.Publisher:
    """A publisher of ``key`` with congestion control BLOCK (as the services publish cmd/ and state/ keys),
    returned once the network knows a subscriber matching it (at most WAIT_S)."""
    publisher = session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
    matched = threading.Event()
    listener = publisher.declare_matching_listener(lambda status: matched.set() if status.matching else None)
    if has_match(publisher):
        matched.set()
    try:
        assert matched.wait(WAIT_S), "no matching subscriber routed"
    finally:
        listener.undeclare()  # type: ignore[no-untyped-call]
    return publisher


def put_until(publisher: zenoh.Publisher, payload: str, arrived: threading.Event) -> bool:
    """Put ``payload`` every 0.1 s until ``arrived`` is set (at most WAIT_S): across two routers a
    subscription can be matched a moment before both routers route it."""
    for _ in range(int(WAIT_S * 10)):
        publisher.put(payload)
        if arrived.wait(0.1):
            return True
    return False


@dataclass(frozen=True)
class Secured:
    """The generated secrets and the endpoint of the secured robot router using them."""

    secrets: Path
    endpoint: str

    def config(self, user: str) -> Path:
        """The generated Zenoh config of ``user``."""
        return self.secrets / "zenoh" / f"{user}.json5"

    def session(self, user: str, endpoint: str | None = None) -> zenoh.Session:
        """A session logged in as ``user`` with its generated config, as a service opens it."""
        return open_session(_args(self.config(user), [endpoint] if endpoint else []))


@pytest.fixture(scope="module")
def secured(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Secured]:
    """deploy/setup_secrets.py run as documented (clients pointed at a loopback TLS port), and the
    committed secured router listening there with those secrets."""
    out, endpoint = tmp_path_factory.mktemp("secrets"), tls_endpoint()
    command = [sys.executable, "deploy/setup_secrets.py", "--out", str(out), "--mount-dir", str(out)]
    command += ["--hosts", "127.0.0.1,localhost", "--connect", endpoint]
    subprocess.run(command, cwd=ROOT, env=python_env(), check=True, capture_output=True, timeout=60)
    with zenoh.open(mounted(router_config([endpoint], SECURED_DIR / "router.json5"), out)):
        yield Secured(out, endpoint)


@pytest.fixture(scope="module")
def viewer(secured: Secured) -> Iterator[zenoh.Session]:
    """A session of the read-only user."""
    with secured.session("viewer") as session:
        yield session


@pytest.fixture(scope="module")
def tokens(viewer: zenoh.Session) -> Iterator[TokenWatch]:
    """Every liveliness token, as the viewer sees it."""
    watch = TokenWatch(viewer)
    yield watch
    watch.close()


@pytest.fixture(scope="module")
def sim_side(secured: Secured) -> Iterator[tuple[zenoh.Session, Inbox[JointCommand]]]:
    """A session of the ``sim`` user collecting cmd/joints/legs (a second sim session beside the sim's own)."""
    with secured.session("sim") as session:
        inbox = Inbox(session, key_for(CMD_JOINTS["legs"], robot=ROBOT), JointCommand)
        yield session, inbox
        inbox.close()


def _legs(source: str, stamp_ns: int) -> str:
    """A leg command from ``source``, as JSON."""
    return JointCommand(
        stamp_ns=stamp_ns, group="legs", position_rad={"left_front_knee": 0.5}, source=source
    ).model_dump_json()


def _barrier(session: zenoh.Session, sim_session: zenoh.Session) -> None:
    """A round trip from ``session`` through the router to a queryable of ``sim_session`` (a ``sim`` user):
    the links are FIFO, so whatever ``session`` sent before has been routed, or dropped, when it returns."""
    key = key_for(ALIVE, robot=ROBOT, service="sim")
    queryable = sim_session.declare_queryable(key, lambda query: query.reply(key, "{}"))
    try:
        for _ in range(int(WAIT_S * 10)):
            if any(reply.ok is not None for reply in session.get(key, timeout=0.1)):
                return
        raise AssertionError("no barrier reply")
    finally:
        queryable.undeclare()  # type: ignore[no-untyped-call]


def test_setup_keeps_existing_secrets(secured: Secured) -> None:
    """A second run without --force exits 1 and leaves the passwords alone."""
    before = (secured.secrets / "users.txt").read_text()
    command = [sys.executable, "deploy/setup_secrets.py", "--out", str(secured.secrets)]
    done = subprocess.run(command, cwd=ROOT, env=python_env(), capture_output=True, timeout=60)
    assert done.returncode == 1 and b"--force" in done.stderr
    assert (secured.secrets / "users.txt").read_text() == before


def test_setup_writes_secrets_for_their_readers(secured: Secured) -> None:
    """Private keys and the password dictionary are the owner's only (zenohd runs as root); the services'
    configs and the certificates are readable by the containers' own user; every user has a config."""
    modes = {p.relative_to(secured.secrets).as_posix(): p.stat().st_mode & 0o777 for p in secured.secrets.rglob("*")}
    private = {"tls/ca.key", "tls/router.key", "users.txt", "zenoh/operator-router.json5"}
    assert {name for name, mode in modes.items() if mode == 0o600} == private
    users = [line.split(":", 1)[0] for line in (secured.secrets / "users.txt").read_text().splitlines()]
    assert {f"zenoh/{user}.json5" for user in users} <= set(modes)
    assert all(mode in (0o600, 0o644, 0o755) for mode in modes.values())


@pytest.mark.parametrize("case", ["no credentials", "wrong password", "unknown user", "plain tcp", "unknown CA"])
def test_unauthenticated_sessions_are_refused(secured: Secured, case: str, tmp_path: Path) -> None:
    """Without a known user and its password, over TLS with the mulebot CA, opening a session fails at once."""
    conf = zenoh.Config.from_file(str(secured.config("viewer")))
    endpoint = secured.endpoint.replace("tls/", "tcp/") if case == "plain tcp" else secured.endpoint
    if case == "no credentials":
        conf = mounted(zenoh.Config.from_file(str(SECURED_DIR / "service.json5")), secured.secrets)
    elif case in ("wrong password", "unknown user"):
        field, value = ("password", "not-the-password") if case == "wrong password" else ("user", "intruder")
        conf.insert_json5(f"transport/auth/usrpwd/{field}", json.dumps(value))
    elif case == "unknown CA":
        conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(None))
    path = tmp_path / "client.json5"
    path.write_text(str(conf))
    with pytest.raises(ConfigError, match="cannot open a zenoh session"):
        open_session(_args(path, [endpoint]))


@pytest.mark.parametrize("user", INTRUDERS)
def test_only_ik_commands_the_legs(
    secured: Secured, sim_side: tuple[zenoh.Session, Inbox[JointCommand]], user: str
) -> None:
    """An authenticated non-controller's leg commands are routed nowhere; ik's, sent right after, arrive."""
    sim_session, inbox = sim_side
    key = key_for(CMD_JOINTS["legs"], robot=ROBOT)
    with secured.session(user) as intruder, secured.session("ik") as ik:
        publisher = matched_publisher(intruder, key)
        for k in range(BURST):
            publisher.put(_legs(user, k))
        _barrier(intruder, sim_session)
        ik.put(key, _legs(f"ik after {user}", 0))
        items = inbox.wait(lambda items: any(i.source == f"ik after {user}" for i in items))
    assert [i for i in items if i.source == user] == []


def test_ik_commands_all_arrive(secured: Secured, sim_side: tuple[zenoh.Session, Inbox[JointCommand]]) -> None:
    """Every leg command of the ik user reaches the sim side."""
    _, inbox = sim_side
    with secured.session("ik") as ik:
        publisher = matched_publisher(ik, key_for(CMD_JOINTS["legs"], robot=ROBOT))
        for k in range(BURST):
            publisher.put(_legs("ik burst", k))
        items = inbox.wait(lambda items: sum(i.source == "ik burst" for i in items) == BURST)
    assert [i.stamp_ns for i in items if i.source == "ik burst"] == list(range(BURST))


@pytest.fixture(scope="module")
def chain(secured: Secured, tokens: TokenWatch) -> Iterator[None]:
    """The real IK and sim services (lock-step sim) as child processes, each with its generated config."""
    sim_extra = ["--config", str(secured.config("sim")), "--sim-mode", "lockstep", "--log-level", "warning"]
    ik_extra = ["--config", str(secured.config("ik")), "--log-level", "warning"]
    with (
        service_process("sim", secured.endpoint, tokens, sim_extra, robot=ROBOT),
        service_process("ik", secured.endpoint, tokens, ik_extra, robot=ROBOT),
    ):
        yield


def test_foot_targets_reach_the_sim_joints(
    chain: None, secured: Secured, viewer: zenoh.Session, sim_side: tuple[zenoh.Session, Inbox[JointCommand]]
) -> None:
    """gait's foot targets -> ik -> the sim's legs: after 0.2 s of sim time every leg joint is within
    0.02 rad of ik's command. The same targets sent first by the viewer are dropped before ik."""
    commands = Inbox(viewer, key_for(CMD_JOINTS["legs"], robot=ROBOT), JointCommand)
    joints = Inbox(viewer, key_for(STATE_JOINTS, robot=ROBOT), JointState)
    feet = {leg: (*DEFAULT_SPEC.hip_in_base_m(leg)[:2], CROUCH_FOOT_Z_M) for leg in LEGS}
    with secured.session("gait") as gait, secured.session("client") as operator:
        sim_control = key_for(SIM_CONTROL, robot=ROBOT)
        assert query_json(operator, sim_control, {"op": "reset"}, reply_model=SimControlReply).ok
        # one tick on: the sim drops a leg command stamped after its time (one from before the reset)
        assert query_json(operator, sim_control, {"op": "step", "steps": 4}, reply_model=SimControlReply).ok
        for session, stamp_ns in ((viewer, 1), (gait, 2)):
            publisher = matched_publisher(session, key_for(CMD_FEET, robot=ROBOT))
            publisher.put(FootTargets(stamp_ns=stamp_ns, feet_in_base_m=feet).model_dump_json())
            _barrier(session, sim_side[0])
        command = commands.wait(bool)[0]
        assert command.stamp_ns == 2 and command.source == "ik"
        assert query_json(operator, sim_control, {"op": "step", "steps": 200}, reply_model=SimControlReply).ok
        state = joints.wait(lambda items: bool(items) and items[-1].stamp_ns == 204_000_000)[-1]
    commands.close()
    joints.close()
    assert len(command.position_rad) == 2 * len(LEGS)
    assert all(abs(state.position_rad[n] - v) < TRACKING_RAD for n, v in command.position_rad.items())
    assert len(commands.items) == 1


def test_documented_rest_body_is_answered_by_ik(chain: None, viewer: zenoh.Session) -> None:
    """The body and key of the curl command in docs/deploy.md, sent as that query by the viewer, get hip and knee."""
    curl = next(line for line in (ROOT / "docs" / "deploy.md").read_text().splitlines() if line.startswith("curl"))
    words = shlex.split(curl)
    body, url = words[words.index("-d") + 1], words[-1]
    key = re.sub(r"^http://localhost:8000/|\?.*$", "", url)
    reply = query_json(viewer, key, json.loads(body))
    assert isinstance(reply, IkLegReply) and set(reply.joints) == {"left_front_hip", "left_front_knee"}


@pytest.mark.parametrize("service", ["ik", "sim"])
def test_compose_health_checks_pass_through_the_policy(
    chain: None, secured: Secured, service: str, tmp_path: Path
) -> None:
    """docker-compose.yml's health check of a service, with its secured config, finds its running token;
    another service's check, with the same credentials, finds nothing of a service that is not running.
    ``mulebot-healthcheck`` is this checkout's deploy/healthcheck.py (the image installs it under that name)."""
    compose = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
    check = [
        a.replace("${MULEBOT_ROBOT:-mule1}", ROBOT) for a in compose["services"][service]["healthcheck"]["test"][1:]
    ]
    assert check[0] == "mulebot-healthcheck" and check[-1] == key_for(ALIVE, robot=ROBOT, service=service)
    cli = tmp_path / "mulebot-healthcheck"
    cli.write_text(f'#!/bin/sh\nexec {shlex.quote(sys.executable)} {shlex.quote(str(HEALTHCHECK))} "$@"\n')
    cli.chmod(0o755)
    env = {**python_env(), "ZENOH_CONFIG": str(secured.config(service))}
    env["PATH"] = os.pathsep.join((str(tmp_path), env["PATH"]))
    done = subprocess.run(check, env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done
    absent = [*check[:-1], key_for(ALIVE, robot=ROBOT, service="arms")]
    assert subprocess.run(absent, env=env, capture_output=True, timeout=60).returncode == 1


def test_operator_router_carries_operator_commands_only(
    secured: Secured, sim_side: tuple[zenoh.Session, Inbox[JointCommand]]
) -> None:
    """Meshed through its generated config, the operator router delivers robot state to the operator side
    and an operator's velocity command to the robot side, but not a leg command sent by ``ik`` on its side."""
    sim_session, legs = sim_side
    operator_endpoint = tls_endpoint()
    conf = mounted(zenoh.Config.from_file(str(secured.config("operator-router"))), secured.secrets)
    conf.insert_json5("listen/endpoints", json.dumps([operator_endpoint]))
    conf.insert_json5("connect/endpoints", json.dumps([secured.endpoint]))
    velocity, state = threading.Event(), threading.Event()
    velocity_key, state_key = key_for(CMD_VELOCITY, robot=OPERATED), key_for(STATE_JOINTS, robot=OPERATED)
    with (
        zenoh.open(conf),
        secured.session("client", operator_endpoint) as operator,
        secured.session("ik", operator_endpoint) as remote_ik,
        secured.session("recorder", operator_endpoint) as recorder,
    ):
        velocity_subscriber = sim_session.declare_subscriber(velocity_key, lambda _sample: velocity.set())
        state_subscriber = recorder.declare_subscriber(state_key, lambda _sample: state.set())
        joints = JointState(stamp_ns=0, position_rad={"left_front_knee": 0.0}).model_dump_json()
        assert put_until(matched_publisher(sim_session, state_key), joints, state)
        forward = VelocityCommand(stamp_ns=0, vx_m_s=0.1, yaw_rate_rad_s=0.0).model_dump_json()
        assert put_until(matched_publisher(operator, velocity_key), forward, velocity)
        # The sim side's legs subscription reached the operator router before the velocity one just
        # delivered (one FIFO link), so the operator router routes this put; the robot router drops it.
        legs_publisher = matched_publisher(remote_ik, key_for(CMD_JOINTS["legs"], robot=ROBOT))
        legs_publisher.put(_legs("ik via operator router", 0))
        _barrier(remote_ik, sim_session)
        velocity_subscriber.undeclare()  # type: ignore[no-untyped-call]
        state_subscriber.undeclare()  # type: ignore[no-untyped-call]
    assert not any(i.source == "ik via operator router" for i in legs.items)


def test_plain_routers_mesh_across_two_hosts() -> None:
    """router.json5 and operator-router.json5 open as routers, the operator's connecting to the robot's (as
    ``mulebot up --connect`` and zenohd's ``--connect`` give it) before that one listens: it retries, they mesh,
    and a robot-side state publication reaches an operator-side subscriber, both clients using service.json5
    as the services do."""
    robot_endpoint, operator_endpoint = free_endpoint(), free_endpoint()
    operator_conf = router_config([operator_endpoint], ZENOH_DIR / "operator-router.json5", connect=[robot_endpoint])
    key = key_for(STATE_JOINTS, robot=ROBOT)
    received = threading.Event()
    with (
        zenoh.open(operator_conf),
        zenoh.open(router_config([robot_endpoint], ZENOH_DIR / "router.json5")),
        open_session(_args(ZENOH_DIR / "service.json5", [robot_endpoint])) as robot_side,
        open_session(_args(ZENOH_DIR / "service.json5", [operator_endpoint])) as operator_side,
    ):
        subscriber = operator_side.declare_subscriber(key, lambda _sample: received.set())
        joints = JointState(stamp_ns=0, position_rad={"left_front_knee": 0.0}).model_dump_json()
        assert put_until(matched_publisher(robot_side, key), joints, received)
        subscriber.undeclare()  # type: ignore[no-untyped-call]


def test_token_of_a_service_is_its_own(
    secured: Secured, tokens: TokenWatch, sim_side: tuple[zenoh.Session, Inbox[JointCommand]]
) -> None:
    """A user cannot claim another service's liveliness token: the viewer's ``alive/gait`` is not in the
    router's table once the viewer's declarations are through; gait's own is."""
    key = key_for(ALIVE, robot=ROBOT, service="gait")
    with secured.session("viewer") as viewer_session, secured.session("gait") as gait:
        forged = viewer_session.liveliness().declare_token(key)
        _barrier(viewer_session, sim_side[0])
        assert [r for r in gait.liveliness().get(key, timeout=WAIT_S) if r.ok is not None] == []
        forged.undeclare()  # type: ignore[no-untyped-call]
        real = gait.liveliness().declare_token(key)
        tokens.wait(key, WAIT_S)
        real.undeclare()  # type: ignore[no-untyped-call]
