"""The mission node: deliveries on request, run through the arms and gait services (:mod:`.remote`).

Queryables: ``mission/deliver`` (a :class:`DeliverRequest`; the reply accepts it with a mission id, or refuses
it: ``busy`` while a mission runs, ``invalid_request``, ``unreachable`` with the door's distance and how far it
is beyond the reach), ``mission/cancel`` and ``mission/status``. Publishes each stage transition on
``mission/stage`` and the end on ``mission/result`` (the same summary ``mulebot deliver --json`` prints), and
the commands and arm goals the stages send. Subscribes ``state/base``, ``state/joints``, ``state/objects`` and
``state/arms/status``. One mission at a time runs on its own thread; the stages are :mod:`.run`'s, the same
code the in-process delivery runs.
"""

from __future__ import annotations

import argparse
import itertools
import threading
import uuid
from typing import Any, Final

import zenoh
from pydantic import BaseModel

from mulebot.bus import Service, ServiceContext, add_service_flags, declare_json_queryable
from mulebot.bus.query import query_json
from mulebot.errors import MissionCancelledError, MulebotError
from mulebot.robot.pose import stowed_arm_targets
from mulebot.schemas.arms import ArmStatus
from mulebot.schemas.mission import (
    MAX_DOOR_DISTANCE_M,
    DeliverReply,
    DeliverRequest,
    MissionCancel,
    MissionResult,
    MissionStatus,
    MissionStatusRequest,
    StageEvent,
)
from mulebot.schemas.registry import (
    ALIVE,
    CMD_ARM_GOAL,
    CMD_BODY,
    CMD_GAIT,
    CMD_VELOCITY,
    MISSION_CANCEL,
    MISSION_DELIVER,
    MISSION_RESULT,
    MISSION_STAGE,
    MISSION_STATUS,
    SIM_CONTROL,
    STATE_ARM_STATUS,
    STATE_BASE,
    STATE_JOINTS,
    STATE_OBJECTS,
)
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import BaseState, JointState, ObjectStates
from mulebot.services.arms.grasp import Parcel
from mulebot.services.gait.gaits import canonical_gait_name
from mulebot.services.mission.machine import Stage
from mulebot.services.mission.remote import POLL_S, BusWorld, Port, Senses
from mulebot.services.mission.route import SPEEDS_M_S
from mulebot.services.mission.run import DeliveryRun, MissionOptions, stage_message
from mulebot.services.mission.scenario import DEFAULT_PARCEL, make_scenario

NAME: Final = "mission"
SIM_CONTROL_TIMEOUT_S = 10.0


class _Port:
    """The bus as the mission's world uses it, on this service's context; it follows the services' liveliness
    tokens (a token drops when its service's session ends, a killed one included)."""

    def __init__(self, ctx: ServiceContext) -> None:
        self.ctx = ctx
        self.tokens: set[str] = set()
        self.lock = threading.Lock()

    def on_token(self, sample: zenoh.Sample) -> None:
        service = str(sample.key_expr).rsplit("/", 1)[-1]
        with self.lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.tokens.add(service)
            else:
                self.tokens.discard(service)

    def publish(self, key: str, message: BaseModel) -> None:
        self.ctx.publish(key, message)

    def sim_control(self, request: SimControlRequest) -> SimControlReply:
        key = self.ctx.key(SIM_CONTROL)
        return query_json(self.ctx.session, key, request, SIM_CONTROL_TIMEOUT_S, reply_model=SimControlReply)

    def alive(self, service: str) -> bool:
        with self.lock:
            return service in self.tokens

    def idle(self, changed: threading.Condition) -> None:
        changed.wait(POLL_S)


class MissionNode:
    """One mission at a time: the request check, the mission thread, status and cancel; ``port`` is the bus as
    the mission's world uses it (over Zenoh, :class:`_Port`)."""

    def __init__(self, ctx: ServiceContext, port: Port) -> None:
        self.ctx = ctx
        self.port = port
        self.senses = Senses()
        self.lock = threading.Lock()
        self.state: str = "idle"
        self.mission_id: str | None = None
        self.message = ""
        self.world: BusWorld | None = None
        self.run: DeliveryRun | None = None
        self.thread: threading.Thread | None = None
        self.counter = itertools.count(1)

    def on_deliver(self, request: DeliverRequest) -> DeliverReply:
        """Accept the delivery and start it, or say why not."""
        with self.lock:
            if self.state == "running":
                stage = None if self.run is None else self.run.stage
                return DeliverReply(
                    accepted=False, error="busy", message=f"mission {self.mission_id} is running (stage {stage})"
                )
            refusal = _refusal(request)
            if refusal is not None:
                return refusal
            if self.senses.base is None:
                return DeliverReply(accepted=False, error="invalid_request", message="no state/base: is the sim up?")
            mission_id = f"m{next(self.counter)}-{uuid.uuid4().hex[:6]}"
            self.world = BusWorld(self.port, self.senses, mission_id)
            self.state, self.mission_id, self.message = "running", mission_id, ""
            self.thread = threading.Thread(target=self._mission, args=(request, self.world), daemon=True)
            self.thread.start()
        self.ctx.log.info("delivery accepted", mission_id=mission_id, seed=request.seed, gait=request.gait)
        return DeliverReply(accepted=True, mission_id=mission_id, message="follow mission/stage and mission/result")

    def on_cancel(self, request: MissionCancel) -> MissionStatus:
        """Cancel the running mission (if it is the one named)."""
        with self.lock:
            if self.state == "running" and self.world is not None and request.mission_id in (None, self.mission_id):
                self.world.cancel()
                self.message = "cancel requested"
        return self.on_status(MissionStatusRequest())

    def on_status(self, _request: MissionStatusRequest) -> MissionStatus:
        """Where the service is."""
        with self.lock:
            stage = None if self.run is None or self.state != "running" else self.run.stage
            return MissionStatus(
                stamp_ns=self.senses.time_ns,
                state=self.state,  # type: ignore[arg-type]
                mission_id=self.mission_id,
                stage=stage,
                message=self.message,
            )

    def _mission(self, request: DeliverRequest, world: BusWorld) -> None:
        mission_id = world.context.mission_id
        summary: dict[str, Any] = {}
        state = "failed"
        try:
            run = self._prepare(request, world)
            summary = run.run()
            state = summary["status"]
        except MulebotError as exc:
            self.ctx.log.warning("mission ended before its stages", mission_id=mission_id, **exc.to_dict())
            state = "cancelled" if isinstance(exc, MissionCancelledError) else "failed"
            summary = {"success": False, "status": state, "stages": [], **exc.to_dict()}
            world.stand()
        except Exception as exc:
            self.ctx.log.exception("mission crashed", mission_id=mission_id)
            summary = {"success": False, "status": "failed", "stages": [], "error": "internal", "message": str(exc)}
            world.stand()
        summary["mission_id"] = mission_id
        success = bool(summary.get("success"))
        result = MissionResult(
            stamp_ns=self.senses.time_ns,
            mission_id=mission_id,
            state=state,  # type: ignore[arg-type]
            success=success,
            summary=summary,
        )
        self.ctx.publish(MISSION_RESULT, result)
        with self.lock:
            self.state, self.message = state, "" if success else str(summary.get("message", ""))
        self.ctx.log.info("mission over", mission_id=mission_id, state=state, success=success)

    def _prepare(self, request: DeliverRequest, world: BusWorld) -> DeliveryRun:
        """Reset the scene if asked, stow the arms, and build the run of the request's scenario."""
        if request.reset:
            world.reset()
        world.stand()
        world.body()
        world.arms.move_joints(stowed_arm_targets())
        size = request.parcel_size_m or (DEFAULT_PARCEL.length_m, DEFAULT_PARCEL.width_m, DEFAULT_PARCEL.height_m)
        parcel = Parcel(*size, mass_kg=request.parcel_mass_kg or DEFAULT_PARCEL.mass_kg)
        gait = None if request.gait is None else canonical_gait_name(request.gait)
        distance = 0.0 if gait is None else request.door_distance_m
        scenario = make_scenario(request.seed, parcel, request.step_height_m, distance)

        def on_stage(stage: Stage, event: StageEvent, start_s: float, detail: dict[str, Any]) -> None:
            self.ctx.publish(MISSION_STAGE, stage_message(stage, event, start_s, self.senses.time_ns, detail))

        def say(line: str) -> None:
            self.ctx.log.info(line, mission_id=world.context.mission_id)

        run = DeliveryRun(world, scenario, MissionOptions(gait=gait), say, on_stage)  # type: ignore[arg-type]
        with self.lock:
            self.run = run
        return run


def _refusal(request: DeliverRequest) -> DeliverReply | None:
    """Why a request cannot run (the reply), or None."""
    if request.gait is not None and canonical_gait_name(request.gait) not in SPEEDS_M_S:
        gaits = ", ".join(sorted(SPEEDS_M_S))
        message = f"a delivery walks with {gaits} (or null: in place), not {request.gait!r}"
        return DeliverReply(accepted=False, error="invalid_request", message=message)
    distance = request.door_distance_m
    if distance is not None and distance > MAX_DOOR_DISTANCE_M:
        return DeliverReply(
            accepted=False,
            error="unreachable",
            message=f"the door is {distance:.2f} m away; a delivery walks at most {MAX_DOOR_DISTANCE_M:.1f} m",
            distance_m=distance,
            beyond_m=distance - MAX_DOOR_DISTANCE_M,
        )
    return None


def subscribe_senses(ctx: ServiceContext, senses: Senses) -> None:
    """Feed ``senses`` from the state streams the mission follows."""
    ctx.subscribe(STATE_BASE, BaseState, senses.on_base)
    senses.joint_state = ctx.latest(STATE_JOINTS, JointState).get  # read by a stage, not at each of its 250 Hz
    ctx.subscribe(STATE_OBJECTS, ObjectStates, senses.on_objects)
    ctx.subscribe(STATE_ARM_STATUS, ArmStatus, senses.on_arm_status)


def setup(ctx: ServiceContext) -> None:
    """The service's node on Zenoh: its port follows the services' liveliness tokens."""
    port = _Port(ctx)
    tokens = ctx.key(ALIVE, service=NAME).rsplit("/", 1)[0] + "/*"
    ctx.keep(ctx.session.liveliness().declare_subscriber(tokens, port.on_token, history=True))
    declare(ctx, MissionNode(ctx, port))


def declare(ctx: ServiceContext, node: MissionNode) -> None:
    """Declare ``node``'s publishers, its senses and its three queryables."""
    for key in (CMD_ARM_GOAL, CMD_GAIT, CMD_VELOCITY, CMD_BODY, MISSION_STAGE, MISSION_RESULT):
        ctx.publisher(key)
    subscribe_senses(ctx, node.senses)
    declare_json_queryable(ctx, MISSION_DELIVER, DeliverRequest, node.on_deliver)
    declare_json_queryable(ctx, MISSION_CANCEL, MissionCancel, node.on_cancel)
    declare_json_queryable(ctx, MISSION_STATUS, MissionStatusRequest, node.on_status)


def configure(parser: argparse.ArgumentParser) -> None:
    """The mission service's flags: the shared service flags."""
    add_service_flags(parser)


def service(args: argparse.Namespace) -> Service:
    """The mission service; its time is the sim's, from the base state stamps, so it follows no clock."""
    return Service(NAME, args, setup, follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Run the mission service until stopped."""
    return service(args).run()
