"""The ``zenoh`` command from PyPI's zenoh-cli asks the IK service for joint angles, as the README shows."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from mulebot.bus import ServiceContext, started_service
from mulebot.robot.kinematics import leg_ik
from mulebot.schemas.kinematics import IkLegReply
from mulebot.services.ik.node import setup
from tests.zenoh_fixtures import TokenWatch, service_args

pytestmark = pytest.mark.integration

ROBOT = "clitest"
REQUEST = '{"leg": "left_front", "foot": [0.1016, 0.1038, -0.16]}'
TIMEOUT_S = 30.0


def zenoh_command() -> str:
    """The ``zenoh`` executable next to this Python (the venv's), else on PATH."""
    beside = Path(sys.executable).with_name("zenoh")
    found = str(beside) if beside.is_file() else shutil.which("zenoh")
    if found is None:
        pytest.fail("the zenoh command (pip install zenoh-cli) is not installed")
    return found


def cli_get(endpoint: str, payload: str) -> subprocess.CompletedProcess[str]:
    """Run `zenoh ... get -s mulebot/ik/leg -v <payload> --decoder json` (client, scouting off) on `endpoint`."""
    command = [
        zenoh_command(), "--mode", "client", "--connect", endpoint, "--cfg", "scouting/multicast/enabled:false",
        "get", "-s", "mulebot/ik/leg", "-v", payload, "--decoder", "json",
    ]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S, check=False)


@pytest.fixture(scope="module")
def ik(router: str, tokens: TokenWatch) -> Iterator[ServiceContext]:
    """The IK service in this process on the module's router, ready."""
    with started_service("ik", service_args(router, "--robot", ROBOT), setup, follow_clock=False) as ctx:
        tokens.wait(f"mulebot/{ROBOT}/alive/ik", TIMEOUT_S)
        yield ctx


def test_zenoh_cli_gets_joint_angles(ik: ServiceContext, router: str) -> None:
    """zenoh get -s mulebot/ik/leg -v '<request>' prints the IkLegReply JSON with leg_ik's angles."""
    done = cli_get(router, REQUEST)
    assert done.returncode == 0, done.stderr
    reply = IkLegReply.model_validate_json(done.stdout.strip())
    assert reply.joints == leg_ik("left_front", (0.1016, 0.1038, -0.16)).joints()


def test_zenoh_cli_shows_the_error_reply(ik: ServiceContext, router: str) -> None:
    """An unreachable target prints nothing on stdout; the error reply (code 'unreachable') goes to stderr."""
    done = cli_get(router, json.dumps({"leg": "left_front", "foot": [0.1016, 0.1038, -1.0]}))
    assert done.stdout.strip() == ""
    assert '"error":"unreachable"' in done.stderr.replace(" ", "")
