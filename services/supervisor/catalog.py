"""The services ``mulebot up`` can start, taken from :data:`mulebot.schemas.catalog.SERVICE_CATALOG`."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path

from mulebot.errors import UnknownNameError
from mulebot.schemas.catalog import SERVICE_BY_NAME, SERVICE_CATALOG


@dataclass(frozen=True)
class ServiceEntry:
    """How to start one service: ``python -m <module> [extra_args]``; its liveliness name is ``name``."""

    name: str
    module: str
    extra_args: tuple[str, ...] = ()


CATALOG: dict[str, ServiceEntry] = {
    info.name: ServiceEntry(info.name, info.module) for info in SERVICE_CATALOG if info.in_up
}
"""Every service ``mulebot up`` knows, in start order (the sim first: the others follow its clock)."""


def entry(name: str, *extra_args: str) -> ServiceEntry:
    """Any catalogued service (``mulebot up``'s or not) with ``extra_args`` added to its command line."""
    if name not in SERVICE_BY_NAME:
        raise UnknownNameError(f"unknown service {name!r}", names=[name], valid=list(SERVICE_BY_NAME))
    return ServiceEntry(name, SERVICE_BY_NAME[name].module, extra_args)


def runnable(entry: ServiceEntry) -> bool:
    """True when ``entry.module`` is a package with a ``__main__.py`` (found without importing it)."""
    try:
        spec = importlib.util.find_spec(entry.module)
    except ModuleNotFoundError:
        return False
    locations = spec.submodule_search_locations if spec is not None else None
    return bool(locations) and any((Path(p) / "__main__.py").is_file() for p in locations or ())


def default_services() -> list[str]:
    """The catalog's services whose modules exist in this installation."""
    return [name for name, entry in CATALOG.items() if runnable(entry)]


def select(names: list[str]) -> list[ServiceEntry]:
    """The entries of ``names`` in catalog order; UnknownNameError for a name not in the catalog or not runnable."""
    unknown = sorted(set(names) - set(CATALOG))
    if unknown:
        raise UnknownNameError(
            f"unknown services {unknown}; known: {list(CATALOG)}", names=unknown, valid=list(CATALOG)
        )
    missing = [n for n in names if not runnable(CATALOG[n])]
    if missing:
        raise UnknownNameError(
            f"services {missing} are not installed (no module with a __main__)", names=missing, valid=default_services()
        )
    return [entry for name, entry in CATALOG.items() if name in names]
