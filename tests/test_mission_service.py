"""The mission service on a real stack (router, sim, ik, gait, arms, mission as processes), in real time: typed
refusals, busy, cancel (in place and mid-walk), and a killed arms service. Driven by replies, liveliness and the
stage stream."""

from __future__ import annotations

import math
import subprocess
from collections.abc import Iterator
from contextlib import ExitStack
from dataclasses import dataclass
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
    STATE_OBJECTS,
    key_for,
)
from mulebot.schemas.state import BaseState, ObjectStates
from tests.zenoh_fixtures import Inbox, TokenWatch, service_process

pytestmark = [pytest.mark.integration, pytest.mark.sim]
ROBOT = "missiontest"
WALK_ROBOT = "missionwalk"
QUERY_S = 30.0
STACK = ("sim", "ik", "gait", "arms", "mission")
WALKING_M_S = 0.05
CANCEL_STOP_S = 0.5
"""The issue's bound: after a cancel the robot is in a safe stance within this much sim time."""
STILL_WINDOW_S = 0.5
STILL_M_S = 0.03
"""At rest: the base's horizontal speed stays below this (a stand sways a few mm/s while its feet settle)."""
ON_PLATFORM_M = 0.02


@pytest.fixture(scope="module")
def stack(router: str, tokens: TokenWatch) -> Iterator[dict[str, subprocess.Popen[bytes]]]:
    """The services a delivery needs, each a process with its liveliness token up."""
    with ExitStack() as processes:
        yield {name: processes.enter_context(service_process(name, router, tokens, robot=ROBOT)) for name in STACK}


def _deliver(client: zenoh.Session, robot: str = ROBOT, **request: Any) -> DeliverReply:
    reply = query_json(client, key_for(MISSION_DELIVER, robot=robot), request, QUERY_S, reply_model=DeliverReply)
    assert isinstance(reply, DeliverReply)
    return reply


def _accepted(client: zenoh.Session, robot: str = ROBOT, **request: Any) -> str:
    """The id of the accepted delivery, asked once the sim publishes its state (the mission needs a state/base)."""
    bases = Inbox(client, key_for(STATE_BASE, robot=robot), BaseState)
    try:
        bases.wait(lambda items: len(items) > 1)
    finally:
        bases.close()
    reply = _deliver(client, robot, **request)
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
    standing (the base stays up), and a mission service started again accepts a new delivery. The delivery
    needs the arms: where an earlier test of this module killed the module's arms service, one is started for
    this test."""
    with ExitStack() as arms:
        if stack["arms"].poll() is not None:
            arms.enter_context(service_process("arms", router, tokens, robot=ROBOT))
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


def _speed_m_s(base: BaseState) -> float:
    vx, vy, _ = base.linear_velocity_m_s
    return math.hypot(vx, vy)


@dataclass(frozen=True)
class _Cancelled:
    """What a cancel mid-walk left: the result, the base states after the cancel, the sim time the base must be
    at rest from (ns), and the objects before and after."""

    result: MissionResult
    bases: list[BaseState]
    rest_ns: int
    carried: ObjectStates
    left: ObjectStates


def _cancel_once_walking(client: zenoh.Session, mission_id: str, results: Inbox[MissionResult]) -> _Cancelled:
    """Cancel ``mission_id`` as soon as the base moves faster than WALKING_M_S; wait for its result and for
    STILL_WINDOW_S of sim time past the stop bound."""
    bases = Inbox(client, key_for(STATE_BASE, robot=WALK_ROBOT), BaseState, wait_s=240.0)
    objects = Inbox(client, key_for(STATE_OBJECTS, robot=WALK_ROBOT), ObjectStates, wait_s=240.0)
    try:
        bases.wait(lambda items: bool(items) and _speed_m_s(items[-1]) > WALKING_M_S)
        carried = objects.wait(lambda items: bool(items))[-1]
        request = {"mission_id": mission_id}
        query_json(client, key_for(MISSION_CANCEL, robot=WALK_ROBOT), request, QUERY_S, reply_model=MissionStatus)
        rest_ns = bases.items[-1].stamp_ns + round(CANCEL_STOP_S * 1e9)
        (result,) = [r for r in results.wait(lambda items: any(r.mission_id == mission_id for r in items))]
        after = bases.wait(lambda items: items[-1].stamp_ns > rest_ns + round(STILL_WINDOW_S * 1e9))
        return _Cancelled(result, after, rest_ns, carried, objects.items[-1])
    finally:
        bases.close()
        objects.close()


def test_a_cancel_mid_walk_stops_the_walk(router: str, tokens: TokenWatch, zenoh_client: zenoh.Session) -> None:
    """A trotting delivery cancelled once the robot walks: the walk ends cancelled, the safe stance brings the base
    to rest within CANCEL_STOP_S of sim time, and the parcel rides on the platform, not dropped. On a stack of
    its own (the module's stack loses its arms and mission services to the kill tests)."""
    stages = Inbox(zenoh_client, key_for(MISSION_STAGE, robot=WALK_ROBOT), MissionStage, wait_s=240.0)
    results = Inbox(zenoh_client, key_for(MISSION_RESULT, robot=WALK_ROBOT), MissionResult, wait_s=240.0)
    try:
        with ExitStack() as processes:
            for name in STACK:
                processes.enter_context(service_process(name, router, tokens, robot=WALK_ROBOT))
            mission_id = _accepted(zenoh_client, gait="trot", seed=3, robot=WALK_ROBOT)
            stages.wait(lambda items: any(s.stage == "walk" and s.event == "start" for s in items))
            cancelled = _cancel_once_walking(zenoh_client, mission_id, results)
    finally:
        stages.close()
        results.close()
    summary = cancelled.result.summary
    assert cancelled.result.state == "cancelled" and not cancelled.result.success
    walk = next(s for s in summary["stages"] if s["stage"] == "walk")
    assert walk["outcome"] == "failed" and walk["error"] == "cancelled", summary
    assert summary["stages"][-1]["stage"] == "safe_stance" and summary["stages"][-1]["outcome"] == "ok"
    window_ns = cancelled.rest_ns + round(STILL_WINDOW_S * 1e9)
    at_rest = [_speed_m_s(b) for b in cancelled.bases if cancelled.rest_ns <= b.stamp_ns <= window_ns]
    assert at_rest and max(at_rest) < STILL_M_S, f"{max(at_rest, default=0.0):.3f} m/s after the stop bound"
    ((name, before),) = cancelled.carried.objects.items()
    assert abs(cancelled.left.objects[name].position_m[2] - before.position_m[2]) < ON_PLATFORM_M
