"""The gait service over real Zenoh (router in the test process), and one closed-loop walk through the stack."""

from __future__ import annotations

import argparse
import itertools
import json
import queue
import subprocess
import sys
from collections.abc import Iterator

import pytest
import zenoh

from mulebot.bus import ServiceContext, started_service
from mulebot.robot.names import LEGS
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.base import Pose
from mulebot.schemas.commands import FootTargets, GaitCommand, VelocityCommand
from mulebot.schemas.registry import CMD_FEET, CMD_GAIT, CMD_VELOCITY, STATE_BASE, STATE_CONTACTS, key_for
from mulebot.schemas.state import BaseState, FootContact, FootContacts
from mulebot.services.gait.com import stand_com_x_m
from mulebot.services.gait.node import GaitNode, build_setup, configure
from mulebot.services.gait.planner import PlannerConfig
from tests.zenoh_fixtures import REPO, TokenWatch, python_env, service_args

ROBOT = "gaittest"
WAIT_S = 60.0
BASE_EVERY_NS = 4_000_000
TICK_NS = 4_000_000


@pytest.fixture(scope="module")
def gait(router: str, tokens: TokenWatch) -> Iterator[tuple[ServiceContext, GaitNode]]:
    """The gait service running in this process on the module's router, ready."""
    parser = argparse.ArgumentParser()
    configure(parser)
    args = parser.parse_args(["--connect", router, "--robot", ROBOT])
    node, setup = build_setup(args)
    with started_service("gait", service_args(router, "--robot", ROBOT), setup, follow_clock=False) as ctx:
        tokens.wait(f"mulebot/{ROBOT}/alive/gait", WAIT_S)
        yield ctx, node


def _base(stamp_ns: int) -> BaseState:
    return BaseState.build(
        stamp_ns=stamp_ns,
        pose=Pose(position_m=(0.0, 0.0, DEFAULT_SPEC.stand_height_m), orientation_xyzw=(0.0, 0.0, 0.0, 1.0)),
        linear_velocity_m_s=(0.0, 0.0, 0.0),
        angular_velocity_rad_s=(0.0, 0.0, 0.0),
        linear_acceleration_m_s2=(0.0, 0.0, 9.81),
    )


def _put(session: zenoh.Session, pattern: str, message: object) -> None:
    session.put(key_for(pattern, robot=ROBOT), message.model_dump_json())  # type: ignore[attr-defined]


@pytest.mark.integration
def test_targets_follow_sim_time_and_commands(
    gait: tuple[ServiceContext, GaitNode], zenoh_client: zenoh.Session
) -> None:
    """Base samples every 4 ms of sim time give foot targets at 250 Hz of sim time, stamped with them; legs swing."""
    _ctx, node = gait
    received: queue.Queue[FootTargets] = queue.Queue()
    sub = zenoh_client.declare_subscriber(
        key_for(CMD_FEET, robot=ROBOT),
        lambda s: received.put(FootTargets.model_validate_json(s.payload.to_bytes())),
    )
    try:
        _put(zenoh_client, CMD_GAIT, GaitCommand(stamp_ns=0, gait="trot"))
        _put(zenoh_client, CMD_VELOCITY, VelocityCommand(stamp_ns=0, vx_m_s=0.2, yaw_rate_rad_s=0.0))
        queued_gait = node.command.gait  # queued: taken at the next state sample, not before
        assert queued_gait == "stand"
        feet = {leg: FootContact(in_contact=True, normal_force_n=5.0) for leg in LEGS}
        stamps = [BASE_EVERY_NS * k for k in range(1, 251)]  # one sim second
        for stamp in stamps:
            _put(zenoh_client, STATE_CONTACTS, FootContacts(stamp_ns=stamp, feet=feet))
            _put(zenoh_client, STATE_BASE, _base(stamp))
        targets = [received.get(timeout=WAIT_S)]
        while targets[-1].stamp_ns < stamps[-1] - 2 * TICK_NS:
            targets.append(received.get(timeout=WAIT_S))
    finally:
        sub.undeclare()  # type: ignore[no-untyped-call]
    got = [t.stamp_ns for t in targets]
    assert set(got) <= set(stamps)
    gaps_ms = [((b - a) / 1e6, a // 10**6) for a, b in itertools.pairwise(got)]
    assert all(BASE_EVERY_NS / 1e6 <= gap <= 2 * BASE_EVERY_NS / 1e6 for gap, _ in gaps_ms), gaps_ms
    assert abs(len(got) - (got[-1] - got[0]) / TICK_NS) <= 2
    assert any(any(t.swing.values()) for t in targets if t.swing)
    for t in targets:
        for leg, foot in t.feet_in_base_m.items():
            assert foot[1] == DEFAULT_SPEC.hip_in_base_m(leg)[1]
    assert node.command.gait == "trot"


@pytest.mark.integration
def test_velocity_dead_mans_switch(gait: tuple[ServiceContext, GaitNode], zenoh_client: zenoh.Session) -> None:
    """A velocity command not repeated for more than the timeout (sim time) ramps the planned speed to zero."""
    _ctx, node = gait
    received: queue.Queue[FootTargets] = queue.Queue()
    sub = zenoh_client.declare_subscriber(
        key_for(CMD_FEET, robot=ROBOT),
        lambda s: received.put(FootTargets.model_validate_json(s.payload.to_bytes())),
    )
    try:
        start = 2 * 10**9
        _put(zenoh_client, STATE_BASE, _base(start))
        received.get(timeout=WAIT_S)
        _put(zenoh_client, CMD_VELOCITY, VelocityCommand(stamp_ns=start, vx_m_s=0.2, yaw_rate_rad_s=0.0))
        # queued as it comes, and taken at the next base sample, which comes after it on the same link
        speeds = []
        for k in range(1, 751):  # three sim seconds
            _put(zenoh_client, STATE_BASE, _base(start + BASE_EVERY_NS * k))
            if k % 125 == 0:
                last = start + BASE_EVERY_NS * k
                while received.get(timeout=WAIT_S).stamp_ns < last - 2 * BASE_EVERY_NS:
                    pass
                with node.lock:
                    speeds.append(node.state.vx_m_s)
    finally:
        sub.undeclare()  # type: ignore[no-untyped-call]
    assert node.velocity_at_ns == start  # taken at the first base after it, latched at the sample before
    assert speeds[1] == pytest.approx(0.2)  # after one sim second the command still holds
    assert speeds[-1] == 0.0  # after three it has timed out and the speed ramped down


@pytest.mark.integration
@pytest.mark.sim
def test_mulebot_walk_moves_forward_through_the_stack() -> None:
    """``mulebot walk --json`` runs sim, IK and gait over Zenoh and the robot trots forward without falling. With a
    sync wait (repeatable, not real time): the walk is under test here, not the machine's speed, which
    ``python -m bench realtime`` measures."""
    command = [sys.executable, "-m", "mulebot.cli", "walk", "--gait", "trot", "--speed", "0.25", "--duration", "3",
               "--sync-wait-ms", "100"]  # fmt: skip
    done = subprocess.run(
        [*command, "--json"], cwd=REPO, env=python_env(), capture_output=True, timeout=180, check=True
    )
    result = json.loads(done.stdout)
    assert result["command"]["gait"] == "trot"
    assert result["pacing"]["real_time"] is False and result["pacing"]["ticks"] > 0
    assert result["distance_m"] > 0.1
    assert result["fell"] is False
    assert result["touchdowns"]["left_front"] >= 3


def _contacts(stamp_ns: int) -> FootContacts:
    feet = {leg: FootContact(in_contact=True, normal_force_n=5.0) for leg in LEGS}
    return FootContacts(stamp_ns=stamp_ns, feet=feet)


def test_a_tick_waits_for_the_contacts_of_its_own_base_sample() -> None:
    """Base k with contacts k−1 in hand waits; contacts k then tick it, with those contacts."""
    node = GaitNode(250, 1.0, PlannerConfig(com_x_m=stand_com_x_m()))
    assert node.on_contacts(_contacts(BASE_EVERY_NS)) == []  # nothing waiting
    assert len(node.on_base(_base(BASE_EVERY_NS))) == 1  # its contacts are in: tick at once
    assert node.on_base(_base(2 * BASE_EVERY_NS)) == []  # contacts one sample behind: wait
    (targets,) = node.on_contacts(_contacts(2 * BASE_EVERY_NS))
    assert targets.stamp_ns == 2 * BASE_EVERY_NS
    assert node.contacts is not None and node.contacts.stamp_ns == targets.stamp_ns


def test_a_waiting_sample_ticks_when_the_next_comes_before_its_contacts() -> None:
    """Base k waits, base k+1 comes before contacts k: k ticks then (no tick lost) and k+1 waits in turn."""
    node = GaitNode(250, 1.0, PlannerConfig(com_x_m=stand_com_x_m()))
    node.on_contacts(_contacts(BASE_EVERY_NS))
    node.on_base(_base(BASE_EVERY_NS))
    assert node.on_base(_base(2 * BASE_EVERY_NS)) == []
    assert [t.stamp_ns for t in node.on_base(_base(3 * BASE_EVERY_NS))] == [2 * BASE_EVERY_NS]
    assert [t.stamp_ns for t in node.on_contacts(_contacts(3 * BASE_EVERY_NS))] == [3 * BASE_EVERY_NS]


def test_without_a_live_contact_stream_the_base_ticks_alone() -> None:
    """No contacts at all, or contacts older than two ticks: every due base sample ticks at once."""
    node = GaitNode(250, 1.0, PlannerConfig(com_x_m=stand_com_x_m()))
    assert len(node.on_base(_base(BASE_EVERY_NS))) == 1
    node.on_contacts(_contacts(BASE_EVERY_NS))
    assert len(node.on_base(_base(BASE_EVERY_NS + 3 * TICK_NS))) == 1
