"""``mulebot deliver --in-process``: one delivery through the mission node on the in-process stack, the way a
client of the mission service runs one (:mod:`.client`): the request, the stages as they come, the result."""

from __future__ import annotations

from typing import Any

from mulebot.apps.delivery.client import Say, accepted, stage_line
from mulebot.apps.lockstep import LockstepStack
from mulebot.errors import ServiceError
from mulebot.schemas.mission import DeliverRequest, MissionResult, MissionStage
from mulebot.schemas.registry import MISSION_RESULT, MISSION_STAGE


def deliver_in_process(stack: LockstepStack, request: DeliverRequest, say: Say) -> dict[str, Any]:
    """Run one delivery through ``stack``'s mission node, its stages told to ``say``; the mission's summary. The
    mission's thread drives the sim (each of its waits is a tick); this one waits for it to end."""
    mission = stack.mission
    if mission is None:
        raise ServiceError("this stack runs no mission node", services=[c.service for c in stack.contexts])
    stack.tick()  # the first state, so the mission has a clock and a base
    results: list[MissionResult] = []
    client = stack.context("deliver")
    client.subscribe(MISSION_STAGE, MissionStage, lambda stage: say(stage_line(stage)))
    client.subscribe(MISSION_RESULT, MissionResult, results.append)
    reply = accepted(mission.on_deliver(request))
    say(f"mission {reply.mission_id} accepted")
    thread = mission.thread
    if thread is None:
        raise ServiceError(f"mission {reply.mission_id} was accepted but did not start", mission_id=reply.mission_id)
    try:
        thread.join()
    finally:
        if thread.is_alive() and mission.world is not None:  # interrupted: stop the mission's stages
            mission.world.cancel()
            thread.join()
    if not results:
        raise ServiceError(f"mission {reply.mission_id} ended without a result", mission_id=reply.mission_id)
    return dict(results[-1].summary)
