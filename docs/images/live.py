"""The README's live-view pictures: ``python docs/images/live.py [--out docs/images] [--only console|foxglove]``.

Both are taken from a real walk: ``mulebot up`` on a free loopback port, trotting at ``--speed`` as this script
commands it (``cmd/gait`` trot, ``cmd/velocity`` every 0.1 s), with ``mulebot console`` and ``mulebot live``
serving it. Debian's chromium (headless, software WebGL: ``--disable-gpu --enable-unsafe-swiftshader``), driven
by Playwright, opens each page once the robot has walked ``--walk-m`` and takes the screenshot:

- ``OUT/live-console.png``: the viser console at ``http://127.0.0.1:<port>``, its camera following the robot.
- ``OUT/live-foxglove.png``: Foxglove Studio's web app, the last open-source release (``@foxglove/studio-base``
  1.48.0 on npm: MPL-2.0, a built bundle that needs React 17 beside it), with the repo's saved layout
  (``deploy/foxglove/mulebot-live-layout.json``) loaded by ``docs/images/foxglove/boot.js``, connected to the
  bridge. The packages are fetched with ``npm pack`` into ``~/.cache/mulebot/`` on first use. That release
  speaks the subprotocol's older name (``foxglove.websocket.v1``), which the bridge's SDK server no longer
  accepts; the frames are the same, so a loopback relay in this script takes the app's connection under the old
  name and opens the bridge's under the new one, passing frames through unchanged. Its layout's Service Call
  panel came after 1.48 and shows as an unknown panel.

Software WebGL on a 2-core machine is slow: a screenshot takes from seconds to a minute.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import shutil
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import websockets.sync.client
import websockets.sync.server
import zenoh
from playwright.sync_api import Browser, sync_playwright
from websockets.exceptions import ConnectionClosed
from websockets.sync.connection import Connection
from websockets.typing import Subprotocol

from mulebot.bus import client_config, free_loopback_endpoint, wait_token
from mulebot.schemas.catalog import SERVICE_CATALOG
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.registry import CMD_GAIT, CMD_VELOCITY, STATE_BASE, key_for
from mulebot.schemas.state import BaseState
from mulebot.services.supervisor.children import stop_process

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
ROBOT = "mule1"
READY_S = 300.0
"""Bounds a failing run only: a loaded machine starts the stack, and software WebGL renders, slowly."""
VELOCITY_EVERY_S = 0.1
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader"]
VIEWPORT = {"width": 1280, "height": 760}
STUDIO_PACKAGES = ("@foxglove/studio-base@1.48.0", "react@17.0.2", "react-dom@17.0.2")
STUDIO_CACHE = Path.home() / ".cache" / "mulebot" / "foxglove-studio-base-1.48.0"
OLD_SUBPROTOCOL = Subprotocol("foxglove.websocket.v1")
SDK_SUBPROTOCOL = Subprotocol("foxglove.sdk.v1")
SETTLE_S = {"console": 5.0, "foxglove": 20.0}
"""Wall seconds between a page's load and its screenshot: the scene and the plots fill in."""


# --- the walking robot --------------------------------------------------------------------------------------


def _wait_tokens(session: zenoh.Session, names: list[str]) -> None:
    """Block until each service's liveliness token is up."""
    for name in names:
        wait_token(session, f"mulebot/{ROBOT}/alive/{name}", READY_S)


@contextmanager
def walking(endpoint: str, speed_m_s: float) -> Iterator[zenoh.Session]:
    """``mulebot up`` on ``endpoint``, trotting at ``speed_m_s``; a session on its router."""
    command = [sys.executable, "-m", "mulebot.cli", "up", "--listen", endpoint, "--log-level", "warning"]
    with ExitStack() as stack:
        up = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL)
        stack.callback(stop_process, up)
        session = stack.enter_context(zenoh.open(client_config([endpoint], READY_S)))
        _wait_tokens(session, [info.name for info in SERVICE_CATALOG if info.in_up])
        session.put(key_for(CMD_GAIT, robot=ROBOT), GaitCommand(stamp_ns=0, gait="trot").model_dump_json())
        stop = threading.Event()
        stack.callback(stop.set)
        velocity = VelocityCommand(stamp_ns=0, vx_m_s=speed_m_s, yaw_rate_rad_s=0.0).model_dump_json()

        def drive() -> None:
            while not stop.wait(VELOCITY_EVERY_S):
                session.put(key_for(CMD_VELOCITY, robot=ROBOT), velocity)

        threading.Thread(target=drive, daemon=True).start()
        yield session


def wait_walked(session: zenoh.Session, distance_m: float) -> None:
    """Block until ``state/base`` has moved ``distance_m`` in the plane from where it was first seen."""
    start: list[tuple[float, float]] = []
    done = threading.Event()

    def on(sample: zenoh.Sample) -> None:
        x, y, _ = BaseState.model_validate_json(sample.payload.to_bytes()).position_m
        if not start:
            start.append((x, y))
        if ((x - start[0][0]) ** 2 + (y - start[0][1]) ** 2) ** 0.5 >= distance_m:
            done.set()

    subscriber = session.declare_subscriber(key_for(STATE_BASE, robot=ROBOT), on)
    try:
        if not done.wait(READY_S):
            raise TimeoutError(f"the robot did not walk {distance_m} m within {READY_S} s")
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]


@contextmanager
def served(endpoint: str, tool: str, port: str) -> Iterator[str]:
    """``mulebot <tool>`` (console or live) on ``port``; its URL, from the first line that names it."""
    command = [
        sys.executable,
        "-m",
        "mulebot.cli",
        tool,
        "--connect",
        endpoint,
        "--port",
        port,
        "--log-level",
        "warning",
    ]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE)
    try:
        assert process.stdout is not None
        for _ in range(100):  # viser prints its own banner first
            line = process.stdout.readline().decode()
            if line.startswith(f"mulebot {tool}: "):
                yield line.split()[2]
                return
            if not line:
                break
        raise RuntimeError(f"mulebot {tool} did not start (exit {process.poll()})")
    finally:
        stop_process(process)


# --- Foxglove Studio, served here -------------------------------------------------------------------------


def studio_dir() -> Path:
    """The web app's files: ``@foxglove/studio-base``'s built bundle and React 17's UMD builds in ``assets/``,
    beside this folder's ``foxglove/index.html`` and ``boot.js`` and the saved layout as ``layout.json``."""
    assets = STUDIO_CACHE / "assets"
    if not (assets / "index.js").exists():
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run(
                ["npm", "pack", "--silent", *STUDIO_PACKAGES], cwd=tmp, check=True, stdout=subprocess.DEVNULL
            )
            staging = Path(tmp) / "assets"
            for tarball in sorted(Path(tmp).glob("*.tgz")):
                with tarfile.open(tarball) as archive:
                    archive.extractall(Path(tmp) / tarball.stem, filter="data")
                package = Path(tmp) / tarball.stem / "package"
                source = package / "assets" if (package / "assets").is_dir() else package / "umd"
                shutil.copytree(source, staging, dirs_exist_ok=True)
            STUDIO_CACHE.mkdir(parents=True, exist_ok=True)
            shutil.copytree(staging, assets, dirs_exist_ok=True)
    for name in ("index.html", "boot.js"):
        shutil.copy(HERE / "foxglove" / name, STUDIO_CACHE / name)
    shutil.copy(ROOT / "deploy" / "foxglove" / "mulebot-live-layout.json", STUDIO_CACHE / "layout.json")
    return STUDIO_CACHE


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    """Serves files without a log line per request."""

    def log_message(self, format: str, *args: object) -> None:
        """Nothing."""


@contextmanager
def http_root(directory: Path) -> Iterator[str]:
    """A static file server for ``directory`` on a free loopback port; its URL."""
    handler = functools.partial(QuietHandler, directory=str(directory))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


def _pump(source: Connection, sink: Connection) -> None:
    """Send on ``sink`` every frame that comes on ``source``, until either closes."""
    try:
        for message in source:
            sink.send(message)
    except ConnectionClosed:
        pass
    finally:
        sink.close()


@contextmanager
def relay(bridge_url: str) -> Iterator[str]:
    """A loopback WebSocket relay: ``foxglove.websocket.v1`` in, ``foxglove.sdk.v1`` to ``bridge_url``; its URL."""

    def handle(app: websockets.sync.server.ServerConnection) -> None:
        with websockets.sync.client.connect(bridge_url, subprotocols=[SDK_SUBPROTOCOL], max_size=None) as bridge:
            back = threading.Thread(target=_pump, args=(bridge, app), daemon=True)
            back.start()
            _pump(app, bridge)
            back.join()

    server = websockets.sync.server.serve(handle, "127.0.0.1", 0, subprotocols=[OLD_SUBPROTOCOL], max_size=None)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        yield f"ws://127.0.0.1:{server.socket.getsockname()[1]}"
    finally:
        server.shutdown()


# --- the pictures -----------------------------------------------------------------------------------------


def screenshot(browser: Browser, url: str, out: Path, settle_s: float) -> Path:
    """Open ``url``, let it settle, write the screenshot to ``out``."""
    page = browser.new_page(viewport=VIEWPORT)  # type: ignore[arg-type]
    page.set_default_timeout(READY_S * 1000)
    page.goto(url)
    page.wait_for_selector("canvas")
    time.sleep(settle_s)
    out.parent.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(out))
    page.close()
    return out


def take(out: Path, only: str | None, speed_m_s: float, walk_m: float) -> list[Path]:
    """The pictures (``only``: just one of them) of a walk at ``speed_m_s``, after ``walk_m`` of it."""
    endpoint = free_loopback_endpoint()
    written = []
    with ExitStack() as stack:
        session = stack.enter_context(walking(endpoint, speed_m_s))
        playwright = stack.enter_context(sync_playwright())
        browser = playwright.chromium.launch(executable_path=shutil.which("chromium"), args=CHROMIUM_ARGS)
        stack.callback(browser.close)
        if only in (None, "console"):
            port = free_loopback_endpoint().rsplit(":", 1)[1]
            with served(endpoint, "console", port) as url:
                wait_walked(session, walk_m)
                written.append(screenshot(browser, url, out / "live-console.png", SETTLE_S["console"]))
        if only in (None, "foxglove"):
            with served(endpoint, "live", "0") as bridge, relay(bridge) as ws, http_root(studio_dir()) as app:
                wait_walked(session, walk_m)
                page = f"{app}/index.html?ds=foxglove-websocket&ds.url={ws}"
                written.append(screenshot(browser, page, out / "live-foxglove.png", SETTLE_S["foxglove"]))
    return written


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE, help="folder of the PNG files (default docs/images)")
    parser.add_argument("--only", choices=("console", "foxglove"), help="take just this one")
    parser.add_argument("--speed", type=float, default=0.2, help="trot speed, m/s (default 0.2)")
    parser.add_argument("--walk-m", type=float, default=0.3, help="metres walked before each picture (default 0.3)")
    args = parser.parse_args()
    for path in take(args.out, args.only, args.speed, args.walk_m):
        print(path)
