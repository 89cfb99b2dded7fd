"""The mission service on a real stack (router, sim, ik, gait, arms, mission as processes), in real time: typed
refusals, busy, cancel, and a killed arms service. Driven by replies, liveliness and the stage stream."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from contextlib import ExitStack
from typing import Any

import pytest
import zenoh

from mulebot.bus import query_json
from mulebot.errors import ServiceError
from mulebot.schemas.commands import VelocityCommand
from mulebot.schemas.mission import DeliverReply, MissionResult, MissionStage, MissionStatus
from mulebot.schemas.registry import (
    CMD_VELOCITY,
    MISSION_CANCEL,
    MISSION_DELIVER,
    MISSION_RESULT,
    MISSION_STAGE,
    MISSION_STATUS,
    STATE_BASE,
    key_for,
)
from mulebot.schemas.state import BaseState
from tests.zenoh_fixtures import Inbox, TokenWatch, service_process

pytestmark = [pytest.mark.integration, pytest.mark.sim]
ROBOT = "missiontest"
QUERY_S = 30.0
STACK = ("sim", "ik", "gait", "arms", "mission")


@pytest.fixture(scope="module")
def stack(router: str, tokens: TokenWatch) -> Iterator[dict[str, subprocess.Popen[bytes]]]:
    """The services a delivery needs, each a process with its liveliness token up."""
    with ExitStack() as processes:
        yield {name: processes.enter_context(service_process(name, router, tokens, robot=ROBOT)) for name in STACK}


def _deliver(client: zenoh.Session, **request: Any) -> DeliverReply:
    reply = query_json(client, key_for(MISSION_DELIVER, robot=ROBOT), request, QUERY_S, reply_model=DeliverReply)
    assert isinstance(reply, DeliverReply)
    return reply


def _accepted(client: zenoh.Session, **request: Any) -> str:
    """The id of the accepted delivery, asked once the sim publishes its state (the mission needs a state/base)."""
    bases = Inbox(client, key_for(STATE_BASE, robot=ROBOT), BaseState)
    try:
        bases.wait(lambda items: len(items) > 1)
    finally:
        bases.close()
    reply = _deliver(client, **request)
    assert reply.accepted and reply.mission_id, reply
    return reply.mission_id


def test_bad_requests_get_typed_refusals(
    stack: dict[str, subprocess.Popen[bytes]], zenoh_client: zenoh.Session
) -> None:
    """A gait a delivery cannot walk, a door out of reach and a malformed request: each a clear, typed answer."""
    gallop = _deliver(zenoh_client, gait="gallop")
    assert not gallop.accepted and gallop.error == "invalid_request" and "gallop" in gallop.message
    far = _deliver(zenoh_client, door_distance_m=5.0)
    assert not far.accepted and far.error == "unreachable"
    assert far.distance_m == 5.0 and far.beyond_m == pytest.approx(2.0)
    with pytest.raises(ServiceError) as bad:
        _deliver(zenoh_client, parcel_mass_kg=-1.0)
    assert bad.value.details["reply"]["error"] == "invalid_request"


def test_a_second_request_is_busy_and_a_cancel_stands_the_robot(
    stack: dict[str, subprocess.Popen[bytes]], zenoh_client: zenoh.Session
) -> None:
    """While a delivery runs another is refused as busy; a cancel ends it cancelled, through the safe stance,
    with the gait service told to stop."""
    stages = Inbox(zenoh_client, key_for(MISSION_STAGE, robot=ROBOT), MissionStage, wait_s=180.0)
    results = Inbox(zenoh_client, key_for(MISSION_RESULT, robot=ROBOT), MissionResult, wait_s=180.0)
    stops = Inbox(zenoh_client, key_for(CMD_VELOCITY, robot=ROBOT), VelocityCommand, wait_s=180.0)
    try:
        mission_id = _accepted(zenoh_client, gait=None, seed=1)
        stages.wait(lambda items: any(s.stage == "pick_up" and s.event == "start" for s in items))
        busy = _deliver(zenoh_client, gait=None)
        assert not busy.accepted and busy.error == "busy" and mission_id in busy.message
        cancel_key, request = key_for(MISSION_CANCEL, robot=ROBOT), {"mission_id": mission_id}
        cancelling = query_json(zenoh_client, cancel_key, request, QUERY_S, reply_model=MissionStatus)
        assert isinstance(cancelling, MissionStatus) and cancelling.mission_id == mission_id
        stops_before = sum(v.vx_m_s == 0.0 and v.yaw_rate_rad_s == 0.0 for v in stops.items)
        (result,) = [r for r in results.wait(lambda items: any(r.mission_id == mission_id for r in items))]
        assert result.state == "cancelled" and not result.success
        ended = {s["stage"]: s for s in result.summary["stages"]}
        assert any(s.get("error") == "cancelled" for s in result.summary["stages"]), result.summary
        assert ended["safe_stance"]["outcome"] == "ok"
        # the safe stance told the gait service to stop
        assert sum(v.vx_m_s == 0.0 and v.yaw_rate_rad_s == 0.0 for v in stops.items) > stops_before
        status = query_json(zenoh_client, key_for(MISSION_STATUS, robot=ROBOT), {}, QUERY_S, reply_model=MissionStatus)
        assert isinstance(status, MissionStatus) and status.state == "cancelled" and status.mission_id == mission_id
    finally:
        for inbox in (stages, results, stops):
            inbox.close()


def test_a_killed_arms_service_fails_the_mission_as_service_lost(
    stack: dict[str, subprocess.Popen[bytes]], zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """SIGKILL of the arms service while it moves the arms: the mission fails that stage with service_lost (its
    token dropped), stands, and a new delivery is accepted afterwards."""
    stages = Inbox(zenoh_client, key_for(MISSION_STAGE, robot=ROBOT), MissionStage, wait_s=180.0)
    results = Inbox(zenoh_client, key_for(MISSION_RESULT, robot=ROBOT), MissionResult, wait_s=180.0)
    try:
        mission_id = _accepted(zenoh_client, gait=None, seed=2)
        stages.wait(lambda items: any(s.stage == "pick_up" and s.event == "start" for s in items))
        stack["arms"].kill()
        tokens.wait_gone(f"mulebot/{ROBOT}/alive/arms")
        (result,) = [r for r in results.wait(lambda items: any(r.mission_id == mission_id for r in items))]
        assert result.state == "failed"
        failed = [s for s in result.summary["stages"] if s["outcome"] == "failed" and s["stage"] != "safe_stance"]
        assert failed and failed[0]["error"] == "service_lost", result.summary
        assert result.summary["stages"][-1]["stage"] == "safe_stance"
        again = _deliver(zenoh_client, gait="trot", door_distance_m=9.0)
        assert again.error == "unreachable"  # the service is free again (not busy) and answers
    finally:
        stages.close()
        results.close()


def test_a_killed_mission_service_leaves_the_robot_standing_and_a_new_one_takes_requests(
    stack: dict[str, subprocess.Popen[bytes]], router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """SIGKILL of the mission service while its delivery runs: the gait service's dead man's switch keeps the robot
    standing (the base stays up), and a mission service started again accepts a new delivery."""
    mission_id = _accepted(zenoh_client, gait=None, seed=3)
    status = query_json(zenoh_client, key_for(MISSION_STATUS, robot=ROBOT), {}, QUERY_S, reply_model=MissionStatus)
    assert isinstance(status, MissionStatus) and status.state == "running" and status.mission_id == mission_id
    stack["mission"].kill()
    tokens.wait_gone(f"mulebot/{ROBOT}/alive/mission")
    bases = Inbox(zenoh_client, key_for(STATE_BASE, robot=ROBOT), BaseState)
    try:
        after = bases.wait(lambda items: len(items) >= 250)  # a second of sim time without the mission
    finally:
        bases.close()
    assert min(b.position_m[2] for b in after) > 0.12, "the robot went down without its mission service"
    with service_process("mission", router, tokens, robot=ROBOT):
        assert _accepted(zenoh_client, gait=None, seed=4)
