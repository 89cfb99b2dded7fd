"""A replayed session drives the FK service exactly as the live session did.

A short recorded walk (``mulebot walk --record``, which runs the FK service live) is replayed, its joint
states only and remapped onto another robot id, into a fresh FK service; every frame-state message the
replay produces equals the one the live FK service published for the same stamp.
"""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import zenoh

from schemas.registry import STATE_FRAMES, STATE_JOINTS, key_for
from schemas.state import FrameStates
from services.recorder.reader import iter_messages
from tests.zenoh_fixtures import REPO, TokenWatch, python_env, service_process

LIVE, REPLAYED = "mule1", "replayed"
WAIT_S = 120.0


def test_replayed_joint_states_reproduce_the_live_fk_frames(
    router: str, tokens: TokenWatch, zenoh_client: zenoh.Session, tmp_path: Path
) -> None:
    """Every FrameStates from replayed joint states equals the live one of the same stamp."""
    recording = tmp_path / "walk.mcap"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "mulebot.cli",
            "walk",
            "--gait",
            "trot",
            "--duration",
            "3",
            "--json",
            "--record",
            str(recording),
        ],
        cwd=REPO,
        env=python_env(),
        capture_output=True,
        check=True,
        timeout=WAIT_S,
    )
    live_key, joints_key = key_for(STATE_FRAMES, robot=LIVE), key_for(STATE_JOINTS, robot=LIVE)
    live = {}
    n_joints = 0
    for message in iter_messages(recording):
        if message.key == live_key:
            frames = FrameStates.model_validate_json(message.payload)
            live[frames.stamp_ns] = frames.frames
        n_joints += message.key == joints_key
    assert n_joints > 500 and len(live) > 0.9 * n_joints  # the live FK answered (nearly) every joint state

    replayed: dict[int, object] = {}
    done = threading.Event()

    def on_frames(sample: zenoh.Sample) -> None:
        frames = FrameStates.model_validate_json(sample.payload.to_bytes())
        replayed[frames.stamp_ns] = frames.frames
        if len(replayed) >= n_joints:
            done.set()

    subscriber = zenoh_client.declare_subscriber(key_for(STATE_FRAMES, robot=REPLAYED), on_frames)
    try:
        with service_process("services.fk", router, tokens, "fk", robot=REPLAYED):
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
                    joints_key,
                    "--remap",
                    f"mulebot/{LIVE}/=mulebot/{REPLAYED}/",
                ],
                cwd=REPO,
                env=python_env(),
                capture_output=True,
                check=True,
                timeout=WAIT_S,
            )
            done.wait(10.0)
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]
    assert len(replayed) == n_joints  # one frame state per replayed joint state, none lost
    common = set(live) & set(replayed)
    assert len(common) == len(live)
    assert all(replayed[stamp] == live[stamp] for stamp in common)
