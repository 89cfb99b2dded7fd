"""A short recorded walk (``mulebot walk --record``, as ``make demo`` makes them), checked two ways.

* Validity: an independent reader (the ``mcap`` library's indexed ``make_reader``) opens it, and every
  message validates against its channel's JSON Schema (``foxglove.*`` channels: Foxglove's official ones).
* Replay: its state snapshots, replayed and remapped onto another robot id into a fresh FK service, give
  exactly the frame states the live FK service published, at the same stamps: the first snapshot of each
  50 Hz slot (the FK's default frame rate). The live FK answers the first snapshot *it received* in a slot;
  one the recorder took before the live FK's subscription was routed (at start-up) makes that slot's live frame
  a later one, or none, which the replay rightly does not reproduce, so the exact claim covers the slots whose
  live frame answers the slot's first recorded snapshot, and those must be nearly all.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import jsonschema
import pytest
import zenoh
from mcap.reader import make_reader

from mulebot.schemas.export import schema_for
from mulebot.schemas.foxglove import FrameTransforms, SceneUpdate
from mulebot.schemas.registry import STATE_FRAMES, STATE_SNAPSHOT, key_for
from mulebot.schemas.state import FrameStates, StateSnapshot
from mulebot.services.recorder.reader import iter_messages
from tests.zenoh_fixtures import REPO, TokenWatch, python_env, service_process

LIVE, REPLAYED = "mule1", "replayed"
FRAME_SLOT_NS = 20_000_000
"""The FK service's default --frames-rate-hz, 50: it answers the first snapshot of each 20 ms slot."""
WAIT_S = 120.0


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """A 3 s trot through the whole stack, recorded (with a sync wait: repeatable, not real time)."""
    path = tmp_path_factory.mktemp("walk") / "walk.mcap"
    command = [sys.executable, "-m", "mulebot.cli", "walk", "--gait", "trot", "--duration", "3", "--json",
               "--sync-wait-ms", "100", "--record", str(path)]  # fmt: skip
    subprocess.run(command, cwd=REPO, env=python_env(), capture_output=True, check=True, timeout=WAIT_S)
    yield path


def test_every_message_validates_against_its_channel_schema(recording: Path) -> None:
    """make_reader opens the file; every message validates; foxglove.* carry Foxglove's official schemas."""
    validators: dict[int, jsonschema.Draft202012Validator] = {}
    counts: dict[str, int] = {}
    with recording.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None  # finished and indexed
        registered = {s.name: s.data.decode() for s in summary.schemas.values()}
        for schema, channel, message in reader.iter_messages():
            assert schema is not None and schema.encoding == "jsonschema" and channel.message_encoding == "json"
            if channel.id not in validators:
                validators[channel.id] = jsonschema.Draft202012Validator(json.loads(schema.data))
            validators[channel.id].validate(json.loads(message.data))
            counts[schema.name] = counts.get(schema.name, 0) + 1
    for model in (FrameTransforms, SceneUpdate):
        name, official = schema_for(model)
        assert counts.get(name, 0) > 0 and registered[name] == official
    assert {"mulebot.JointState", "mulebot.BaseState", "mulebot.FootContacts", "mulebot.FrameStates"} <= set(counts)
    assert counts.get("mulebot.StateSnapshot", 0) > 0


def _live_frames(recording: Path) -> tuple[dict[int, object], int]:
    """The live FK's frames that answer their slot's first recorded snapshot, by stamp, and how many
    frame-rate slots the recorded snapshots fill."""
    live_key, snapshot_key = key_for(STATE_FRAMES, robot=LIVE), key_for(STATE_SNAPSHOT, robot=LIVE)
    live: dict[int, object] = {}
    first_of_slot: dict[int, int] = {}
    for message in iter_messages(recording):
        if message.key == live_key:
            frames = FrameStates.model_validate_json(message.payload)
            live[frames.stamp_ns] = frames.frames
        elif message.key == snapshot_key:
            stamp = StateSnapshot.model_validate_json(message.payload).stamp_ns
            first_of_slot[stamp // FRAME_SLOT_NS] = min(stamp, first_of_slot.get(stamp // FRAME_SLOT_NS, stamp))
    firsts = set(first_of_slot.values())
    return {stamp: frames for stamp, frames in live.items() if stamp in firsts}, len(first_of_slot)


@pytest.mark.integration
@pytest.mark.sim
def test_replayed_snapshots_reproduce_the_live_fk_frames(
    router: str, tokens: TokenWatch, zenoh_client: zenoh.Session, recording: Path
) -> None:
    """Every FrameStates from replayed snapshots equals the live one of the same stamp."""
    live, n_slots = _live_frames(recording)
    assert n_slots > 100 and len(live) > 0.9 * n_slots  # the live FK answered (nearly) every slot's first

    replayed: dict[int, object] = {}
    done = threading.Event()

    def on_frames(sample: zenoh.Sample) -> None:
        frames = FrameStates.model_validate_json(sample.payload.to_bytes())
        replayed[frames.stamp_ns] = frames.frames
        if len(replayed) >= n_slots:
            done.set()

    subscriber = zenoh_client.declare_subscriber(key_for(STATE_FRAMES, robot=REPLAYED), on_frames)
    try:
        with service_process("fk", router, tokens, robot=REPLAYED):
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "mulebot.cli",
                    "replay",
                    str(recording),
                    "--connect",
                    router,
                    "--include",
                    key_for(STATE_SNAPSHOT, robot=LIVE),
                    "--remap",
                    f"mulebot/{LIVE}/=mulebot/{REPLAYED}/",
                ],
                cwd=REPO,
                env=python_env(),
                capture_output=True,
                check=True,
                timeout=WAIT_S,
            )
            done.wait(WAIT_S)  # the event it needs; the bound only ends a failing run
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]
    assert len(replayed) == n_slots  # one frame state per replayed snapshot, none lost
    common = set(live) & set(replayed)
    assert len(common) == len(live)
    assert all(replayed[stamp] == live[stamp] for stamp in common)
