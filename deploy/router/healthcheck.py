"""Health check of the CI router (deploy/ci/compose.ci.yml): a Zenoh client session reaches a router.

    python healthcheck.py [--config CLIENT.json5] [ENDPOINT]      # ENDPOINT default: tcp/127.0.0.1:7447

The CI router is ``mulebot up --services ''``: the Zenoh router that ``mulebot up`` runs in its own process,
with no services. It has no REST plugin, so the stock router's HTTP check cannot apply; instead this opens a
client session to the router's own listener (with ``--config``, a client config such as a secured user's,
for TLS and a password) and exits 0 only if that session is attached to a router.
"""

from __future__ import annotations

import argparse
import json
import sys

import zenoh


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--config", default=None, help="a Zenoh client config file (default: plain client)")
    parser.add_argument("endpoint", nargs="?", default="tcp/127.0.0.1:7447")
    args = parser.parse_args()
    conf = zenoh.Config.from_file(args.config) if args.config else zenoh.Config()
    conf.insert_json5("mode", json.dumps("client"))
    conf.insert_json5("connect/endpoints", json.dumps([args.endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    try:
        session = zenoh.open(conf)
    except Exception as exc:  # zenoh raises a bare ZError when nothing answers
        print(f"router health: no Zenoh router answers on {args.endpoint}: {exc}", flush=True)
        return 1
    with session:
        routers = [str(zid) for zid in session.info.routers_zid()]
    if not routers:
        print(f"router health: the session on {args.endpoint} is attached to no router", flush=True)
        return 1
    print(f"router health: router {routers[0]} on {args.endpoint}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
