"""The saved Foxglove layout (deploy/foxglove/mulebot-live-layout.json) names only what the live bridge serves."""

from __future__ import annotations

import json
import re
from typing import Any

from mulebot.apps.live.bridge import SERVICE_NAMES, TOPICS
from mulebot.apps.live.bridge_core import TWIST_TOPIC
from mulebot.schemas.base import StrictModel
from mulebot.schemas.commands import VelocityCommand
from mulebot.schemas.mission import MissionStage
from mulebot.schemas.state import BaseState
from tests.zenoh_fixtures import REPO

LAYOUT = REPO / "deploy" / "foxglove" / "mulebot-live-layout.json"
FIELDS: dict[str, type[StrictModel]] = {
    "/base": BaseState,
    "/cmd_velocity": VelocityCommand,
    "/mission/stage": MissionStage,
}


def _leaves(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def test_the_layout_opens_a_3d_panel_plots_and_the_teleop_panel() -> None:
    """Every pane of the mosaic has its config; there is a 3D, a plot and a teleop panel among them."""
    layout = json.loads(LAYOUT.read_text())
    leaves = _leaves(layout["layout"])
    assert sorted(leaves) == sorted(layout["configById"])
    assert {leaf.split("!")[0] for leaf in leaves} >= {"3D", "Plot", "Teleop"}


def test_the_layout_names_only_the_bridges_topics_fields_and_services() -> None:
    """The URDF layer reads /robot_description, the teleop publishes on /cmd_vel at a rate inside the dead man's
    timeout, each plotted path is a field of its channel's message, and the service call is the bridge's."""
    config = json.loads(LAYOUT.read_text())["configById"]
    (urdf,) = [layer for layer in config["3D!mulebot"]["layers"].values() if layer["layerId"] == "foxglove.Urdf"]
    assert urdf["sourceType"] == "topic" and urdf["topic"] == "/robot_description" in TOPICS
    assert config["Teleop!drive"]["topic"] == TWIST_TOPIC and config["Teleop!drive"]["publishRate"] > 1 / 0.5
    assert config["3D!mulebot"]["followTf"] == "base_link" and set(config["3D!mulebot"]["topics"]) <= set(TOPICS)
    for pane, settings in config.items():
        for path in settings.get("paths", []):
            match = re.fullmatch(r"(/[\w/]+)\.(\w+)(\[\d\])?", path["value"])
            assert match is not None, (pane, path)
            topic, field = match.group(1, 2)
            assert topic in TOPICS and field in FIELDS[topic].model_fields, (pane, path)
        if "topicPath" in settings:
            assert settings["topicPath"] in TOPICS
        if "serviceName" in settings:
            assert settings["serviceName"] in SERVICE_NAMES
