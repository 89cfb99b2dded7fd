"""What a service declares on the bus, and the check of that record against the topology, both ways.

Every subscriber, publisher, queryable and liveliness token goes through :class:`~mulebot.bus.ServiceContext`,
which records it as a :class:`Declaration` (``ctx.declarations``). :func:`check_declarations` compares one
service's record with :data:`mulebot.schemas.topology.SPECS` as ``dora validate`` checks a dataflow:

- every declaration is of a key the topology lists that service for, in that role;
- every key the topology lists that service for is declared, in every role it lists it in.

The roles of a key's parties by its kind: a ``pub`` key's publishers declare a publisher and its subscribers a
subscriber; a ``query`` key's servers declare a queryable; a ``liveliness`` key's services declare the token and
a queryable on it (the health get). A query's callers and a token's watchers declare nothing (a get is not a
declaration), so they are not checked. A declaration is matched to the keys its expression intersects, for the
service's own robot (and, for ``<service>``, its own name): the recorder's ``mulebot/**`` subscriber stands for
each ``pub`` key, and the topology lists it as a subscriber of each. A service of
:data:`~mulebot.schemas.topology.REPLAYERS` puts recorded samples back: its publishers may be of any ``pub`` key
of any robot, and none is required of it.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Final, Literal

import zenoh

from mulebot.errors import ConfigError
from mulebot.schemas.health import ServiceName
from mulebot.schemas.registry import key_for
from mulebot.schemas.topology import PLACEHOLDERS, REPLAYERS, SPECS, KeySpec, Kind

Role = Literal["publisher", "subscriber", "queryable", "liveliness"]

SERVER_ROLES: Final[dict[Kind, tuple[Role, ...]]] = {
    "pub": ("publisher",),
    "query": ("queryable",),
    "liveliness": ("liveliness", "queryable"),
}
"""What a key's publishers (or servers, or token holders) declare, by the key's kind."""
CLIENT_ROLES: Final[dict[Kind, tuple[Role, ...]]] = {"pub": ("subscriber",), "query": (), "liveliness": ()}
"""What a key's subscribers declare, by the key's kind: a query's callers and a token's watchers declare nothing."""


@dataclass(frozen=True)
class Declaration:
    """One entity a service declared: its role and its key expression, as declared (a concrete key or a wildcard)."""

    role: Role
    key_expr: str


@dataclass(frozen=True)
class Mismatch:
    """One difference between a service's declarations and the topology."""

    role: Role
    key_expr: str
    pattern: str | None
    """The topology's pattern, or None for a declaration that matches no key of the topology."""
    problem: str

    def to_dict(self) -> dict[str, str | None]:
        """The mismatch as a JSON-ready dict."""
        return {"role": self.role, "key_expr": self.key_expr, "pattern": self.pattern, "problem": self.problem}


class TopologyMismatchError(ConfigError):
    """A service declares what the topology does not list, or does not declare what it lists (``mismatches``)."""

    code = "topology_mismatch"


def _side(role: Role, spec: KeySpec) -> str:
    return "subscribers" if role in CLIENT_ROLES[spec.kind] else "publishers"


def _key_expr(spec: KeySpec, service: ServiceName, robot: str, role: Role) -> str:
    """The spec's key for ``service`` on ``robot`` in ``role``; for a replayer's publishers, of any robot."""
    if service in REPLAYERS and role == "publisher":
        expr = spec.pattern
        for placeholder in PLACEHOLDERS:
            expr = expr.replace(placeholder, "*")
        return expr
    return key_for(spec.pattern, robot=robot, **({"service": service} if "<service>" in spec.pattern else {}))


def _lists(spec: KeySpec, service: ServiceName, role: Role) -> bool:
    if role in SERVER_ROLES[spec.kind]:
        return service in spec.publishers or (service in REPLAYERS and spec.kind == "pub")
    return role in CLIENT_ROLES[spec.kind] and service in spec.subscribers


def _required(spec: KeySpec, service: ServiceName) -> tuple[Role, ...]:
    listed_as_server = SERVER_ROLES[spec.kind] if service in spec.publishers else ()
    return listed_as_server + (CLIENT_ROLES[spec.kind] if service in spec.subscribers else ())


def _intersect(a: str, b: str) -> bool:
    return bool(zenoh.KeyExpr(a).intersects(zenoh.KeyExpr(b)))


def topology_mismatches(service: ServiceName, robot: str, declared: Iterable[Declaration]) -> list[Mismatch]:
    """Every difference between what ``service`` on ``robot`` declared and what the topology lists it for."""
    declared = list(declared)
    found: list[Mismatch] = []
    for d in declared:
        specs = [
            s
            for s in SPECS
            if d.role in SERVER_ROLES[s.kind] + CLIENT_ROLES[s.kind]
            and _intersect(d.key_expr, _key_expr(s, service, robot, d.role))
        ]
        if not specs:
            problem = f"{service} declares a {d.role} on {d.key_expr}, which matches no key of the topology"
            found.append(Mismatch(d.role, d.key_expr, None, problem))
        for s in specs:
            if not _lists(s, service, d.role):
                problem = f"{service} declares a {d.role} on {d.key_expr}, but {s.pattern} does not list it"
                found.append(Mismatch(d.role, d.key_expr, s.pattern, f"{problem} in its {_side(d.role, s)}"))
    for spec in SPECS:
        for role in _required(spec, service):
            key = _key_expr(spec, service, robot, role)
            if not any(d.role == role and _intersect(d.key_expr, key) for d in declared):
                problem = f"{spec.pattern} lists {service} in its {_side(role, spec)}"
                found.append(Mismatch(role, key, spec.pattern, f"{problem}, but it declares no {role} on {key}"))
    return found


def check_declarations(service: ServiceName, robot: str, declared: Iterable[Declaration]) -> None:
    """Raise :class:`TopologyMismatchError` naming ``service`` and every mismatch, if there is any."""
    mismatches = topology_mismatches(service, robot, declared)
    if mismatches:
        raise TopologyMismatchError(
            f"{service} and the topology disagree: " + "; ".join(m.problem for m in mismatches),
            service=service,
            robot=robot,
            mismatches=[m.to_dict() for m in mismatches],
        )
