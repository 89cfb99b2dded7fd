"""``mulebot deliver`` through the stack: a client of the mission service, live stages on stderr.

With ``--connect ENDPOINT`` it uses a stack that already runs (``mulebot up``, compose); without, it starts its
own: a router in this process and the services a delivery needs (sim, ik, gait, arms, mission; fk, viz and the
recorder too with ``--record FILE``, which the recorder service writes). It sends the request on
``mission/deliver``, shows each ``mission/stage`` transition, and returns the summary of ``mission/result``,
the same fields as the in-process run plus ``transport`` and ``pacing``.
"""

from __future__ import annotations

import argparse
import queue
import sys
import time
from collections.abc import Callable
from typing import Any

import zenoh

from mulebot.apps.local_stack import LocalStack, Site
from mulebot.bus import ServiceLogger, free_loopback_endpoint, query_json, router_config
from mulebot.bus.config import open_session
from mulebot.errors import ServiceError
from mulebot.schemas.mission import DeliverReply, DeliverRequest, MissionResult, MissionStage
from mulebot.schemas.registry import MISSION_DELIVER, MISSION_RESULT, MISSION_STAGE, key_for
from mulebot.services.supervisor.catalog import ServiceEntry, entry

MISSION_TIMEOUT_S = 900.0
"""Wall time after which a delivery that sent no result counts as lost."""
QUERY_TIMEOUT_S = 10.0
Say = Callable[[str], None]


def request_of(args: argparse.Namespace) -> DeliverRequest:
    """The delivery request of the parsed flags."""
    gait = None if args.gait == "none" else args.gait
    return DeliverRequest(
        seed=args.seed,
        gait=gait,
        parcel_mass_kg=args.parcel_mass,
        step_height_m=args.step_height,
        door_distance_m=args.door_distance,
    )


def _entries(args: argparse.Namespace) -> list[ServiceEntry]:
    entries = [entry("sim", "--seed", str(args.seed)), entry("ik"), entry("gait"), entry("arms"), entry("mission")]
    if args.record is not None:
        entries += [entry("fk"), entry("viz"), entry("recorder", "--out", str(args.record))]
    return entries


def deliver_through_stack(args: argparse.Namespace, say: Say) -> dict[str, Any]:
    """Run one delivery on the stack (``args.connect``, or one started here); the mission's summary."""
    if args.connect:
        client = argparse.Namespace(config=None, mode="client", connect=list(args.connect), listen=[])
        with open_session(client) as session:
            return _deliver(session, args, say, "connected")
    listen = free_loopback_endpoint()
    log = ServiceLogger("deliver", args.robot, "warning")
    try:
        with zenoh.open(router_config([listen])) as session:
            stack = LocalStack(session, _entries(args), Site(listen, args.robot), log)
            try:
                say(f"starting {', '.join(stack.supervisor.children)} on {listen}")
                stack.start(args.ready_timeout)
                summary = _deliver(session, args, say, "started", stack)
            finally:
                stack.close()
    finally:
        log.close()
    if args.record is not None:
        summary["recording"] = str(args.record)
    return summary


def _deliver(
    session: zenoh.Session, args: argparse.Namespace, say: Say, stack_kind: str, stack: LocalStack | None = None
) -> dict[str, Any]:
    events: queue.Queue[MissionStage | MissionResult] = queue.Queue()
    stage_key, result_key = (key_for(k, robot=args.robot) for k in (MISSION_STAGE, MISSION_RESULT))
    subscribers = [
        session.declare_subscriber(
            stage_key, lambda s: events.put(MissionStage.model_validate_json(s.payload.to_bytes()))
        ),
        session.declare_subscriber(
            result_key, lambda s: events.put(MissionResult.model_validate_json(s.payload.to_bytes()))
        ),
    ]
    try:
        wall = time.monotonic()
        request = request_of(args)
        reply = query_json(
            session, key_for(MISSION_DELIVER, robot=args.robot), request, QUERY_TIMEOUT_S, reply_model=DeliverReply
        )
        say(f"mission {accepted(reply).mission_id} accepted")
        result = _follow(events, reply.mission_id or "", say, stack)
        wall_s = time.monotonic() - wall
    finally:
        for subscriber in subscribers:
            subscriber.undeclare()  # type: ignore[no-untyped-call]
    summary = dict(result.summary)
    sim_s = summary.get("sim_s")
    summary["transport"] = "stack"
    summary["pacing"] = {
        "stack": stack_kind,
        "real_time": True,
        "wall_s": round(wall_s, 3),
        "real_time_factor": summary.get("real_time_factor"),
        "note": "through the stack: separate processes over Zenoh, the sim paced to the wall clock"
        if sim_s is not None
        else "through the stack",
    }
    return summary


def _follow(
    events: queue.Queue[MissionStage | MissionResult], mission_id: str, say: Say, stack: LocalStack | None
) -> MissionResult:
    deadline = time.monotonic() + MISSION_TIMEOUT_S
    while time.monotonic() < deadline:
        if stack is not None:
            stack.step()
        try:
            event = events.get(timeout=0.2)
        except queue.Empty:
            continue
        if isinstance(event, MissionResult):
            if event.mission_id == mission_id:
                return event
            continue
        say(stage_line(event))
    raise ServiceError(f"no mission/result for {mission_id} within {MISSION_TIMEOUT_S:g} s", mission_id=mission_id)


def accepted(reply: DeliverReply) -> DeliverReply:
    """``reply`` if the mission service accepted the delivery; else a ServiceError with its refusal."""
    if not reply.accepted:
        raise ServiceError(f"the mission service refused: [{reply.error}] {reply.message}", **reply.model_dump())
    return reply


def stage_line(event: MissionStage) -> str:
    """The status line of one stage transition: its sim time, the stage, the event and any error."""
    detail = f" [{event.error}] {event.message}" if event.error else ""
    return f"[{event.stamp_ns / 1e9:7.2f} s] {event.stage}: {event.event}{detail}"


def stderr_say(seed: int) -> Say:
    """Status lines on stderr, prefixed with the seed."""
    return lambda line: print(f"deliver seed {seed}: {line}", file=sys.stderr, flush=True)
