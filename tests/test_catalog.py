"""The one service catalog (``mulebot.schemas.catalog``): the service names, the ``mulebot`` subcommands, the
supervisor's table and the compose services all agree with it."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import get_args

import yaml

from mulebot.cli import COMMANDS
from mulebot.schemas.catalog import SERVICE_BY_NAME, SERVICE_CATALOG
from mulebot.schemas.health import ServiceName
from mulebot.services.supervisor.catalog import CATALOG
from tests.zenoh_fixtures import REPO

PARTIES_NOT_PROCESSES = {"client", "mission"}
"""Named on the bus but not processes of the catalog: any outside tool, and the delivery's operator role (played
today by the in-process ``mulebot deliver``)."""


def test_every_service_name_is_a_catalogued_process_or_a_named_party() -> None:
    """``ServiceName`` is exactly the catalog's names plus the parties that are not processes."""
    assert set(get_args(ServiceName)) == set(SERVICE_BY_NAME) | PARTIES_NOT_PROCESSES
    assert len(SERVICE_BY_NAME) == len(SERVICE_CATALOG)


def test_every_catalogued_module_runs_as_a_process() -> None:
    """Each service's module is a package with a ``__main__`` and a ``node`` (found without importing them)."""
    for info in SERVICE_CATALOG:
        spec = importlib.util.find_spec(info.module)
        assert spec is not None and spec.submodule_search_locations, info.module
        (location,) = spec.submodule_search_locations
        assert (Path(location) / "__main__.py").is_file() and (Path(location) / "node.py").is_file(), info.module


def test_the_cli_and_the_supervisor_derive_from_the_catalog() -> None:
    """``mulebot <command>`` runs each service's node; ``mulebot up`` starts exactly the ``in_up`` ones, in order."""
    for info in SERVICE_CATALOG:
        assert COMMANDS[info.command] == (f"{info.module}.node", info.summary)
    assert [(e.name, e.module) for e in CATALOG.values()] == [(i.name, i.module) for i in SERVICE_CATALOG if i.in_up]


def test_compose_runs_the_catalogued_services() -> None:
    """Every compose service but the router and the live tools runs ``python -m`` its catalog module; the live
    tools (profile ``live``: clients of the bus, not services) run their ``mulebot`` command of the same name;
    every ``in_up`` service has a compose service of the same name outside any profile."""
    services: dict[str, dict[str, object]] = yaml.safe_load((REPO / "docker-compose.yml").read_text())["services"]
    for name, service in services.items():
        if name == "router":
            continue
        command = service["command"]
        assert isinstance(command, list), name
        if service.get("profiles") == ["live"]:
            assert command[:2] == ["mulebot", name] and name in COMMANDS and name not in SERVICE_BY_NAME, name
            continue
        assert command[:3] == ["python", "-m", SERVICE_BY_NAME[name].module], name
    in_default = {name for name, service in services.items() if "profiles" not in service}
    assert {info.name for info in SERVICE_CATALOG if info.in_up} <= in_default
