"""The shared command-line flags of every service and the Zenoh configuration built from them.

Precedence: a Zenoh JSON5 config file (``--config FILE``, else the ``ZENOH_CONFIG`` environment
variable) is read first; the flags given on the command line override it. Without a file, a service is a
**client** that connects to ``tcp/127.0.0.1:7447`` with multicast scouting **off**: services reach each
other through a router (``mulebot up`` starts one), and multicast would only add start-up traffic and
surprise links on shared networks. QoS (Zenoh's per-priority queues) is **off**: mulebot sends at one
priority, and one queue a link costs each sample less on the way in and out (a peer that keeps QoS on still
connects; the link then goes without). Peers (``--mode peer``, as ``mulebot up`` starts its children) learn of
each other from the router's gossip, which stays on, and link directly.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
from collections.abc import Mapping, Sequence
from pathlib import Path

import zenoh

from mulebot.errors import ConfigError
from mulebot.schemas.base import DEFAULT_ROBOT

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
"""Where a client connects when neither the flags nor the config file name an endpoint."""

CONFIG_ENV = "ZENOH_CONFIG"
"""Environment variable holding a Zenoh config file path, used when ``--config`` is not given."""

LOG_LEVELS = ("debug", "info", "warning", "error")


def add_service_flags(parser: argparse.ArgumentParser, robot_default: str | None = DEFAULT_ROBOT) -> None:
    """Add ``--connect``, ``--listen``, ``--mode``, ``--config``, ``--robot`` and ``--log-level`` to ``parser``.

    ``robot_default=None`` makes ``--robot`` an optional filter (default: every robot), as for ``mulebot health``.
    """
    group = parser.add_argument_group("zenoh and service")
    group.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help=f"endpoint to connect to, repeatable (client default: {DEFAULT_ROUTER})",
    )
    group.add_argument("--listen", action="append", default=[], metavar="ENDPOINT", help="endpoint to listen on")
    group.add_argument(
        "--mode",
        choices=("client", "peer", "router"),
        default=None,
        help="zenoh mode (default: the config file's, else client)",
    )
    group.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help=f"a Zenoh JSON5 config file (default: ${CONFIG_ENV} if set); flags override it",
    )
    robot_help = "only this robot (default: every robot)" if robot_default is None else f"default: {robot_default}"
    group.add_argument("--robot", default=robot_default, help=f"robot id in the key expressions ({robot_help})")
    group.add_argument("--log-level", choices=LOG_LEVELS, default="info", help="log level (default: info)")


def _config_file(args: argparse.Namespace) -> Path | None:
    path: Path | None = args.config
    if path is None and os.environ.get(CONFIG_ENV):
        path = Path(os.environ[CONFIG_ENV])
    return path


def _insert(conf: zenoh.Config, key: str, value: object) -> None:
    conf.insert_json5(key, json.dumps(value))


def _get(conf: zenoh.Config, key: str) -> object:
    return json.loads(conf.get_json(key))


def zenoh_config(args: argparse.Namespace) -> zenoh.Config:
    """The Zenoh config of a service: the config file, if any, then the flags on top."""
    path = _config_file(args)
    if path is None:
        conf = zenoh.Config()
        _insert(conf, "scouting/multicast/enabled", False)
        _insert(conf, "transport/unicast/qos/enabled", False)
    else:
        if not path.is_file():
            raise ConfigError(f"zenoh config file {str(path)!r} does not exist", path=str(path))
        try:
            conf = zenoh.Config.from_file(str(path))
        except Exception as exc:  # zenoh raises a bare ZError for a malformed file
            raise ConfigError(f"cannot read zenoh config {str(path)!r}: {exc}", path=str(path)) from exc
    if args.mode is not None or path is None:
        _insert(conf, "mode", args.mode or "client")
    if args.connect:
        _insert(conf, "connect/endpoints", list(args.connect))
    if args.listen:
        _insert(conf, "listen/endpoints", list(args.listen))
    if _get(conf, "mode") == "client" and not _get(conf, "connect/endpoints"):
        _insert(conf, "connect/endpoints", [DEFAULT_ROUTER])
    return conf


def router_config(listen: Sequence[str], config_file: Path | None = None, connect: Sequence[str] = ()) -> zenoh.Config:
    """A router's config: ``config_file`` if given, then mode router listening on ``listen`` and connecting to
    the routers ``connect`` (if any: a router retries a connect that fails or drops, forever), scouting off."""
    args = argparse.Namespace(config=config_file, mode="router", connect=list(connect), listen=list(listen))
    return zenoh_config(args)


def client_config(connect: Sequence[str], wait_s: float = 0.0) -> zenoh.Config:
    """A client's config: mode client connecting to the routers ``connect``, scouting off; ``wait_s`` > 0 lets
    the open wait that long for a router that is still starting (else it fails at once)."""
    conf = zenoh_config(argparse.Namespace(config=None, mode="client", connect=list(connect), listen=[]))
    if wait_s > 0.0:
        _insert(conf, "connect/timeout_ms", round(wait_s * 1000))
    return conf


def limit_ingress(conf: zenoh.Config, rates_hz: Mapping[str, float]) -> None:
    """Have Zenoh drop, as they arrive, the samples of each key beyond its rate (Hz): a sample passes when
    ``1 / rate`` has gone by since the last one passed. A dropped sample never reaches Python, where a callback
    per sample is most of a live view's cost. Replaces any ``downsampling`` of a config file."""
    rules = [{"key_expr": key, "freq": rate_hz} for key, rate_hz in rates_hz.items()]
    _insert(conf, "downsampling", [{"id": "ingress", "flows": ["ingress"], "messages": ["put"], "rules": rules}])


def open_session(args: argparse.Namespace, ingress_rates_hz: Mapping[str, float] | None = None) -> zenoh.Session:
    """A Zenoh session configured from the service flags (see :func:`zenoh_config`), taking at most
    ``ingress_rates_hz`` samples a second of each key named there (see :func:`limit_ingress`)."""
    conf = zenoh_config(args)
    if ingress_rates_hz:
        limit_ingress(conf, ingress_rates_hz)
    try:
        return zenoh.open(conf)
    except Exception as exc:  # zenoh raises a bare ZError when no endpoint answers
        endpoints = _get(conf, "connect/endpoints") or _get(conf, "listen/endpoints")
        raise ConfigError(f"cannot open a zenoh session ({endpoints}): {exc}", endpoints=endpoints) from exc


def free_loopback_endpoint() -> str:
    """A ``tcp/127.0.0.1:<port>`` endpoint whose port was free a moment ago (bound to port 0, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"
