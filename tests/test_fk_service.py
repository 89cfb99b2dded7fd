"""The FK service over real Zenoh: the query agrees with frames_in_base, bad requests get typed errors, and
the sim's snapshots stream into frame states with the same stamp, at the frame rate's grid of stamps."""

from __future__ import annotations

import argparse
import queue
from collections.abc import Iterator

import numpy as np
import pytest
import zenoh

from mulebot.bus import ServiceContext, query_json, started_service
from mulebot.bus.rate import StampRate
from mulebot.errors import ConfigError, ServiceError
from mulebot.robot.kinematics import frames_in_base
from mulebot.robot.names import ARM_JOINTS, GRIPPER_JOINTS, LEG_JOINTS
from mulebot.schemas.kinematics import FkReply
from mulebot.schemas.registry import FK, STATE_FRAMES, STATE_SNAPSHOT, key_for
from mulebot.schemas.state import FrameStates
from mulebot.services.fk.node import build_setup, configure
from tests.state_samples import snapshot
from tests.zenoh_fixtures import TokenWatch, poll_until

pytestmark = pytest.mark.integration

ROBOT = "fktest"
EXACT = 1e-12
WAIT_S = 60.0


TICK_NS = 4_000_000  # the sim's default state period


def _fk_args(router: str, *extra: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure(parser)
    return parser.parse_args(["--connect", router, "--robot", ROBOT, *extra])


@pytest.fixture(scope="module")
def fk(router: str, tokens: TokenWatch) -> Iterator[ServiceContext]:
    """The FK service running in this process, connected to the module's router, ready."""
    args = _fk_args(router)
    with started_service("fk", args, build_setup(args), follow_clock=False) as ctx:
        tokens.wait(f"mulebot/{ROBOT}/alive/fk", WAIT_S)
        yield ctx


def _joints(rng: np.random.Generator) -> dict[str, float]:
    return {name: float(rng.uniform(-1.0, 1.0)) for name in LEG_JOINTS + ARM_JOINTS}


def test_fk_query_agrees_with_frames_in_base(fk: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """For seeded random joints, every frame's position and quaternion equal frames_in_base's within 1e-12."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        joints = _joints(rng)
        reply = query_json(zenoh_client, FK, {"joints": joints}, reply_model=FkReply)
        local = frames_in_base(joints)
        assert reply.frames.keys() == local.keys()
        for frame, (position_m, orientation_xyzw) in local.items():
            pose = reply.frames[frame]
            assert np.abs(np.subtract(pose.position_m, position_m)).max() <= EXACT
            assert np.abs(np.subtract(pose.orientation_xyzw, orientation_xyzw)).max() <= EXACT


def test_fk_of_one_limb_gives_its_frame_only(fk: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """Joints of one leg (and a gripper) give only that leg's foot frame."""
    joints = {"right_front_hip": 0.3, "right_front_knee": 0.7, GRIPPER_JOINTS[0]: 0.01}
    reply = query_json(zenoh_client, FK, {"joints": joints}, reply_model=FkReply)
    assert list(reply.frames) == ["right_front_foot"]


@pytest.mark.parametrize(
    ("payload", "code"),
    [
        (b"not json", "invalid_json"),
        (b'{"joints": {"tail": 1.0}}', "invalid_request"),
        (b'{"joints": {"left_front_hip": NaN, "left_front_knee": 0.0}}', "invalid_request"),
        (b'{"joints": {}}', "invalid_request"),
        (b'{"joints": {"left_front_hip": 0.1}}', "kinematics_error"),
    ],
)
def test_bad_fk_requests_get_typed_error_replies(
    fk: ServiceContext, zenoh_client: zenoh.Session, payload: bytes, code: str
) -> None:
    """Malformed JSON, unknown joints, NaN, no joints and a half-given limb each get their error code."""
    with pytest.raises(ServiceError) as caught:
        query_json(zenoh_client, FK, payload)
    assert caught.value.details["reply"]["error"] == code


def test_snapshots_stream_into_frame_states(fk: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """A snapshot on state/snapshot gives FrameStates on state/frames with its stamp and the FK poses of its
    joints."""
    frames: queue.Queue[FrameStates] = queue.Queue()
    subscriber = zenoh_client.declare_subscriber(
        f"mulebot/{ROBOT}/state/frames", lambda s: frames.put(FrameStates.model_validate_json(s.payload.to_bytes()))
    )
    try:
        assert poll_until(lambda: fk.matched(STATE_FRAMES), WAIT_S)
        joints = _joints(np.random.default_rng(6))
        zenoh_client.put(key_for(STATE_SNAPSHOT, robot=ROBOT), snapshot(987_654_321, joints).model_dump_json())
        got = frames.get(timeout=WAIT_S)
        assert got.stamp_ns == 987_654_321
        local = frames_in_base(joints)
        assert got.frames.keys() == local.keys()
        assert all(np.abs(np.subtract(got.frames[f].position_m, p)).max() <= EXACT for f, (p, _q) in local.items())
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]


def test_frame_rate_takes_the_first_state_of_each_slot() -> None:
    """At 50 Hz, 250 Hz stamps give one frame state in five, on the 20 ms grid, wherever the stream starts."""
    stamps = [i * TICK_NS for i in range(250)]
    grid = [t for t in stamps if t % 20_000_000 == 0]
    rate = StampRate(50.0)
    assert [t for t in stamps if rate.due(t)] == grid
    late = StampRate(50.0)
    replayed = [t for t in stamps[7:] if late.due(t)]  # the same stream again, from its 8th state
    assert replayed == [stamps[7], *(t for t in grid if t > stamps[7])]
    assert rate.would(grid[-1] + 20_000_000) and rate.would(grid[-1] + 20_000_000)  # would() remembers nothing
    assert not rate.would(grid[-1] + TICK_NS)
    every = StampRate(0.0)
    assert all(every.due(t) for t in (5, 5, 5))  # 0: every state, repeats included
    with pytest.raises(ConfigError):
        StampRate(-1.0)


def test_snapshots_stream_into_frame_states_at_the_rate_grid(
    router: str, tokens: TokenWatch, zenoh_client: zenoh.Session
) -> None:
    """At 50 Hz the FK answers the first snapshot of each 20 ms slot of stamps, wherever the stream starts.
    (That nothing is read while nothing matches is the context's filter, tested in test_bus_hot_paths.py.)"""
    robot = "fkrate"
    args = _fk_args(router, "--robot", robot, "--frames-rate-hz", "50")
    snapshot_key = key_for(STATE_SNAPSHOT, robot=robot)
    got: list[int] = []
    with started_service("fk", args, build_setup(args), follow_clock=False) as ctx:
        tokens.wait(f"mulebot/{robot}/alive/fk", WAIT_S)
        subscriber = zenoh_client.declare_subscriber(
            key_for(STATE_FRAMES, robot=robot),
            lambda s: got.append(FrameStates.model_validate_json(s.payload.to_bytes()).stamp_ns),
        )
        try:
            assert poll_until(lambda: ctx.matched(STATE_FRAMES), WAIT_S)
            joints = _joints(np.random.default_rng(7))
            start = 10_000 * 20_000_000 + 2 * TICK_NS  # mid-slot: the grid, not the first stamp, sets the picks
            sent = [start + i * TICK_NS for i in range(25)]
            for stamp in sent:
                zenoh_client.put(snapshot_key, snapshot(stamp, joints).model_dump_json())
            expected = [sent[0], *(t for t in sent[1:] if t % 20_000_000 == 0)]
            assert poll_until(lambda: len(got) >= len(expected), WAIT_S)
            zenoh_client.put(snapshot_key, b'{"stamp_ns": -1}')
            assert poll_until(lambda: ctx.counters[f"invalid:{snapshot_key}"] == 1, WAIT_S)  # all handled by now
        finally:
            subscriber.undeclare()  # type: ignore[no-untyped-call]
    assert got == expected
