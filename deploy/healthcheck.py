#!/usr/bin/env python3
"""The compose health check of a Zenoh router and of every mulebot service that declares a liveliness token.

    mulebot-healthcheck [--config CLIENT.json5] [ENDPOINT]            # a router answers on ENDPOINT
    mulebot-healthcheck --alive mulebot/mule1/alive/sim               # that service's token is live

The image installs this file as ``mulebot-healthcheck`` (Dockerfile). It opens one Zenoh client session:
with ``--config`` that file, else ``$ZENOH_CONFIG`` (a service's own config: in the secured layout its TLS
and user), else a plain client; ``ENDPOINT`` replaces the config's connect endpoints. Without ``--alive`` it
exits 0 if the session is attached to a router; with it, if the liveliness token ``KEY`` is live as well
(``mulebot/<robot>/alive/<service>``, which a service declares once it is set up: mulebot.bus.service).

It imports only zenoh, so a check costs a Zenoh session and little else: Docker runs every service's check
on a timer, on the same cores as the real-time loop, and ``mulebot health`` would import the whole package
each time. ``mulebot health`` stays the tool for people (every service, with its pid, version and uptime).
Exit 0 when healthy, 1 with the reason on stdout (what ``docker inspect`` shows as the check's output).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import zenoh

CONFIG_ENV = "ZENOH_CONFIG"
TIMEOUT_S = 3.0


def parser() -> argparse.ArgumentParser:
    """The check's flags."""
    p = argparse.ArgumentParser(prog="mulebot-healthcheck", description=__doc__.split("\n", 1)[0])
    p.add_argument("--config", default=None, help=f"a Zenoh client config (default: ${CONFIG_ENV}, else plain)")
    p.add_argument("--alive", default=None, metavar="KEY", help="also require this liveliness token")
    p.add_argument("--timeout", type=float, default=TIMEOUT_S, metavar="S", help="liveliness query timeout")
    p.add_argument("endpoint", nargs="?", default=None, help="the router to connect to (default: the config's)")
    return p


def _config(args: argparse.Namespace) -> zenoh.Config:
    path = args.config or os.environ.get(CONFIG_ENV)
    conf = zenoh.Config.from_file(path) if path else zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("scouting/multicast/enabled", "false")
    if args.endpoint is not None:
        conf.insert_json5("connect/endpoints", json.dumps([args.endpoint]))
    return conf


def check(args: argparse.Namespace) -> str:
    """What is healthy, or raise ``RuntimeError`` saying what is not."""
    where = args.endpoint or "the configured router"
    try:
        session = zenoh.open(_config(args))
    except Exception as exc:  # zenoh raises a bare ZError when nothing answers
        raise RuntimeError(f"no Zenoh router answers on {where}: {exc}") from exc
    with session:
        routers = [str(zid) for zid in session.info.routers_zid()]
        if not routers:
            raise RuntimeError(f"the session on {where} is attached to no router")
        if args.alive is None:
            return f"router {routers[0]} on {where}"
        replies = session.liveliness().get(args.alive, timeout=args.timeout)
        live = sorted({str(r.ok.key_expr) for r in replies if r.ok is not None})
    if args.alive not in live:
        raise RuntimeError(f"no liveliness token {args.alive} on router {routers[0]}")
    return f"{args.alive} live on router {routers[0]}"


def main() -> int:
    args = parser().parse_args()
    try:
        print(f"health: {check(args)}", flush=True)
    except RuntimeError as exc:
        print(f"health: {exc}", flush=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
