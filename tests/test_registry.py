"""The key-expression registry, the generated doc table and the JSON-schema export."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

from mulebot.errors import ConfigError, UnknownNameError
from mulebot.robot.names import JOINT_GROUPS
from mulebot.schemas import ErrorReply, FrameTransforms, JointCommand, JointState, SceneUpdate, SimControlRequest
from mulebot.schemas import registry as reg
from mulebot.schemas.export import export_json_schemas, schema_for
from mulebot.schemas.health import SERVICES
from mulebot.schemas.topology import REPLAYERS, KeySpec

ROOT = Path(__file__).parents[1]
DOC = ROOT / "docs" / "keyexprs.md"
REGENERATE = "python -m mulebot.schemas.registry > docs/keyexprs.md"


def _concrete(spec: KeySpec, robot: str = "mule7") -> str:
    params = {"service": "gait"} if "<service>" in spec.pattern else {}
    return reg.key_for(spec.pattern, robot=robot, **params)


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, check=True)


def test_key_for_another_robot() -> None:
    """key_for fills in the robot id."""
    assert reg.key_for(reg.STATE_JOINTS, robot="mule7") == "mulebot/mule7/state/joints"
    assert reg.key_for(reg.ALIVE, robot="mule7", service="ik") == "mulebot/mule7/alive/ik"


def test_robot_ignored_by_robot_free_patterns() -> None:
    """Patterns without <robot> ignore the robot argument, so one call fits every pattern."""
    assert reg.key_for(reg.IK_LEG, robot="mule7") == reg.key_for(reg.IK_LEG) == "mulebot/ik/leg"


@pytest.mark.parametrize("spec", reg.all_specs(), ids=lambda s: s.pattern)
def test_every_pattern_resolves_for_mule7(spec: KeySpec) -> None:
    """Each pattern's concrete key for robot mule7 resolves back to that spec and its model."""
    key = _concrete(spec)
    assert reg.spec_for_key(key) is spec
    assert reg.model_for_key(key) is spec.model
    params = reg.match_key(key)[1]
    assert params.get("robot", "mule7") == "mule7"


def test_every_key_matches_one_pattern_only() -> None:
    """No concrete key matches two patterns (robot ids ik and fk are reserved for that)."""
    for spec in reg.all_specs():
        key = _concrete(spec)
        matching = [s for s in reg.all_specs() if reg._regex(s.pattern).fullmatch(key)]
        assert matching == [spec], key


def test_match_key_returns_placeholder_values() -> None:
    """match_key gives the robot id and the service of a liveliness key."""
    spec, params = reg.match_key("mulebot/mule-2/alive/recorder")
    assert spec.pattern == reg.ALIVE and params == {"robot": "mule-2", "service": "recorder"}


def test_unknown_key_lists_close_patterns() -> None:
    """An unregistered key raises UnknownNameError naming the closest patterns."""
    with pytest.raises(UnknownNameError) as exc:
        reg.spec_for_key("mulebot/mule7/state/joint")
    assert reg.STATE_JOINTS in str(exc.value)
    assert reg.STATE_JOINTS in exc.value.details["close"]


@pytest.mark.parametrize("key", ["mulebot/mule7/**", "mulebot/*/state/joints", "mulebot/ik/state/joints", ""])
def test_selectors_and_reserved_ids_are_not_concrete_keys(key: str) -> None:
    """Wildcards, a reserved robot id and the empty key resolve to no spec."""
    with pytest.raises(UnknownNameError):
        reg.spec_for_key(key)


@pytest.mark.parametrize("robot", ["Mule7", "mule 7", "a/b", "*", "**", "ik", "fk", "", "-x"])
def test_key_for_rejects_bad_robot_ids(robot: str) -> None:
    """Robot ids must be one clean key segment and not a reserved word."""
    with pytest.raises(ConfigError):
        reg.key_for(reg.STATE_JOINTS, robot=robot)


def test_key_for_rejects_bad_arguments() -> None:
    """key_for rejects unregistered patterns, a missing robot, stray and unknown parameters."""
    with pytest.raises(UnknownNameError, match="state/joints"):
        reg.key_for("mulebot/<robot>/state/joint", robot="mule7")
    with pytest.raises(ConfigError):
        reg.key_for(reg.STATE_JOINTS)
    with pytest.raises(ConfigError):
        reg.key_for(reg.STATE_JOINTS, robot="mule7", leg="left_front")
    with pytest.raises(ConfigError):
        reg.key_for(reg.ALIVE, robot="mule7")
    with pytest.raises(UnknownNameError):
        reg.key_for(reg.ALIVE, robot="mule7", service="teleporter")


def test_liveliness_selector() -> None:
    """The liveliness selector covers every service of one robot."""
    assert reg.liveliness_selector("mule7") == "mulebot/mule7/alive/*"
    with pytest.raises(ConfigError):
        reg.liveliness_selector("mule/7")


def test_patterns_are_unique_and_services_known() -> None:
    """Patterns are unique, and publishers and subscribers are known services."""
    patterns = [s.pattern for s in reg.all_specs()]
    assert len(patterns) == len(set(patterns))
    for spec in reg.all_specs():
        assert spec.publishers and spec.subscribers
        assert set(spec.publishers + spec.subscribers) <= set(SERVICES)


def test_key_spec_rejects_bad_entries() -> None:
    """A spec with an unknown service, an unknown placeholder or a query without reply is refused."""
    with pytest.raises(ConfigError):
        KeySpec("mulebot/<robot>/x", JointState, "pub", ("teleporter",), ("sim",), "d")  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        KeySpec("mulebot/<leg>/x", JointState, "pub", ("sim",), ("gait",), "d")
    with pytest.raises(ConfigError):
        KeySpec("mulebot/<robot>/x", SimControlRequest, "query", ("sim",), ("client",), "d")


def test_queries_have_reply_and_error_models() -> None:
    """Every query names its reply model, and errors on any query are ErrorReply."""
    for spec in reg.all_specs():
        assert (spec.reply_model is not None) == (spec.kind == "query")
        assert spec.error_model is (ErrorReply if spec.kind == "query" else None)


def test_the_recorder_is_on_every_publication_and_a_replayer_on_none() -> None:
    """The recorder (it subscribes mulebot/**) is a subscriber of every pub key; no pub key lists a replayer: it
    stands in for their publishers (what the nodes declare is checked in tests/test_topology_nodes.py)."""
    assert REPLAYERS == ("replay",)
    for spec in reg.all_specs():
        assert ("recorder" in spec.subscribers) == (spec.kind == "pub"), spec.pattern
        if spec.kind == "pub":
            assert not set(REPLAYERS) & set(spec.publishers + spec.subscribers), spec.pattern


def test_one_joint_command_key_per_group() -> None:
    """Each joint group has its own command key carrying JointCommand."""
    assert set(reg.CMD_JOINTS) == set(JOINT_GROUPS)
    for group, pattern in reg.CMD_JOINTS.items():
        spec = reg.spec_for_key(reg.key_for(pattern, robot="mule7"))
        assert spec.model is JointCommand and pattern.endswith(group)


def test_foxglove_channels_carry_official_schema() -> None:
    """The viz channels register Foxglove's names and Foxglove's official schema text."""
    tf = reg.spec_for_key("mulebot/mule7/viz/tf")
    scene = reg.spec_for_key("mulebot/mule7/viz/scene")
    assert (tf.schema_name, scene.schema_name) == ("foxglove.FrameTransforms", "foxglove.SceneUpdate")
    golden = ROOT / "tests" / "golden_foxglove"
    assert schema_for(FrameTransforms) == ("foxglove.FrameTransforms", (golden / "FrameTransforms.json").read_text())
    assert schema_for(SceneUpdate) == ("foxglove.SceneUpdate", (golden / "SceneUpdate.json").read_text())


def test_schema_names_of_our_models() -> None:
    """Our models register as mulebot.<Model>."""
    assert schema_for(JointState)[0] == "mulebot.JointState"
    assert reg.spec_for_key("mulebot/mule7/state/joints").schema_name == "mulebot.JointState"


def test_every_registered_model_exports_a_schema(tmp_path: Path) -> None:
    """export_json_schemas writes one valid JSON schema per registered model, ErrorReply included."""
    paths = export_json_schemas(tmp_path / "out")
    models = reg.all_models()
    assert ErrorReply in models
    assert sorted(p.name for p in paths) == sorted(f"{m.__name__}.json" for m in models)
    for path in paths:
        schema = json.loads(path.read_text("utf-8"))
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["title"] in (path.stem, f"foxglove.{path.stem}")


def test_export_command_runs(tmp_path: Path) -> None:
    """`python -m mulebot.schemas.export OUT_DIR` writes the schemas and prints their paths."""
    out = _run("-m", "mulebot.schemas.export", str(tmp_path))
    assert len(out.stdout.splitlines()) == len(reg.all_models())


def test_markdown_table_has_a_row_per_spec() -> None:
    """The table has a header, a rule and one row per pattern."""
    lines = reg.markdown_table().splitlines()
    assert len(lines) == 2 + len(reg.all_specs())
    assert all(f"`{s.pattern}`" in line for s, line in zip(reg.all_specs(), lines[2:], strict=True))


def test_docs_keyexprs_up_to_date() -> None:
    """docs/keyexprs.md is what the registry generates."""
    assert DOC.read_text("utf-8") == reg.render_doc(), f"docs/keyexprs.md is stale; run: {REGENERATE}"


def test_registry_command_prints_the_doc() -> None:
    """`python -m mulebot.schemas.registry` prints exactly the doc, with nothing on stderr."""
    out = _run("-m", "mulebot.schemas.registry")
    assert out.stdout == reg.render_doc() and out.stderr == ""
