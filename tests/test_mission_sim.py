"""``mulebot deliver`` end to end in real pybullet, in place (no walking)."""

from __future__ import annotations

import json
import subprocess
from typing import Any

import pytest

from tests.zenoh_fixtures import IN_PLACE_DELIVERY, REPO, python_env

pytestmark = pytest.mark.sim


def test_in_place_delivery_command_reports_every_stage() -> None:
    """Seed 0 in place: every manipulation stage succeeds within 3 cm, upright; the walk is skipped, so exit 1."""
    command = list(IN_PLACE_DELIVERY)
    done = subprocess.run(command, cwd=REPO, env=python_env(), capture_output=True, timeout=300, check=False)
    summary = json.loads(done.stdout)
    stages = {s["stage"]: s for s in summary["stages"]}
    assert done.returncode == 1 and summary["success"] is False
    for name in ("spawn", "pick_up", "place_on_platform", "take_off", "set_down"):
        assert stages[name]["success"], stages[name]
    assert stages["walk"]["outcome"] == "skipped"
    assert summary["transport"] == "in_process" and stages["pick_up"]["rise_m"] >= 0.04
    assert stages["place_on_platform"]["error_m"] <= 0.03
    final = summary["parcel_final"]
    assert final["error_m"] <= 0.03 and final["tilt_rad"] <= 0.09
    assert b"pick_up: ok" in done.stderr


def _without_wall_time(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in summary.items() if k not in ("wall_s", "real_time_factor", "mission_id")}


def test_the_in_process_delivery_is_the_nodes_on_the_in_memory_bus_and_repeats_exactly() -> None:
    """In process, the mission node itself (its request handling, stages and result message) drives the sim,
    gait, IK and arms nodes' own code on the in-memory bus, lock-step: the same seed twice gives the same
    summary, to the last digit."""
    from mulebot.apps.delivery.in_process import deliver_in_process
    from mulebot.apps.lockstep import LockstepStack
    from mulebot.schemas.mission import DeliverRequest
    from mulebot.services.mission.node import MissionNode

    summaries = []
    stages: list[str] = []
    for _ in range(2):
        with LockstepStack("repeat") as stack:
            assert type(stack.mission) is MissionNode  # the service's node, not a runner of its own
            summaries.append(deliver_in_process(stack, DeliverRequest(seed=0, gait=None), stages.append))
    first, second = (_without_wall_time(s) for s in summaries)
    assert first == second
    assert all(s["success"] for s in first["stages"] if s["stage"] != "walk"), first
    assert any(line.endswith("pick_up: ok") for line in stages)  # the stage stream, as a client sees it
