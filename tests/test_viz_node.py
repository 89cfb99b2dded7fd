"""The viz service as a process, fed by the sim service over Zenoh: transforms for every link, and scene
entities for the terrain, the support polygon and a spawned parcel, all valid Foxglove messages; and in
process, that a late subscriber gets the terrain at once and the transforms come at their rate of stamps."""

from __future__ import annotations

import argparse
import json
import threading

import jsonschema
import pytest
import zenoh

from mulebot.bus import query_json, started_service
from mulebot.robot.model import build_model
from mulebot.robot.names import ALL_JOINTS
from mulebot.schemas.export import schema_for
from mulebot.schemas.foxglove import FrameTransforms, SceneUpdate
from mulebot.schemas.registry import SIM_CONTROL, STATE_SNAPSHOT, VIZ_SCENE, VIZ_TF, key_for
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.services.viz.node import build_setup, configure
from tests.state_samples import snapshot
from tests.zenoh_fixtures import TokenWatch, poll_until, service_process

pytestmark = pytest.mark.integration

ROBOT = "viztest"
WAIT_S = 30.0


def test_viz_draws_the_robot_terrain_support_and_parcels(
    router: str, tokens: TokenWatch, zenoh_client: zenoh.Session
) -> None:
    """sim + viz processes: FrameTransforms cover every joint; SceneUpdates hold terrain, support and parcels."""
    tf: list[FrameTransforms] = []
    entities: dict[str, SceneUpdate] = {}
    seen = threading.Event()

    def on_scene(sample: zenoh.Sample) -> None:
        update = SceneUpdate.model_validate_json(sample.payload.to_bytes())
        for entity in update.entities:
            entities[entity.id] = update
        if {"terrain", "support", "parcels"} <= set(entities) and tf:
            seen.set()

    subscribers = [
        zenoh_client.declare_subscriber(key_for(VIZ_SCENE, robot=ROBOT), on_scene),
        zenoh_client.declare_subscriber(
            key_for(VIZ_TF, robot=ROBOT),
            lambda s: tf.append(FrameTransforms.model_validate_json(s.payload.to_bytes())),
        ),
    ]
    sim_flags = ["--sim-mode", "lockstep", "--log-level", "warning"]
    try:
        with (
            service_process("sim", router, tokens, sim_flags, robot=ROBOT),
            service_process("viz", router, tokens, ["--log-level", "warning"], robot=ROBOT),
        ):
            control = key_for(SIM_CONTROL, robot=ROBOT)
            spawn = SimControlRequest(
                op="spawn_parcel",
                parcel_size_m=(0.1, 0.2, 0.12),
                parcel_mass_kg=0.5,
                parcel_position_m=(0.4, 0.0, 0.07),
            )
            assert query_json(zenoh_client, control, spawn, reply_model=SimControlReply).ok
            for _ in range(50):  # bounded: 50 x 0.2 s of sim time
                query_json(zenoh_client, control, SimControlRequest(op="step", steps=200), reply_model=SimControlReply)
                if seen.wait(0.1):
                    break
    finally:
        for subscriber in subscribers:
            subscriber.undeclare()  # type: ignore[no-untyped-call]
    assert seen.is_set(), f"scene entities seen: {sorted(entities)}; transforms: {len(tf)}"
    assert len(tf[-1].transforms) == len(build_model().joints) + 1  # every joint, plus world -> base_link
    for message in (tf[-1], *entities.values()):
        _, official = schema_for(type(message))
        jsonschema.validate(json.loads(message.model_dump_json()), json.loads(official))
    parcels = next(e for e in entities["parcels"].entities if e.id == "parcels")
    assert len(parcels.cubes) == 1 and parcels.cubes[0].size.y == 0.2


def test_a_late_scene_subscriber_gets_the_terrain_and_tf_comes_on_the_stamp_grid(
    router: str, tokens: TokenWatch, zenoh_client: zenoh.Session
) -> None:
    """The first subscriber of viz/scene gets the terrain entity (no sim running); snapshots at 250 Hz of stamps
    give viz/tf at 30 Hz, the first snapshot of each 1/30 s slot. (That nothing is read while nothing
    matches is the context's filter, tested in test_bus_hot_paths.py: unmatched, there is nothing to observe.)"""
    robot = "vizlate"
    parser = argparse.ArgumentParser()
    configure(parser)
    args = parser.parse_args(["--connect", router, "--robot", robot])
    scenes: list[SceneUpdate] = []
    tf_stamps: list[int] = []
    with started_service("viz", args, build_setup(args), follow_clock=False) as ctx:
        tokens.wait(f"mulebot/{robot}/alive/viz", WAIT_S)
        subscribers = [
            zenoh_client.declare_subscriber(
                key_for(VIZ_SCENE, robot=robot),
                lambda s: scenes.append(SceneUpdate.model_validate_json(s.payload.to_bytes())),
            ),
            zenoh_client.declare_subscriber(
                key_for(VIZ_TF, robot=robot),
                lambda s: tf_stamps.append(_stamp_ns(FrameTransforms.model_validate_json(s.payload.to_bytes()))),
            ),
        ]
        try:
            assert poll_until(lambda: bool(scenes), WAIT_S)
            assert scenes[0].entities[0].id == "terrain"
            assert poll_until(lambda: ctx.matched(VIZ_TF), WAIT_S)
            zero = dict.fromkeys(ALL_JOINTS, 0.0)
            sent = [1_000_000_000 + i * 4_000_000 for i in range(50)]
            for stamp in sent:
                zenoh_client.put(key_for(STATE_SNAPSHOT, robot=robot), snapshot(stamp, zero).model_dump_json())
            slot_ns = round(1e9 / 30)
            expected = [t for i, t in enumerate(sent) if i == 0 or t // slot_ns != sent[i - 1] // slot_ns]
            assert poll_until(lambda: len(tf_stamps) >= len(expected), WAIT_S)
        finally:
            for subscriber in subscribers:
                subscriber.undeclare()  # type: ignore[no-untyped-call]
    assert tf_stamps == expected


def _stamp_ns(message: FrameTransforms) -> int:
    stamp = message.transforms[0].timestamp
    return stamp.sec * 1_000_000_000 + stamp.nsec
