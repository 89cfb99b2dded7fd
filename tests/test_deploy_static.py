"""The deployment files against the code: compose commands against the entry points, the image against the
installed packages, every Zenoh config against zenoh itself, and the access-control policy against the
key-expression registry. Nothing runs here; tests/test_deploy_secured.py runs the topologies."""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import importlib.util
import json
import re
import shutil
import subprocess
from collections.abc import Iterable
from pathlib import Path, PurePosixPath
from typing import Any

import pytest
import yaml
import zenoh

import mulebot
from mulebot.cli import COMMANDS
from mulebot.schemas.catalog import SERVICE_BY_NAME
from mulebot.schemas.health import SERVICES
from mulebot.schemas.registry import (
    ALIVE,
    MISSION_CANCEL,
    MISSION_DELIVER,
    RECORDER_CONTROL,
    SIM_CONTROL,
    STATE_JOINTS,
    all_specs,
    key_for,
    match_key,
)
from mulebot.services.recorder.node import DEFAULT_DIR
from mulebot.services.supervisor import probe
from mulebot.services.supervisor.catalog import ServiceEntry, runnable

ROOT = Path(__file__).resolve().parent.parent
COMPOSE = ROOT / "docker-compose.yml"
SECURED_COMPOSE = ROOT / "deploy" / "compose.secured.yml"
OPERATOR_COMPOSE = ROOT / "deploy" / "compose.operator.yml"
ZENOH_DIR = ROOT / "deploy" / "zenoh"
SECURED_ROUTER = ZENOH_DIR / "secured" / "router.json5"
DOCKERFILE = ROOT / "Dockerfile"
DEPLOY_DOC = ROOT / "docs" / "deploy.md"
HEALTHCHECK = ROOT / "deploy" / "healthcheck.py"
ENV = {"ROBOT_HOST": "robot.test"}
"""Values for the variables that the compose files require (``${VAR:?message}``)."""
EXTRA_USERS = {"viewer", "operator-router"}
OPERATOR_SITE = {"recorder", "client", "mission", "viewer"}
"""The parties on the operator host: what they may send, the ``operator-router`` user may send."""
CONTROL_QUERIES = {SIM_CONTROL, RECORDER_CONTROL, MISSION_DELIVER, MISSION_CANCEL}
"""Queries that change something: only their registered callers may ask. Every other query is open to all."""
ROBOT = "mule1"
LIVE_TOOLS = {"live": "foxglove", "console": "http"}
"""The live tools in docker-compose.yml and the kind of server their health check probes."""

_VAR = re.compile(r"\$\{(\w+)(?::([-?])([^}]*))?\}")


def _interpolate(value: Any) -> Any:
    """Compose's variable interpolation, recursively: ``${X:-default}``, ``${X:?message}``, ``$$``."""
    if isinstance(value, dict):
        return {k: _interpolate(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_interpolate(v) for v in value]
    if not isinstance(value, str):
        return value

    def one(match: re.Match[str]) -> str:
        name, op, arg = match.groups()
        if name in ENV:
            return ENV[name]
        assert op == "-", f"${{{name}}} has no default and no test value"
        return arg

    return _VAR.sub(one, value).replace("$$", "$")


def _compose(path: Path) -> dict[str, Any]:
    loaded: dict[str, Any] = _interpolate(yaml.safe_load(path.read_text()))
    return loaded


def _mulebot_services(compose: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {n: s for n, s in compose["services"].items() if str(s.get("image", "")).startswith("mulebot:")}


def _host_path(service: dict[str, Any], container_path: str, compose_file: Path) -> Path:
    """The host file behind ``container_path`` through the service's bind mounts."""
    for volume in service.get("volumes", []):
        source, target = volume.split(":")[:2]
        if source.startswith(".") and PurePosixPath(container_path).is_relative_to(target):
            host: Path = (compose_file.parent / source / PurePosixPath(container_path).relative_to(target)).resolve()
            return host
    raise AssertionError(f"{container_path} is not under any bind mount of {service.get('image')}")


def _dockerfile() -> list[tuple[str, str]]:
    """The Dockerfile's instructions as (instruction, arguments), continuation lines joined."""
    lines = DOCKERFILE.read_text().replace("\\\n", " ").splitlines()
    steps = [line.split(None, 1) for line in lines if line.strip() and not line.startswith("#")]
    return [(op, arg) for op, arg in steps]


def _acl() -> dict[str, Any]:
    acl: dict[str, Any] = json.loads(zenoh.Config.from_file(str(SECURED_ROUTER)).get_json("access_control"))
    return acl


def _users() -> set[str]:
    return {name for subject in _acl()["subjects"] for name in subject["usernames"]}


def _allowed(acl: dict[str, Any], user: str, message: str, key: str, flow: str = "ingress") -> bool:
    """Whether ``acl`` lets ``user`` send (ingress) or receive (egress) ``message`` on the concrete ``key``."""
    subjects = {s["id"] for s in acl["subjects"] if user in s["usernames"]}
    rules = {r["id"]: r for r in acl["rules"]}
    for policy in acl["policies"]:
        if not subjects & set(policy["subjects"]):
            continue
        for rule in (rules[r] for r in policy["rules"]):
            applies = message in rule["messages"] and flow in (rule.get("flows") or ["ingress", "egress"])
            if applies and any(zenoh.KeyExpr(k).includes(zenoh.KeyExpr(key)) for k in rule["key_exprs"]):
                return True
    return bool(acl["default_permission"] == "allow")


def _who(message: str, key: str) -> set[str]:
    acl = _acl()
    return {user for user in _users() if _allowed(acl, user, message, key)}


def _concrete(pattern: str, service: str = "ik") -> str:
    return key_for(pattern, robot=ROBOT, **({"service": service} if "<service>" in pattern else {}))


def _with_operator_router(parties: Iterable[str]) -> set[str]:
    named = set(parties)
    return named | ({"operator-router"} if named & OPERATOR_SITE else set())


def test_router_image_is_the_installed_zenoh() -> None:
    """Both compose files pin eclipse/zenoh to the eclipse-zenoh version installed here (1.10.x)."""
    version = importlib.metadata.version("eclipse-zenoh")
    assert version.startswith("1.10.")
    for path in (COMPOSE, OPERATOR_COMPOSE):
        assert _compose(path)["services"]["router"]["image"] == f"eclipse/zenoh:{version}"


def test_mulebot_image_is_the_package_version() -> None:
    """Every mulebot service runs the image tagged with the package version, built from the repository."""
    for path in (COMPOSE, OPERATOR_COMPOSE):
        for name, service in _mulebot_services(_compose(path)).items():
            assert service["image"] == f"mulebot:{mulebot.__version__}", name
            assert (path.parent / service["build"] / "Dockerfile").resolve() == DOCKERFILE


def _parsed_command(name: str, command: list[str]) -> argparse.Namespace:
    """A service's command parsed by its own configure(): ``python -m <service module>`` (a runnable module with
    a node), or ``mulebot <command>`` for the live tools (the CLI's command table)."""
    if command[0] == "mulebot":
        assert name in LIVE_TOOLS, f"{name}: only the live tools run as mulebot commands"
        _, subcommand, *args = command
        module = importlib.import_module(COMMANDS[subcommand][0])
    else:
        python, flag, module_name, *args = command
        assert (python, flag) == ("python", "-m"), name
        assert runnable(ServiceEntry(name, module_name)), f"{name}: {module_name} has no __main__.py"
        module = importlib.import_module(f"{module_name}.node")
    parser = argparse.ArgumentParser(prog=command[0], exit_on_error=False)
    module.configure(parser)
    return parser.parse_args(args)


@pytest.mark.parametrize("path", [COMPOSE, OPERATOR_COMPOSE], ids=lambda p: p.name)
def test_commands_are_real_entry_points(path: Path) -> None:
    """Each command is ``python -m <module>`` of a runnable module (or, for a live tool, a ``mulebot``
    command) whose configure() accepts its flags."""
    for name, service in _mulebot_services(_compose(path)).items():
        parsed = _parsed_command(name, service["command"])
        assert key_for(STATE_JOINTS, robot=parsed.robot), name


def _healthcheck_parser() -> argparse.ArgumentParser:
    """deploy/healthcheck.py's own parser (the script is not a module of the package)."""
    spec = importlib.util.spec_from_file_location("healthcheck", HEALTHCHECK)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    parser: argparse.ArgumentParser = module.parser()
    return parser


@pytest.mark.parametrize("path", [COMPOSE, OPERATOR_COMPOSE], ids=lambda p: p.name)
def test_health_checks_ask_for_their_own_service(path: Path) -> None:
    """Each health check runs the image's ``mulebot-healthcheck`` (deploy/healthcheck.py) with valid flags, on
    the service's own config, for its own service's liveliness token."""
    compose = _compose(path)
    parser = _healthcheck_parser()
    assert ("COPY", f"{HEALTHCHECK.relative_to(ROOT)} /usr/local/bin/mulebot-healthcheck") in _dockerfile()
    for name, service in _mulebot_services(compose).items():
        if name == "replay":  # a finite job: it has no health, only an exit code
            assert "healthcheck" not in service and service["restart"] == "no"
            continue
        if name in LIVE_TOOLS:  # no liveliness token: test_live_tools_listen_where_published
            continue
        kind, program, *args = service["healthcheck"]["test"]
        assert (kind, program) == ("CMD", "mulebot-healthcheck")
        parsed = parser.parse_args(args)
        assert parsed.alive == key_for(ALIVE, robot=ROBOT, service=name) and name in SERVICES
        assert parsed.config is None and parsed.endpoint is None, f"{name}: the check must use ZENOH_CONFIG"
        assert service["restart"] == "unless-stopped"
        assert service["depends_on"] == {"router": {"condition": "service_healthy"}}
    assert "healthcheck" in compose["services"]["router"]


@pytest.mark.parametrize("path", [COMPOSE, OPERATOR_COMPOSE], ids=lambda p: p.name)
def test_each_container_has_its_services_cpu_priority(path: Path) -> None:
    """A container's ``cpu_shares`` is the kernel's weight of its service's niceness (the catalog's), so that
    the control loop's priority over the observers holds across containers, where each container is its own
    scheduling group and niceness orders only the processes inside it. The live tools watch: observers."""
    for name, service in _mulebot_services(_compose(path)).items():
        info = SERVICE_BY_NAME.get(name, SERVICE_BY_NAME["viz"] if name in LIVE_TOOLS else None)
        assert info is not None, f"{name} is neither a catalog service nor a live tool"
        assert service["cpu_shares"] == info.cpu_shares, name
    assert _compose(COMPOSE)["services"]["sim"]["cpu_shares"] > _compose(COMPOSE)["services"]["viz"]["cpu_shares"]


@pytest.mark.parametrize("path", [COMPOSE, SECURED_COMPOSE, OPERATOR_COMPOSE], ids=lambda p: p.name)
def test_router_config_files_exist_and_are_routers(path: Path) -> None:
    """The router's --config names a mounted file of this repository that zenoh reads as a router config."""
    router = _compose(path)["services"]["router"]
    if path == SECURED_COMPOSE:
        router = {**router, "volumes": router["volumes"] + _compose(COMPOSE)["services"]["router"]["volumes"]}
    command = router["command"]
    config = _host_path(router, command[command.index("--config") + 1], COMPOSE if path == SECURED_COMPOSE else path)
    assert json.loads(zenoh.Config.from_file(str(config)).get_json("mode")) == "router"
    if path == SECURED_COMPOSE:
        assert command[command.index("--rest-http-port") + 1].startswith("127.0.0.1:"), "REST must stay inside"


def test_live_tools_listen_where_published() -> None:
    """The live tools (profile live) listen on every address of their container, on the port compose publishes
    on MULEBOT_BIND, and their health check probes that port as their own kind of server, for their robot."""
    services = _compose(COMPOSE)["services"]
    probe_parser = probe.parser()
    for name, kind in LIVE_TOOLS.items():
        service = services[name]
        parsed = _parsed_command(name, service["command"])
        assert parsed.host == "0.0.0.0" and parsed.robot == ROBOT, name
        assert service["ports"] == [f"127.0.0.1:{parsed.port}:{parsed.port}/tcp"], name
        assert service["profiles"] == ["live"] and service["restart"] == "unless-stopped", name
        assert service["depends_on"] == {"router": {"condition": "service_healthy"}}, name
        test_kind, python, flag, module, *args = service["healthcheck"]["test"]
        assert (test_kind, python, flag, module) == ("CMD", "python", "-m", probe.__name__), name
        checked = probe_parser.parse_args(args)
        scheme = "ws" if kind == "foxglove" else "http"
        assert checked.kind == kind and checked.url.rstrip("/") == f"{scheme}://127.0.0.1:{parsed.port}", name
        assert getattr(checked, "robot", ROBOT) == ROBOT, name


def test_services_reach_the_router_service() -> None:
    """The image's ZENOH_CONFIG is deploy/zenoh/service.json5: a client of tcp/router:7447, which the router
    service listens on and publishes."""
    steps = _dockerfile()
    env = " ".join(arg for op, arg in steps if op == "ENV")
    config_path = re.search(r"ZENOH_CONFIG=(\S+)", env)
    assert config_path is not None
    assert ("COPY", "deploy/zenoh /etc/mulebot/zenoh") in steps
    service_file = ZENOH_DIR / PurePosixPath(config_path[1]).relative_to("/etc/mulebot/zenoh")
    service_conf = zenoh.Config.from_file(str(service_file))
    assert json.loads(service_conf.get_json("mode")) == "client"
    assert json.loads(service_conf.get_json("connect/endpoints")) == ["tcp/router:7447"]
    router_conf = zenoh.Config.from_file(str(ZENOH_DIR / "router.json5"))
    assert json.loads(router_conf.get_json("listen/endpoints")) == ["tcp/[::]:7447"]
    for path in (COMPOSE, OPERATOR_COMPOSE):
        ports = _compose(path)["services"]["router"]["ports"]
        assert "127.0.0.1:7447:7447/tcp" in ports and "127.0.0.1:8000:8000/tcp" in ports


def test_profiles_and_volumes_are_consistent() -> None:
    """Recorder and replay sit in their profiles; the recordings volume is declared and is where the
    recorder writes by default (the image's working directory + recordings/)."""
    compose = _compose(COMPOSE)
    services = compose["services"]
    assert services["recorder"]["profiles"] == ["record"] and services["replay"]["profiles"] == ["replay"]
    workdir = [arg for op, arg in _dockerfile() if op == "WORKDIR"][-1]
    for path in (COMPOSE, OPERATOR_COMPOSE):
        loaded = _compose(path)
        for service in loaded["services"].values():
            for volume in service.get("volumes", []):
                source = volume.split(":")[0]
                assert source.startswith(".") or source in loaded["volumes"], volume
        assert f"recordings:{workdir}/{DEFAULT_DIR}" in loaded["services"]["recorder"]["volumes"]
    for profile in ("record", "replay", "live"):
        assert f"--profile {profile}" in DEPLOY_DOC.read_text()


def test_dockerfile_builds_the_package_as_a_non_root_user() -> None:
    """Slim Python 3.11 base by default (BASE_IMAGE), ``pip install`` of the project into a venv (offline from
    deploy/ci/wheelhouse with PIP_NO_INDEX=1), every package copied, a non-root user."""
    steps = _dockerfile()
    assert steps[0] == ("ARG", "BASE_IMAGE=python:3.11-slim")
    assert [arg for op, arg in steps if op == "FROM"] == ["${BASE_IMAGE} AS build", "${BASE_IMAGE}"]
    assert ("ARG", "PIP_NO_INDEX=0") in steps and ("COPY", "deploy/ci/wheelhouse /wheelhouse") in steps
    assert (ROOT / "deploy" / "ci" / "wheelhouse" / ".gitignore").is_file()
    assert any(op == "RUN" and "pip install --find-links /wheelhouse ." in arg for op, arg in steps)
    assert any(op == "COPY" and arg == "--from=build /opt/mulebot /opt/mulebot" for op, arg in steps)
    assert any(op == "ENV" and "PATH=/opt/mulebot/bin:" in arg for op, arg in steps)
    users = [arg for op, arg in steps if op == "USER"]
    assert users and users[-1] not in ("root", "0")
    copied = {arg.split()[0] for op, arg in steps if op == "COPY"}
    for package in ("mulebot", "robot", "schemas", "services", "sim"):
        assert package in copied and (ROOT / package / "__init__.py").is_file()


def test_secrets_stay_out_of_git_and_the_image() -> None:
    """deploy/secrets is git-ignored and docker-ignored."""
    assert "deploy/secrets/" in (ROOT / ".gitignore").read_text().splitlines()
    assert "deploy/secrets" in (ROOT / ".dockerignore").read_text().splitlines()


def test_every_zenoh_config_loads() -> None:
    """zenoh itself parses every committed Zenoh config file, and each turns QoS off as the default configs do."""
    files = sorted(ZENOH_DIR.rglob("*.json5"))
    assert len(files) >= 6
    for path in files:
        conf = zenoh.Config.from_file(str(path))
        assert json.loads(conf.get_json("mode")) in ("client", "router"), path
        assert json.loads(conf.get_json("transport/unicast/qos/enabled")) is False, f"{path}: QoS off (services.md)"


def test_secured_override_logs_each_service_in_as_itself() -> None:
    """In compose.secured.yml each mulebot service uses its own user's generated config."""
    base = _mulebot_services(_compose(COMPOSE))
    secured = _compose(SECURED_COMPOSE)["services"]
    assert set(secured) == set(base) | {"router"}
    for name in base:
        user = "client" if name in LIVE_TOOLS else name  # the live tools are operator tools
        assert secured[name]["environment"] == {"ZENOH_CONFIG": f"/etc/mulebot/secrets/zenoh/{user}.json5"}
        assert secured[name]["volumes"] == ["./deploy/secrets:/etc/mulebot/secrets:ro"]
        assert user in _users()


def test_acl_denies_by_default_and_only_allows() -> None:
    """Default deny and allow rules only, so that no rule can take a right away from another user."""
    acl = _acl()
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    assert {rule["permission"] for rule in acl["rules"]} == {"allow"}
    assert _users() == set(SERVICES) | EXTRA_USERS


def test_acl_key_expressions_are_registered() -> None:
    """Every key expression of the policy covers at least one registered key pattern."""
    patterns = [zenoh.KeyExpr(re.sub(r"<[a-z]+>", "*", spec.pattern)) for spec in all_specs()]
    for rule in _acl()["rules"]:
        for key_expr in rule["key_exprs"]:
            assert any(zenoh.KeyExpr(key_expr).intersects(p) for p in patterns), (rule["id"], key_expr)


def test_acl_publishers_are_the_registered_ones() -> None:
    """Only a key's registered publishers may put on it (the operator router for the operator host's)."""
    for spec in (s for s in all_specs() if s.kind == "pub"):
        key = _concrete(spec.pattern)
        assert _who("put", key) == _with_operator_router(set(spec.publishers)), spec.pattern


def test_acl_servers_and_callers_are_the_registered_ones() -> None:
    """Only a query's registered server may serve it; control queries are asked by their callers only,
    every other query by every user."""
    for spec in (s for s in all_specs() if s.kind == "query"):
        key = _concrete(spec.pattern)
        assert _who("declare_queryable", key) == _with_operator_router(set(spec.publishers)), spec.pattern
        assert _who("reply", key) == _who("declare_queryable", key)
        callers = _with_operator_router(set(spec.subscribers)) if spec.pattern in CONTROL_QUERIES else _users()
        assert _who("query", key) == callers, spec.pattern


def test_acl_liveliness_tokens_are_each_services_own() -> None:
    """A service may declare only its own liveliness token and health queryable; every user may ask."""
    spec = next(s for s in all_specs() if s.kind == "liveliness")
    for service in SERVICES:
        key = _concrete(spec.pattern, service)
        owners = {service} if service in spec.publishers else set()
        assert _who("liveliness_token", key) == _with_operator_router(owners), service
        assert _who("declare_queryable", key) == _who("liveliness_token", key)
        assert _who("query", key) == _users() == _who("liveliness_query", key)


def test_acl_everyone_reads_everything() -> None:
    """Every user may subscribe to every key (and to mulebot/**) and receive every publication."""
    acl = _acl()
    keys = ["mulebot/**"] + [_concrete(s.pattern) for s in all_specs()]
    for user in _users():
        for key in keys:
            assert _allowed(acl, user, "declare_subscriber", key), (user, key)
            assert _allowed(acl, user, "put", key, flow="egress"), (user, key)


def test_keys_in_the_deploy_doc_are_registered() -> None:
    """Every ``mulebot/...`` key or key expression written in docs/deploy.md is, or covers, a registered key."""
    patterns = [zenoh.KeyExpr(re.sub(r"<[a-z]+>", "*", spec.pattern)) for spec in all_specs()]
    keys = set(re.findall(r"(?<![\w/.-])mulebot/[\w*<>/-]*[\w*>]", DEPLOY_DOC.read_text()))
    assert len(keys) >= 5
    for key in keys:
        filled = key.replace("<robot>", ROBOT).replace("<service>", "ik")
        if "*" in filled:
            assert any(zenoh.KeyExpr(filled).intersects(p) for p in patterns), key
        else:
            assert match_key(filled), key


def test_docker_compose_config_accepts_every_layout() -> None:
    """``docker compose config`` accepts the robot, secured and operator layouts (needs the compose plugin)."""
    docker = shutil.which("docker")
    probe = subprocess.run([docker or "docker", "compose", "version"], capture_output=True) if docker else None
    if probe is None or probe.returncode != 0:
        pytest.skip("no `docker compose` here (the docker client has no compose plugin); checked by PyYAML only")
    layouts = [["-f", str(COMPOSE)], ["-f", str(COMPOSE), "-f", str(SECURED_COMPOSE)], ["-f", str(OPERATOR_COMPOSE)]]
    for files in layouts:
        done = subprocess.run([docker or "docker", "compose", *files, "config", "-q"], env=ENV, capture_output=True)
        assert done.returncode == 0, done.stderr.decode()
