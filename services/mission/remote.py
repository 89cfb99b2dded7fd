"""The delivery's world over the bus (pure: the node brings the Zenoh side as a :class:`Port`).

Senses: the latest ``state/base``, ``state/joints``, ``state/objects`` and ``state/arms/status``, fed in by
the node's subscribers (:class:`Senses`). Acts: arm goals on ``cmd/arms/goal``, planned and executed by the
arms service, each awaited through its status; gait, velocity and body commands for the gait service; the
scene through ``sim/control``. Time is the sim's, from the base state's stamps: every wait is for sim time,
bounded in wall time so a stalled sim or a lost service ends it with an error instead of a hang.

While an arm goal runs, the arms service's liveliness is checked every :data:`POLL_S`: a service that is gone
fails the stage with ``service_lost``. A cancel (:meth:`BusWorld.cancel`) makes the next wait raise
:class:`MissionCancelledError` once, so the stage fails and the safe stance that follows runs normally.
"""

from __future__ import annotations

import math
import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from pydantic import BaseModel

from mulebot.errors import MissionCancelledError, RemoteError, ServiceError, ServiceLostError
from mulebot.robot.names import ARM_JOINTS, GRIPPER_JOINTS, ArmName
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.arms import ArmGoal, ArmStatus, ToolTarget
from mulebot.schemas.commands import BodyPoseCommand, GaitCommand, GaitName, VelocityCommand
from mulebot.schemas.registry import CMD_ARM_GOAL, CMD_BODY, CMD_GAIT, CMD_VELOCITY
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import BaseState, JointState, ObjectStates
from mulebot.services.arms.grasp import Parcel, centring_openings_m, check_clamped, pad_face_y_m
from mulebot.services.arms.limits import DEFAULT_SPEED_FRACTION
from mulebot.services.arms.transfer import CARRY_SPEED_FRACTION, TransferPlan
from mulebot.services.gait.planner import Command
from mulebot.services.mission.ports import (
    CENTRE_HOLD_S,
    CENTRE_RAMP_S,
    GRIPPER_SETTLE_S,
    PARCEL_NAME,
    Quat,
    Vec3,
)
from mulebot.services.mission.route import (
    SETTLE_S,
    Route,
    Steer,
    Walking,
    WalkPlan,
    WalkResult,
    walk_route,
    walking_com_x_m,
)

NS_PER_S = 1_000_000_000
POLL_S = 0.1
"""Wall time between the checks a wait makes (cancel, the arms service's liveliness)."""
MIN_REAL_TIME_FACTOR = 0.2
"""A wait for sim time gives up (the sim is stalled) after that time at this real-time factor, plus slack."""
STALL_SLACK_S = 20.0
ACK_TIMEOUT_S = 10.0
"""Wall time within which the arms service must answer a goal with its first status."""
SETTLE_MAX_S = 3.0
STILL_M_S = 0.002
"""The base counts as still below this horizontal speed."""
STEER_PERIOD_S = 0.05
"""Sim time between the walk's steering commands (well inside the gait's dead man's timeout)."""


class Port(Protocol):
    """The bus, as the mission's world uses it; the node implements it on its service context."""

    def publish(self, key: str, message: BaseModel) -> None:
        """Put ``message`` on ``key`` (a topology pattern)."""

    def sim_control(self, request: SimControlRequest) -> SimControlReply:
        """Query ``sim/control``; raises ServiceError on no reply or an error reply."""
        ...

    def alive(self, service: str) -> bool:
        """Whether ``service``'s liveliness token is up."""
        ...

    def idle(self, changed: threading.Condition) -> None:
        """Let the world move on while a wait holds ``changed`` (which the senses notify): over Zenoh, wait
        :data:`POLL_S` for a notification; in lock-step, step the sim one tick."""


class Senses:
    """The latest state samples, shared between the node's subscriber threads and the mission thread."""

    def __init__(self) -> None:
        self.changed = threading.Condition()
        self.base: BaseState | None = None
        self.joint_state: Callable[[], JointState | None] = lambda: None
        """The latest joint state, read when a stage needs it (the node sets it: Zenoh keeps the newest)."""
        self.objects: ObjectStates | None = None
        self.arm_status: dict[str, ArmStatus] = {}
        self.latest_goal_id: str | None = None
        """The goal of the newest arm status: the one the arms service works on."""

    def on_base(self, message: BaseState) -> None:
        """Keep the base state; wakes the waits (the base stamps are the mission's clock)."""
        with self.changed:
            self.base = message
            self.changed.notify_all()

    @property
    def joints(self) -> dict[str, float]:
        """The latest joint state's positions (none before the first)."""
        state = self.joint_state()
        return {} if state is None else state.position_rad

    def on_objects(self, message: ObjectStates) -> None:
        """Keep the tracked objects."""
        with self.changed:
            self.objects = message

    def on_arm_status(self, message: ArmStatus) -> None:
        """Keep the newest status of each goal."""
        with self.changed:
            self.arm_status[message.goal_id] = message
            self.latest_goal_id = message.goal_id
            self.changed.notify_all()

    @property
    def time_ns(self) -> int:
        """Sim time of the latest base state (0 before the first)."""
        return 0 if self.base is None else self.base.stamp_ns


@dataclass
class _Context:
    """What the world and its arms share: the port, the senses, the cancel flag and the goal ids' prefix."""

    port: Port
    senses: Senses
    cancel: threading.Event
    mission_id: str
    goals: int = 0

    def wait(self, done: Callable[[], bool], wall_timeout_s: float, what: str, check_arms: bool = False) -> None:
        """Block until ``done()``; raise on a cancel, on the arms service's loss, or after ``wall_timeout_s``."""
        deadline = time.monotonic() + wall_timeout_s
        next_check = 0.0
        with self.senses.changed:
            while not done():
                if self.cancel.is_set():
                    self.cancel.clear()
                    raise MissionCancelledError(f"cancelled while {what}")
                now = time.monotonic()
                if now >= deadline:
                    raise ServiceLostError(f"nothing came while {what} for {wall_timeout_s:.1f} s of wall time")
                if check_arms and now >= next_check:
                    next_check = now + POLL_S
                    self.senses.changed.release()
                    try:
                        alive = self.port.alive("arms")
                    finally:
                        self.senses.changed.acquire()
                    if not alive:
                        raise ServiceLostError(f"the arms service went away while {what}", service="arms")
                self.port.idle(self.senses.changed)

    def wait_sim(self, duration_s: float, what: str) -> None:
        """Let ``duration_s`` of sim time pass."""
        end_ns = self.senses.time_ns + round(duration_s * NS_PER_S)
        self.wait(lambda: self.senses.time_ns >= end_ns, duration_s / MIN_REAL_TIME_FACTOR + STALL_SLACK_S, what)

    def now_ns(self) -> int:
        return self.senses.time_ns


class BusArms:
    """The arms as the arms service moves them: each call is one goal, awaited to its end."""

    def __init__(self, context: _Context) -> None:
        self.context = context
        self.clamp_width_m: float | None = None

    @property
    def holding(self) -> bool:
        """True while the pads clamp a parcel."""
        return self.clamp_width_m is not None

    def follow(self, plan: TransferPlan, before: str, after: str, payload_kg: float) -> None:
        """The plan's move between two waypoints: a joint move for the carry, else straight tool lines."""
        speed = CARRY_SPEED_FRACTION if payload_kg > 0.0 else DEFAULT_SPEED_FRACTION
        if before == "lift" or before.startswith("via"):
            joints = {name: plan.joints[after][name] for name in ARM_JOINTS}
            self._run(f"{before}->{after}", joints_rad=joints, payload_kg=payload_kg, speed_fraction=speed)
            return
        tools: dict[ArmName, ToolTarget] = {
            arm: ToolTarget(tool_in_base_m=goal.position_m, pitch_rad=goal.pitch_rad)
            for arm, goal in plan.tools(after).items()
        }
        self._run(f"{before}->{after}", tools=tools, path="line", payload_kg=payload_kg, speed_fraction=speed)

    def move_joints(self, goal_rad: dict[str, float], payload_kg: float = 0.0) -> None:
        """A joint move of both arms to ``goal_rad``."""
        joints = {name: goal_rad[name] for name in ARM_JOINTS}
        self._run("joint move", joints_rad=joints, payload_kg=payload_kg, speed_fraction=DEFAULT_SPEED_FRACTION)

    def centre(self, contact_m: float, centre_y_m: float = 0.0) -> dict[str, float]:
        """Both pads together to the centring openings (a smooth ramp), held; the openings reached."""
        goal = centring_openings_m(contact_m, centre_y_m)
        self._run("centring", gripper_m=goal, gripper_ramp_s=CENTRE_RAMP_S, hold_s=CENTRE_HOLD_S)
        return self.openings_m()

    def close(self, contact_m: float) -> dict[str, float]:
        """Centre, then close both pads with force; checked: each stopped on the parcel."""
        self.centre(contact_m)
        stroke = DEFAULT_SPEC.arm.gripper_limit.upper
        self._run("closing", gripper_m=dict.fromkeys(("left", "right"), stroke), hold_s=GRIPPER_SETTLE_S)
        openings = self.openings_m()
        check_clamped(openings, contact_m)
        self.clamp_width_m = _width_for_contact(contact_m)
        return openings

    def release(self) -> None:
        """Open both pads and forget the clamp."""
        self.clamp_width_m = None
        self._run("opening", gripper_m=dict.fromkeys(("left", "right"), 0.0), hold_s=GRIPPER_SETTLE_S)

    def openings_m(self) -> dict[str, float]:
        """Each gripper's measured opening, m."""
        with self.context.senses.changed:
            return {name: self.context.senses.joints[name] for name in GRIPPER_JOINTS}

    def hold(self, duration_s: float) -> None:
        """The arms service holds the last targets; let ``duration_s`` pass."""
        self.context.wait_sim(duration_s, "holding the arms")

    def _run(self, what: str, **fields: object) -> ArmStatus:
        """Send one goal and wait for its end: done, or a raise with the arms service's error."""
        context = self.context
        context.goals += 1
        goal_id = f"{context.mission_id}/{context.goals}"
        goal = ArmGoal(
            stamp_ns=context.now_ns(),
            goal_id=goal_id,
            clamp_width_m=self.clamp_width_m,
            **fields,  # type: ignore[arg-type]
        )
        context.port.publish(CMD_ARM_GOAL, goal)
        statuses = context.senses.arm_status
        context.wait(lambda: goal_id in statuses, ACK_TIMEOUT_S, f"waiting for the arms to take the {what}", True)
        planned_s = statuses[goal_id].duration_s
        bound_s = planned_s / MIN_REAL_TIME_FACTOR + STALL_SLACK_S
        senses = context.senses
        context.wait(
            lambda: statuses[goal_id].state != "moving" or senses.latest_goal_id != goal_id,
            bound_s,
            f"the arms' {what}",
            True,
        )
        status = statuses[goal_id]
        if status.state == "moving":
            raise RemoteError("preempted", f"{what}: another arm goal ({senses.latest_goal_id}) took over")
        if status.state == "failed":
            raise RemoteError(status.error or "arm_goal_failed", f"{what}: {status.message}", goal_id=goal_id)
        return status


def _width_for_contact(contact_m: float) -> float:
    """The parcel width whose contact opening is ``contact_m`` (the arms service's slip check takes a width)."""
    return 2.0 * (pad_face_y_m(0.0) - contact_m)


class BusWorld:
    """The mission's world over the bus; one per mission."""

    def __init__(self, port: Port, senses: Senses, mission_id: str) -> None:
        self.context = _Context(port, senses, threading.Event(), mission_id)
        self._arms = BusArms(self.context)
        self.parcel_name = PARCEL_NAME
        self._gait: GaitName | None = None

    @property
    def arms(self) -> BusArms:
        """The arms, through the arms service."""
        return self._arms

    def cancel(self) -> None:
        """Make the mission's next wait raise MissionCancelledError."""
        self.context.cancel.set()

    def reset(self) -> None:
        """Reset the sim (the robot at the origin, no parcel, no doorstep) and wait for its first state after."""
        senses = self.context.senses
        with senses.changed:
            senses.objects = None
            before_ns = senses.time_ns
        reply = self.sim_control(SimControlRequest(op="reset"))
        after_ns = reply.stamp_ns
        self.context.wait(
            lambda: before_ns <= after_ns or senses.time_ns < before_ns,
            STALL_SLACK_S,
            "waiting for the state after the reset",
        )

    def time_s(self) -> float:
        """Sim time of the latest base state."""
        return self.context.senses.time_ns / NS_PER_S

    def settle(self, duration_s: float) -> None:
        """Stand and let ``duration_s`` pass, then wait (at most :data:`SETTLE_MAX_S` more) for the base to be
        still: the gait's stand centres the feet under the CoM, and the base moves until it has."""
        self.stand()
        self.context.wait_sim(duration_s, "settling")
        senses = self.context.senses
        end_ns = senses.time_ns + round(SETTLE_MAX_S * NS_PER_S)

        def still() -> bool:
            base = senses.base
            if base is None or base.stamp_ns >= end_ns:
                return True
            vx, vy, _ = base.linear_velocity_m_s
            return bool(math.hypot(vx, vy) <= STILL_M_S)

        self.context.wait(still, SETTLE_MAX_S / MIN_REAL_TIME_FACTOR + STALL_SLACK_S, "waiting for the base to settle")

    def spawn_parcel(self, parcel: Parcel, centre_m: Vec3, yaw_rad: float) -> None:
        """Spawn it through ``sim/control``; wait until ``state/objects`` shows it."""
        reply = self.sim_control(
            SimControlRequest(
                op="spawn_parcel",
                parcel_size_m=(parcel.length_m, parcel.width_m, parcel.height_m),
                parcel_mass_kg=parcel.mass_kg,
                parcel_position_m=centre_m,
                parcel_yaw_rad=yaw_rad,
            )
        )
        match = re.search(r"spawned (\S+)", reply.message)
        self.parcel_name = match.group(1) if match else PARCEL_NAME
        senses = self.context.senses
        self.context.wait(
            lambda: senses.objects is not None and self.parcel_name in senses.objects.objects,
            STALL_SLACK_S,
            "waiting for the parcel on state/objects",
        )

    def add_doorstep(self, height_m: float, near_edge_x_m: float) -> None:
        """Lay the doorstep through ``sim/control``."""
        self.sim_control(SimControlRequest(op="add_doorstep", step_height_m=height_m, step_edge_x_m=near_edge_x_m))

    def parcel_pose(self) -> tuple[Vec3, Quat]:
        """The parcel's latest pose from ``state/objects``."""
        senses = self.context.senses
        with senses.changed:
            if senses.objects is None or self.parcel_name not in senses.objects.objects:
                raise ServiceError(f"{self.parcel_name} is not on state/objects", parcel=self.parcel_name)
            pose = senses.objects.objects[self.parcel_name]
            return pose.position_m, pose.orientation_xyzw

    def base_pose(self) -> tuple[Vec3, Quat]:
        """The base's latest pose from ``state/base``."""
        base = self.context.senses.base
        if base is None:
            raise ServiceError("no state/base yet")
        return base.position_m, base.orientation_xyzw

    def joint_positions(self) -> dict[str, float]:
        """The latest measured joint positions."""
        with self.context.senses.changed:
            return dict(self.context.senses.joints)

    def stand(self) -> None:
        """Zero velocity and the stand gait."""
        self._command(Command("stand"))

    def body(self, com_x_m: float | None = None) -> None:
        """The stand's body pose for the gait service, with the CoM its feet centre under (None: the robot's own)."""
        now = self.context.now_ns()
        pose = BodyPoseCommand(stamp_ns=now, height_m=Command().height_m, pitch_rad=0.0, com_x_m=com_x_m)
        self.context.port.publish(CMD_BODY, pose)

    def walk(self, plan: WalkPlan) -> WalkResult:
        """Steer the gait service through the walk's phases (:func:`.route.walk_route`), within the plan's time."""
        com_x_m = walking_com_x_m(plan)
        self.body(com_x_m)
        start_s = self.time_s()
        deadline_s = start_s + plan.timeout_s
        (x, y, _), _ = self.base_pose()
        walking = Walking(lambda steer: self._drive(steer, deadline_s), self._yaw, self.joint_positions, self.time_s)
        arrived = walk_route(Route(plan, (x, y)), walking)
        position, _ = self.base_pose()
        return WalkResult(arrived, position, self._yaw(), self.time_s() - start_s, com_x_m)

    def _drive(self, steer: Steer, deadline_s: float) -> bool:
        """Command ``steer``'s output every steering period until it returns None, then stand for the settle time."""
        while self.time_s() < deadline_s:
            position, _ = self.base_pose()
            command = steer(position, self._yaw())
            if command is None:
                self.stand()
                self.context.wait_sim(SETTLE_S, "standing after the walk")
                return True
            self._command(command)
            self.context.wait_sim(STEER_PERIOD_S, "walking")
        self.stand()
        return False

    def _yaw(self) -> float:
        base = self.context.senses.base
        return 0.0 if base is None else base.yaw_rad

    def _command(self, command: Command) -> None:
        now = self.context.now_ns()
        if command.gait != self._gait:
            self.context.port.publish(CMD_GAIT, GaitCommand(stamp_ns=now, gait=command.gait))
            self._gait = command.gait
        velocity = VelocityCommand(stamp_ns=now, vx_m_s=command.vx_m_s, yaw_rate_rad_s=command.yaw_rate_rad_s)
        self.context.port.publish(CMD_VELOCITY, velocity)

    def sim_control(self, request: SimControlRequest) -> SimControlReply:
        """Query ``sim/control``; raises ServiceError when the sim refuses."""
        reply = self.context.port.sim_control(request)
        if not reply.ok:
            raise ServiceError(f"sim/control {request.op}: {reply.message}", op=request.op)
        return reply
