"""The bridge's JSON channel schemas in the subset Foxglove's and Lichtblick's reader takes: pydantic's own use
``$ref``, optional unions, tuples and dicts, which that reader refuses; the rewrite keeps every field, and the
layout's plotted paths resolve in it."""

from __future__ import annotations

import json

import pytest

from mulebot.apps.live.json_schema import Schema, foxglove_readable, unreadable_fields
from mulebot.schemas.base import StrictModel
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.export import schema_for
from mulebot.schemas.mission import MissionResult, MissionStage
from mulebot.schemas.state import BaseState, FootContacts, JointState
from tests.test_live_layout import LAYOUT

MODELS: tuple[type[StrictModel], ...] = (
    JointState,
    BaseState,
    FootContacts,
    GaitCommand,
    VelocityCommand,
    MissionStage,
    MissionResult,
)
"""The models of the bridge's JSON channels."""


def _schema(model: type[StrictModel]) -> Schema:
    schema: Schema = json.loads(schema_for(model)[1])
    return schema


def test_the_reader_refuses_pydantics_own_schemas() -> None:
    """The check can fail: the state and mission schemas as pydantic writes them have fields the reader refuses."""
    refused = {model.__name__ for model in MODELS if unreadable_fields(_schema(model))}
    assert refused >= {"BaseState", "JointState", "FootContacts", "MissionStage", "MissionResult"}, refused


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.__name__)
def test_every_channel_schema_is_readable_and_keeps_every_field(model: type[StrictModel]) -> None:
    """After the rewrite the reader takes the whole schema, with the same top-level fields and their types."""
    original, readable = _schema(model), foxglove_readable(_schema(model))
    assert unreadable_fields(readable) == []
    assert set(readable["properties"]) == set(original["properties"])


def _field(schema: Schema, path: str) -> Schema:
    """The field a message path like ``linear_velocity_m_s[0]`` or ``position_rad.left_front_hip`` names."""
    for part in path.replace("[", ".[").split("."):
        schema = schema["items"] if part.startswith("[") else schema["properties"][part]
    return schema


def test_the_layouts_plotted_paths_and_the_joints_resolve_to_numbers() -> None:
    """Each plotted ``/base`` path of the saved layout, a joint's angle and a foot's force are numbers."""
    readable = foxglove_readable(_schema(BaseState))
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    paths = [
        p["value"].removeprefix("/base.")
        for config in layout["configById"].values()
        for p in config.get("paths", [])
        if p["value"].startswith("/base.")
    ]
    assert paths, "the layout plots nothing of /base"
    for path in paths:
        assert _field(readable, path)["type"] == "number", path
    assert _field(foxglove_readable(_schema(JointState)), "position_rad.left_front_hip")["type"] == "number"
    assert _field(foxglove_readable(_schema(FootContacts)), "feet.left_front.normal_force_n")["type"] == "number"


def test_an_optional_field_and_a_dict_of_any_keys_become_readable() -> None:
    """``error: str | None`` reads as a string; ``summary``, a dict of any keys, as an object with no fields."""
    assert foxglove_readable(_schema(MissionStage))["properties"]["error"]["type"] == "string"
    summary = foxglove_readable(_schema(MissionResult))["properties"]["summary"]
    assert summary["type"] == "object" and summary["properties"] == {}
