"""The viz service as a process, fed by the sim service over Zenoh: transforms for every link, and scene
entities for the terrain, the support polygon and a spawned parcel, all valid Foxglove messages; and in
process, that it reads nothing while nobody subscribes to what it draws."""

from __future__ import annotations

import argparse
import json
import threading

import jsonschema
import pytest
import zenoh

from mulebot.bus import query_json, started_service
from mulebot.robot.model import build_model
from mulebot.schemas.export import schema_for
from mulebot.schemas.foxglove import FrameTransforms, SceneUpdate
from mulebot.schemas.registry import SIM_CONTROL, STATE_JOINTS, VIZ_SCENE, VIZ_TF, key_for
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.services.viz.node import build_setup, configure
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


def test_viz_reads_nothing_until_someone_subscribes_then_sends_the_terrain(
    router: str, tokens: TokenWatch, zenoh_client: zenoh.Session
) -> None:
    """Unmatched, the viz drops joint states unread (an invalid one is not even counted); the first subscriber
    of viz/scene gets the terrain entity, and then joint states are read again."""
    robot = "vizidle"
    parser = argparse.ArgumentParser()
    configure(parser)
    args = parser.parse_args(["--connect", router, "--robot", robot])
    joints_key = key_for(STATE_JOINTS, robot=robot)
    scenes: list[SceneUpdate] = []
    with started_service("viz", args, build_setup(args)) as ctx:
        tokens.wait(f"mulebot/{robot}/alive/viz", WAIT_S)
        zenoh_client.put(joints_key, b'{"stamp_ns": -1}')
        subscriber = zenoh_client.declare_subscriber(
            key_for(VIZ_SCENE, robot=robot),
            lambda s: scenes.append(SceneUpdate.model_validate_json(s.payload.to_bytes())),
        )
        try:
            assert poll_until(lambda: bool(scenes), WAIT_S)
            assert scenes[0].entities[0].id == "terrain"
            assert ctx.counters[f"invalid:{joints_key}"] == 0  # dropped unread while nobody subscribed
            zenoh_client.put(joints_key, b'{"stamp_ns": -1}')
            assert poll_until(lambda: ctx.counters[f"invalid:{joints_key}"] == 1, WAIT_S)
        finally:
            subscriber.undeclare()  # type: ignore[no-untyped-call]
