"""``mulebot console`` in a real headless browser (Debian's chromium, driven by Playwright): the 3D view shows the
robot, its own controls start a trot that ``state/base`` sees, and the robot's pixels move while it walks."""

from __future__ import annotations

import io
import queue
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator

import pytest
import zenoh
from PIL import Image
from playwright.sync_api import Page, sync_playwright

from mulebot.bus import free_loopback_endpoint
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.registry import CMD_GAIT, CMD_VELOCITY, STATE_BASE, key_for
from mulebot.schemas.state import BaseState
from tests.zenoh_fixtures import REPO, TokenWatch, python_env, service_process, stop_process

pytestmark = [pytest.mark.integration, pytest.mark.sim, pytest.mark.realtime]
"""Realtime: the robot must walk 0.2 m on the wall clock while chromium renders the page in software; beside
the parallel batch the starved stack stalls and the trot falls (docs/decisions/compose-trot-retry.md)."""

ROBOT = "consoletest"
CHROMIUM = shutil.which("chromium")
BROWSER_ARGS = ["--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader"]
"""Software WebGL (SwiftShader): the machines here have no GPU."""
WAIT_MS = 600_000
"""Bounds a failing run only: software WebGL on a loaded 2-core machine takes a minute per screenshot or click,
and the sim there runs well below real time (a passing run took 11 minutes at a load average of 20 to 34)."""
WAIT_S = 60.0
VIEW_WIDTH = 660
"""The 3D view left of the control panel, px (viewport 1000 x 600)."""


def _robot_pixels(png: bytes) -> set[tuple[int, int]]:
    """Where the (orange) robot is in a screenshot's 3D view."""
    image = Image.open(io.BytesIO(png)).convert("RGB")
    pixels = image.load()
    assert pixels is not None
    found = set()
    for x in range(0, VIEW_WIDTH, 2):
        for y in range(160, image.height, 2):  # below the browser's software-WebGL notice
            r, g, b = pixels[x, y]  # type: ignore[misc]
            if r > 150 and 50 < g < 150 and b < 90:
                found.add((x, y))
    return found


@pytest.fixture(scope="module")
def console(router: str, tokens: TokenWatch) -> Iterator[str]:
    """sim, ik and gait as child processes and ``mulebot console`` on a free port; yields its http:// URL."""
    if CHROMIUM is None:
        pytest.skip("needs Debian's chromium (apt-get install -y chromium)")
    port = free_loopback_endpoint().rsplit(":", 1)[1]
    with (
        service_process("sim", router, tokens, robot=ROBOT),
        service_process("ik", router, tokens, robot=ROBOT),
        service_process("gait", router, tokens, robot=ROBOT),
        tempfile.TemporaryFile() as log,
    ):
        command = [sys.executable, "-m", "mulebot.cli", "console", "--connect", router, "--robot", ROBOT,
                   "--port", port]  # fmt: skip
        process = subprocess.Popen(command, cwd=REPO, env=python_env(), stdout=subprocess.PIPE, stderr=log)
        try:
            assert process.stdout is not None
            for _ in range(100):  # viser's own banner comes first
                line = process.stdout.readline().decode()
                if line.startswith("mulebot console: http://") or not line:
                    break
            assert line.startswith("mulebot console: http://"), f"exit {process.poll()}: {line!r}"
            yield line.split()[2]
            assert process.poll() is None, "the console died"
        finally:
            stop_process(process)
            log.seek(0)
            assert b"Traceback" not in log.read()


def _collector(q: queue.Queue[bytes]) -> Callable[[zenoh.Sample], None]:
    return lambda sample: q.put(sample.payload.to_bytes())


@pytest.mark.timeout(2400)
def test_the_console_shows_the_robot_and_its_controls_drive_it(console: str, zenoh_client: zenoh.Session) -> None:
    """The screenshot shows the robot; clicking trot and 0.2 m/s sends them and the robot walks 0.2 m on
    state/base; its pixels move between two screenshots; stop sends a zero."""
    bus: dict[str, queue.Queue[bytes]] = {key: queue.Queue() for key in (STATE_BASE, CMD_GAIT, CMD_VELOCITY)}
    subscribers = [zenoh_client.declare_subscriber(key_for(key, robot=ROBOT), _collector(q)) for key, q in bus.items()]
    try:
        with sync_playwright() as playwright:
            browser = playwright.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS)
            page = browser.new_page(viewport={"width": 1000, "height": 600})
            page.set_default_timeout(WAIT_MS)
            page.goto(console)
            page.wait_for_selector("canvas")
            page.get_by_text("sim time").wait_for()  # base states are arriving
            _drive_from_the_page(page, bus)
            browser.close()
    finally:
        for subscriber in subscribers:
            subscriber.undeclare()  # type: ignore[no-untyped-call]


def _drive_from_the_page(page: Page, bus: dict[str, queue.Queue[bytes]]) -> None:
    standing = _robot_pixels(page.screenshot())
    assert len(standing) > 100, "no robot in the 3D view"
    start_x = BaseState.model_validate_json(bus[STATE_BASE].get(timeout=WAIT_S)).position_m[0]
    page.get_by_role("button", name="trot", exact=True).click()
    assert GaitCommand.model_validate_json(bus[CMD_GAIT].get(timeout=WAIT_S)).gait == "trot"
    page.get_by_role("button", name="0.2 m/s", exact=True).click()
    assert VelocityCommand.model_validate_json(bus[CMD_VELOCITY].get(timeout=WAIT_S)).vx_m_s == 0.2
    x, deadline = start_x, time.monotonic() + WAIT_MS / 1000
    while x < start_x + 0.2:  # the robot walks, as state/base says
        assert time.monotonic() < deadline, f"the robot did not walk: x {x:.3f} m from {start_x:.3f} m"
        x = BaseState.model_validate_json(bus[STATE_BASE].get(timeout=WAIT_S)).position_m[0]
    walking = _robot_pixels(page.screenshot())
    assert len(walking) > 100 and len(standing ^ walking) > 50, "the robot's pixels did not move"
    page.get_by_role("button", name="stop", exact=True).click()
    while VelocityCommand.model_validate_json(bus[CMD_VELOCITY].get(timeout=WAIT_S)).vx_m_s != 0.0:
        pass
