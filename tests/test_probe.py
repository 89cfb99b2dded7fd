"""The compose health check of the live tools (mulebot.services.supervisor.probe) against the real bridge and
console, each started as `mulebot live` / `mulebot console` on a loopback router: it passes on the right server
and fails on the wrong robot, the wrong kind of server and a closed port."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

import pytest

from mulebot.bus import free_loopback_endpoint
from mulebot.services.supervisor.probe import ProbeFailedError, main, probe_foxglove, probe_http
from tests.zenoh_fixtures import REPO, python_env, stop_process

pytestmark = pytest.mark.integration
ROBOT = "mule7"


@contextmanager
def _tool(router: str, name: str, port: str, banner: str) -> Iterator[str]:
    """``mulebot <name> --host 127.0.0.1 --port <port>``; yields the URL of its banner line, once it listens."""
    command = [sys.executable, "-m", "mulebot.cli", name, "--connect", router, "--robot", ROBOT,
               "--host", "127.0.0.1", "--port", port]  # fmt: skip
    with tempfile.TemporaryFile() as log:
        process = subprocess.Popen(command, cwd=REPO, env=python_env(), stdout=subprocess.PIPE, stderr=log)
        try:
            assert process.stdout is not None
            line = ""
            for _ in range(100):  # viser prints its own banner first
                line = process.stdout.readline().decode()
                if line.startswith(banner) or not line:
                    break
            assert line.startswith(banner), f"mulebot {name} did not start (exit {process.poll()}): {line!r}"
            yield line.split()[2]
        finally:
            assert stop_process(process) == 0


@pytest.fixture(scope="module")
def servers(router: str) -> Iterator[tuple[str, str]]:
    """The bridge's ws:// URL and the console's http:// URL, both serving ROBOT."""
    bridge_port = free_loopback_endpoint().rsplit(":", 1)[1]
    console_port = free_loopback_endpoint().rsplit(":", 1)[1]
    with (
        _tool(router, "live", bridge_port, "mulebot live: ws://") as bridge,
        _tool(router, "console", console_port, "mulebot console: http://") as console,
    ):
        yield bridge, console


def test_the_bridge_passes_as_foxglove_for_its_robot_only(servers: tuple[str, str]) -> None:
    """The bridge's serverInfo names its robot; asked for another robot, the probe fails and says what it saw."""
    bridge, _ = servers
    assert probe_foxglove(bridge, ROBOT) == f"mulebot {ROBOT}"
    assert main(["foxglove", bridge, "--robot", ROBOT]) == 0
    with pytest.raises(ProbeFailedError, match="not the serverInfo of 'mulebot mule1'"):
        probe_foxglove(bridge, "mule1")


def test_the_console_passes_as_http_and_neither_passes_as_the_other(servers: tuple[str, str]) -> None:
    """The console answers its page; the bridge is no web page and the console no Foxglove server."""
    bridge, console = servers
    assert probe_http(console) == "text/html"
    assert main(["http", console]) == 0
    with pytest.raises(ProbeFailedError):
        probe_http(bridge.replace("ws://", "http://"))
    with pytest.raises(ProbeFailedError):
        probe_foxglove(console.replace("http://", "ws://"), ROBOT)


def test_a_closed_port_fails() -> None:
    """Nothing listening: both probes fail, and the command exits 1."""
    port = free_loopback_endpoint().rsplit(":", 1)[1]
    with pytest.raises(ProbeFailedError, match="no WebSocket handshake"):
        probe_foxglove(f"ws://127.0.0.1:{port}", ROBOT, timeout_s=2.0)
    with pytest.raises(ProbeFailedError, match="no answer"):
        probe_http(f"http://127.0.0.1:{port}/", timeout_s=2.0)
    assert main(["http", f"http://127.0.0.1:{port}/"]) == 1
