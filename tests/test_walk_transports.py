"""One chain, two transports: the same walk in process and through the stack in lock-step gives the same summary.

``mulebot walk --in-process`` runs the sim, gait and IK nodes on the in-memory bus; ``mulebot walk --sim-mode
lockstep`` runs them as separate processes through a router, the command stepping the sim over Zenoh. At the
same seed every field of the two summaries is equal, to the last digit: the nodes' code is the same, only the
transport differs.
"""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Any

import pytest

from tests.zenoh_fixtures import REPO, python_env

pytestmark = [pytest.mark.sim, pytest.mark.integration]

TROT = ("--gait", "trot", "--speed", "0.25", "--duration", "3")
CRAWL_TURNING_ON_ROUGH = (
    *("--gait", "walk", "--speed", "0.08", "--yaw-rate", "0.2"),
    *("--duration", "4", "--seed", "3", "--terrain", "rough:0.01:2"),
)
NOT_THE_WALK = ("command", "pacing", "wall_time_s")
"""What says how the walk ran, not what the robot did."""


def _walk(*flags: str) -> dict[str, Any]:
    command = [sys.executable, "-m", "mulebot.cli", "walk", "--json", *flags]
    done = subprocess.run(command, cwd=REPO, env=python_env(), capture_output=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr.decode()[-2000:]
    result: dict[str, Any] = json.loads(done.stdout)
    return result


@pytest.mark.parametrize("walk", [TROT, CRAWL_TURNING_ON_ROUGH], ids=["trot-flat", "crawl-turning-rough"])
def test_a_walk_in_process_and_through_the_stack_in_lockstep_give_the_same_summary(walk: tuple[str, ...]) -> None:
    in_process = _walk("--in-process", *walk)
    stack = _walk("--sim-mode", "lockstep", *walk)
    assert in_process["pacing"]["lockstep"] and stack["pacing"]["lockstep"]
    assert not in_process["pacing"]["real_time"] and not stack["pacing"]["real_time"]
    assert stack["pacing"]["ticks"] > 0 and stack["pacing"]["deadline_misses"] == 0  # every step had its answer
    assert in_process["command"]["in_process"] and not stack["command"]["in_process"]
    assert in_process["distance_m"] > 0.05  # the robot walked
    what_it_did = {k: v for k, v in in_process.items() if k not in NOT_THE_WALK}
    assert what_it_did == {k: v for k, v in stack.items() if k not in NOT_THE_WALK}


def test_in_process_refuses_the_stack_only_flags() -> None:
    command = [sys.executable, "-m", "mulebot.cli", "walk", "--in-process", "--sim-mode", "free"]
    done = subprocess.run(command, cwd=REPO, env=python_env(), capture_output=True, timeout=120, check=False)
    assert done.returncode != 0 and b"--in-process runs lock-step in this process" in done.stderr
