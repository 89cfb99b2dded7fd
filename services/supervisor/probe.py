"""The health check of a server that declares no liveliness token: the live tools' (docker-compose.yml).

    python -m mulebot.services.supervisor.probe foxglove ws://127.0.0.1:8765 --robot mule1
    python -m mulebot.services.supervisor.probe http http://127.0.0.1:8080/

``foxglove``: a WebSocket handshake with the Foxglove subprotocol, then the server's first message, which must be
its ``serverInfo`` naming this robot (``mulebot live`` names its server ``mulebot <robot>``). ``http``: a GET that
must answer 200 with an HTML page (``mulebot console``'s viser client). Both tools open their Zenoh session
before they listen, so a server that answers has its bus session. Exit 0 when healthy, 1 with the reason on
stdout otherwise (what ``docker inspect`` shows as the health check's output). It imports no mulebot schema
(so ``--robot`` has no default): Docker runs it on a timer, and an import of the schemas costs more than the
probe.
"""

from __future__ import annotations

import argparse
import json
import sys
import urllib.error
import urllib.request
from typing import Final

from websockets.exceptions import WebSocketException
from websockets.sync.client import connect
from websockets.typing import Subprotocol

FOXGLOVE_SUBPROTOCOL: Final = "foxglove.sdk.v1"
"""The subprotocol of foxglove-sdk 0.30's WebSocket server (it refuses a handshake without it)."""
TIMEOUT_S: Final = 5.0


class ProbeFailedError(Exception):
    """The server did not answer as the probe expects; the message says what it saw."""


def probe_foxglove(url: str, robot: str, timeout_s: float = TIMEOUT_S) -> str:
    """The serverInfo's name, after checking that the server at ``url`` speaks Foxglove and serves ``robot``."""
    try:
        with connect(url, subprotocols=[Subprotocol(FOXGLOVE_SUBPROTOCOL)], open_timeout=timeout_s) as ws:
            if ws.subprotocol != FOXGLOVE_SUBPROTOCOL:
                raise ProbeFailedError(f"{url}: subprotocol {ws.subprotocol!r}, not {FOXGLOVE_SUBPROTOCOL}")
            first = ws.recv(timeout=timeout_s)
    except (OSError, TimeoutError, WebSocketException) as exc:
        raise ProbeFailedError(f"{url}: no WebSocket handshake: {exc!r}") from exc
    try:
        info = json.loads(first)
    except (TypeError, ValueError) as exc:
        raise ProbeFailedError(f"{url}: the first message is not JSON: {first[:200]!r}") from exc
    want = f"mulebot {robot}"
    if not isinstance(info, dict) or info.get("op") != "serverInfo" or info.get("name") != want:
        raise ProbeFailedError(f"{url}: the first message is not the serverInfo of {want!r}: {str(info)[:200]}")
    return want


def probe_http(url: str, timeout_s: float = TIMEOUT_S) -> str:
    """The content type of ``url``'s page, after checking that it answers 200 with HTML."""
    try:
        with urllib.request.urlopen(url, timeout=timeout_s) as response:
            status, content_type = int(response.status), str(response.headers.get_content_type())
    except (OSError, urllib.error.URLError) as exc:
        raise ProbeFailedError(f"{url}: no answer: {exc}") from exc
    if status != 200 or content_type != "text/html":
        raise ProbeFailedError(f"{url}: status {status}, {content_type}; want 200 and text/html")
    return content_type


def parser() -> argparse.ArgumentParser:
    """The probe's command line: ``foxglove URL --robot R`` or ``http URL``."""
    parser = argparse.ArgumentParser(
        prog="python -m mulebot.services.supervisor.probe",
        description="The health check of a live tool's server: exit 0 if it answers as it should, else 1.",
    )
    sub = parser.add_subparsers(dest="kind", required=True)
    fox = sub.add_parser("foxglove", help="a Foxglove WebSocket server serving this robot (mulebot live)")
    fox.add_argument("url", help="e.g. ws://127.0.0.1:8765")
    fox.add_argument("--robot", required=True, help="the robot it must serve")
    web = sub.add_parser("http", help="an HTTP server answering 200 with an HTML page (mulebot console)")
    web.add_argument("url", help="e.g. http://127.0.0.1:8080/")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Probe as the command line says; print what was seen."""
    args = parser().parse_args(argv)
    try:
        seen = probe_foxglove(args.url, args.robot) if args.kind == "foxglove" else probe_http(args.url)
    except ProbeFailedError as exc:
        print(f"probe: FAILED {exc}", flush=True)
        return 1
    print(f"probe: {args.url} healthy ({seen})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
