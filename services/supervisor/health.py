"""``mulebot health``: the live services, from their liveliness tokens, with each one's ServiceHealth."""

from __future__ import annotations

import argparse
import json
import time

import zenoh
from pydantic import ValidationError

from mulebot.bus import add_service_flags, open_session
from mulebot.bus.context import JSON
from mulebot.schemas.health import ServiceHealth

TIMEOUT_S = 3.0
ALL_ALIVE = "mulebot/*/alive/**"


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot health``: the service flags, ``--timeout`` and ``--json``."""
    add_service_flags(parser, robot_default=None)
    parser.add_argument("--timeout", type=float, default=TIMEOUT_S, metavar="S", help="query timeout (default: 3)")
    parser.add_argument("--json", action="store_true", help="print one JSON object per live service")
    parser.add_argument(
        "--service",
        action="append",
        default=[],
        metavar="NAME",
        help="exit 1 unless this service is live (repeatable); for health checks",
    )


def live_tokens(session: zenoh.Session, timeout_s: float, robot: str | None = None) -> list[str]:
    """The keys of every liveliness token under ``mulebot/*/alive/**`` (or one robot's), sorted."""
    selector = ALL_ALIVE if robot is None else f"mulebot/{robot}/alive/**"
    replies = session.liveliness().get(selector, timeout=timeout_s)
    return sorted({str(r.ok.key_expr) for r in replies if r.ok is not None})


def service_health(session: zenoh.Session, key: str, timeout_s: float) -> ServiceHealth | None:
    """The ServiceHealth answered on a token's key, or None if it does not answer one."""
    for reply in session.get(key, encoding=JSON, timeout=timeout_s):
        if reply.ok is not None:
            try:
                return ServiceHealth.model_validate_json(reply.ok.payload.to_bytes())
            except ValidationError:
                return None
    return None


def _row(key: str, health: ServiceHealth | None, now_ns: int) -> dict[str, object]:
    _, robot, _, service = key.split("/", 3)
    row: dict[str, object] = {"key": key, "robot": robot, "service": service}
    if health is not None:
        uptime_s = round((now_ns - health.started_ns) / 1e9, 1)
        row.update(pid=health.pid, version=health.version, uptime_s=uptime_s)
    return row


def run(args: argparse.Namespace) -> int:
    """Print the live services; exit 0 if there is any (and every ``--service`` is among them), else 1."""
    with open_session(args) as session:
        keys = live_tokens(session, args.timeout, args.robot)
        rows = [_row(key, service_health(session, key, args.timeout), time.time_ns()) for key in keys]
    if not rows:
        where = args.connect or "the configured router"
        print(f"mulebot health: no live services reachable via {where}", flush=True)
        return 1
    missing = sorted(set(args.service) - {str(row["service"]) for row in rows})
    if args.json:
        for row in rows:
            print(json.dumps(row))
    else:
        columns = ("robot", "service", "pid", "version", "uptime_s")
        table = [columns] + [tuple(str(row.get(c, "-")) for c in columns) for row in rows]
        widths = [max(len(r[i]) for r in table) for i in range(len(columns))]
        for r in table:
            print("  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip())
    if missing:
        print(f"mulebot health: not live: {', '.join(missing)}", flush=True)
        return 1
    return 0
