"""``mulebot deliver --in-process --record FILE``: the recorder node on the in-memory bus writes the whole mission,
stamped in sim time; read back with mcap's own reader."""

from __future__ import annotations

import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from mulebot.schemas.registry import model_for_key
from tests.zenoh_fixtures import IN_PLACE_DELIVERY, REPO, python_env

pytestmark = pytest.mark.sim

ROBOT = "mulebot/mule1/"


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """One in-place mission (seed 0, no walk) recorded to a file; its path and the JSON summary."""
    path = tmp_path_factory.mktemp("deliver") / "mission.mcap"
    command = list(IN_PLACE_DELIVERY)
    done = subprocess.run(
        [*command, "--record", str(path)], cwd=REPO, env=python_env(), capture_output=True, timeout=300, check=False
    )
    summary = json.loads(done.stdout)
    assert summary["recording"] == str(path), done.stderr
    return path, summary


def _read(path: Path) -> tuple[dict[str, str], dict[str, list[tuple[int, dict[str, Any]]]]]:
    """Schema name per channel and (log time, decoded JSON) per channel, from mcap's indexed reader."""
    schemas: dict[str, str] = {}
    messages: dict[str, list[tuple[int, dict[str, Any]]]] = defaultdict(list)
    with path.open("rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            assert schema is not None and channel.message_encoding == "json"
            schemas[channel.topic] = schema.name
            messages[channel.topic].append((message.log_time, json.loads(message.data)))
    return schemas, messages


def test_recording_holds_state_commands_and_stages(recording: tuple[Path, dict[str, Any]]) -> None:
    """Every state and command channel is there with the registry's schema, stamped in sim time; stages in order."""
    path, summary = recording
    schemas, messages = _read(path)
    assert schemas[ROBOT + "mission/stage"] == model_for_key(ROBOT + "mission/stage").schema_name()
    for suffix in ("state/base", "state/joints", "state/contacts", "state/objects"):
        key = ROBOT + suffix
        assert schemas[key] == model_for_key(key).schema_name()
        stamps = [t for t, _ in messages[key]]
        assert stamps == sorted(stamps) and len(stamps) > 1000  # 250 Hz over ~28 s of sim time
        assert all(t == m["stamp_ns"] for t, m in messages[key])
    for group in ("arms", "grippers"):
        commands = messages[ROBOT + f"cmd/joints/{group}"]
        assert commands and {m["group"] for _, m in commands} == {group}
    events = [(m["stage"], m["event"]) for _, m in messages[ROBOT + "mission/stage"]]
    expected = [(s["stage"], e) for s in summary["stages"] for e in ("start", s["outcome"])]
    assert events == expected and ("walk", "skipped") in events
    stage_stamps = [t for t, _ in messages[ROBOT + "mission/stage"]]
    elapsed_s = (stage_stamps[-1] - stage_stamps[0]) / 1e9
    assert elapsed_s == pytest.approx(sum(s["duration_s"] for s in summary["stages"]), abs=0.01)  # sim time
    for suffix in ("cmd/arms/goal", "state/arms/status", "mission/result"):
        assert messages[ROBOT + suffix], suffix  # the mission node's goals, the arms node's answers, the end


def test_parcel_rises_in_state_objects_during_the_pick_up(recording: tuple[Path, dict[str, Any]]) -> None:
    """Between pick_up's start and end the recorded parcel pose lifts off the ground and stays upright."""
    path, summary = recording
    _, messages = _read(path)
    stages = {(m["stage"], m["event"]): t for t, m in messages[ROBOT + "mission/stage"]}
    start, end = stages[("pick_up", "start")], stages[("pick_up", "ok")]
    heights = [m["objects"]["parcel_0"]["position_m"][2] for t, m in messages[ROBOT + "state/objects"] if start <= t]
    during = heights[: sum(1 for t, _ in messages[ROBOT + "state/objects"] if start <= t <= end)]
    resting = summary["scenario"]["parcel_size_m"][2] / 2
    assert abs(during[0] - resting) < 0.005
    assert during[-1] - during[0] >= 0.04  # the pick-up's own rise check asks for 2 cm


def test_mulebot_info_reads_the_recording(recording: tuple[Path, dict[str, Any]]) -> None:
    """``mulebot info --json`` describes the finished file: state, commands, stages and the viz channels."""
    path, _ = recording
    done = subprocess.run(
        [sys.executable, "-m", "mulebot.cli", "info", "--json", str(path)],
        cwd=REPO,
        env=python_env(),
        capture_output=True,
        timeout=120,
        check=True,
    )
    info = json.loads(done.stdout)
    keys = {c["key"]: c for c in info["channels"]}
    assert info["finished"] is True
    assert {ROBOT + "state/objects", ROBOT + "cmd/joints/arms", ROBOT + "mission/stage"} <= set(keys)
    assert keys[ROBOT + "viz/tf"]["schema_name"] == "foxglove.FrameTransforms"
    assert keys[ROBOT + "viz/scene"]["schema_name"] == "foxglove.SceneUpdate"
    assert keys[ROBOT + "mission/stage"]["messages"] == 2 * 6
