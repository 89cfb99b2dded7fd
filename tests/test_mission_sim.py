"""``mulebot deliver`` end to end in real pybullet, in place (no walking)."""

from __future__ import annotations

import json
import subprocess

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
    assert summary["grip"] == "friction" and stages["pick_up"]["rise_m"] >= 0.04
    assert stages["place_on_platform"]["error_m"] <= 0.03
    final = summary["parcel_final"]
    assert final["error_m"] <= 0.03 and final["tilt_rad"] <= 0.09
    assert b"pick_up: ok" in done.stderr
