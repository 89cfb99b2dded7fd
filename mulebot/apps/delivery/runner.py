"""The delivery mission run on an in-process :class:`~mulebot.sim.world.SimWorld`: stage handlers behind the
pure machine.

Each handler does one stage and returns the numbers it measured, or raises a :class:`MulebotError`, which the
loop records as that stage's failure (any other exception propagates after the safe stance). Parcel poses come
from the sim's ground truth (there is no perception yet); everything the arms do is planned from them in the
base frame. Times are sim seconds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mulebot.apps.delivery.handling import carry_and_release, grasp_and_lift, move_arms
from mulebot.apps.delivery.recording import MissionRecorder
from mulebot.apps.delivery.sim_arms import SimArms
from mulebot.errors import MulebotError
from mulebot.robot.pose import stand_leg_targets, stowed_arm_targets
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.commands import GaitName
from mulebot.schemas.mission import StageEvent
from mulebot.services.arms.clearance import Box, Scene, measured_scene
from mulebot.services.arms.transfer import TransferPlan, plan_transfer
from mulebot.services.mission.frames import parcel_report, tilt_rad, to_base
from mulebot.services.mission.machine import DeliveryMachine, Outcome, Stage, StageResult
from mulebot.services.mission.scenario import Scenario
from mulebot.sim.scene import GripMode, ParcelBody, add_doorstep, add_marker, add_parcel, parcel_pose
from mulebot.sim.world import SimWorld

SETTLE_STEPS = 500
LIFTED_CLEAR_M = 0.02
"""The pick-up succeeds when the parcel's bottom is at least this far above where it rested."""
PLACE_TOLERANCE_M = 0.03
UPRIGHT_TOLERANCE_RAD = math.radians(5.0)
Status = Callable[[str], None]
PARCEL_NAME = "parcel_0"
"""The parcel's name in ``state/objects`` (the sim node names its parcels the same way)."""


@dataclass(frozen=True)
class MissionOptions:
    """How to run: the walking gait (None: stay in place), the grip mode, the walk's time bound (s)."""

    gait: GaitName | None = "walk"
    grip: GripMode = "friction"
    walk_timeout_s: float = 90.0


class DeliveryRun:
    """One delivery on one world; :meth:`run` steps the machine through every stage."""

    def __init__(
        self,
        world: SimWorld,
        scenario: Scenario,
        options: MissionOptions,
        status: Status,
        recorder: MissionRecorder | None = None,
    ) -> None:
        self.world = world
        self.recorder = recorder
        self.scenario = scenario
        self.options = options
        self.status = status
        self.arms = SimArms(world, options.grip)
        self.parcel: ParcelBody | None = None
        self.plan: TransferPlan | None = None
        self.handlers: dict[Stage, Callable[[], dict[str, Any]]] = {
            "spawn": self._spawn,
            "pick_up": self._pick_up,
            "place_on_platform": self._place_on_platform,
            "walk": self._walk,
            "take_off": self._take_off,
            "set_down": self._set_down,
            "safe_stance": self._safe_stance,
        }

    def run(self) -> dict[str, Any]:
        """Run every stage; return the machine's summary plus the scenario and the parcel's final pose."""
        machine = DeliveryMachine()
        wall = time.perf_counter()
        while machine.stage is not None:
            stage = machine.stage
            start = self.world.time_ns / 1e9
            self.status(f"[{start:7.2f} s] {stage}: start")
            self._record_stage(stage, "start", start)
            outcome: Outcome
            try:
                detail = self.handlers[stage]()
                outcome = "skipped" if detail.pop("skipped", False) else "ok"
            except MulebotError as exc:
                detail, outcome = {"error": exc.code, "message": exc.message}, "failed"
            end = self.world.time_ns / 1e9
            self._record_stage(stage, outcome, start, detail)
            self.status(
                f"[{end:7.2f} s] {stage}: {outcome}" + (f" ({detail['message']})" if "message" in detail else "")
            )
            machine.advance(StageResult(stage, outcome, start, end - start, detail))
        summary = machine.summary()
        summary["seed"] = self.scenario.seed
        summary["grip"] = self.options.grip
        summary["gait"] = self.options.gait
        summary["wall_s"] = round(time.perf_counter() - wall, 3)
        summary["scenario"] = {
            "parcel_size_m": [
                self.scenario.parcel.length_m,
                self.scenario.parcel.width_m,
                self.scenario.parcel.height_m,
            ],
            "parcel_mass_kg": self.scenario.parcel.mass_kg,
            "step_height_m": round(self.scenario.step_height_m, 4),
            "door_distance_m": round(self.scenario.stop_x_m, 4),
        }
        if self.parcel is not None:
            summary["parcel_final"] = parcel_report(
                *parcel_pose(self.world, self.parcel), self.scenario.doorstep_goal_m
            )
        return summary

    def _record_stage(
        self, stage: Stage, event: StageEvent, start_s: float, detail: dict[str, Any] | None = None
    ) -> None:
        if self.recorder is not None:
            self.recorder.stage(stage, event, start_s, self.world.time_ns, detail or {})

    # --- stages -----------------------------------------------------------------------------------------

    def _spawn(self) -> dict[str, Any]:
        s = self.scenario
        self.world.step(SETTLE_STEPS)
        p = s.parcel
        self.parcel = add_parcel(
            self.world, (p.length_m, p.width_m, p.height_m), p.mass_kg, s.parcel_centre_m, s.parcel_yaw_rad
        )
        self.world.track_object(PARCEL_NAME, self.parcel.body_id, self.parcel.size_m)
        if self.options.gait is not None:  # in place, the doorstep appears once the parcel is off the ground
            self._add_doorstep()
        self.arms.hold(SETTLE_STEPS)
        return {"parcel_centre_m": list(s.parcel_centre_m), "parcel_yaw_rad": round(s.parcel_yaw_rad, 4)}

    def _pick_up(self) -> dict[str, Any]:
        pick = self._parcel_in_base()
        goal = self.scenario.platform_goal_in_base_m()
        self.plan = plan_transfer(self.scenario.parcel, pick, goal, self._scene())
        return self._grasp_and_lift(pick)

    def _place_on_platform(self) -> dict[str, Any]:
        centring = carry_and_release(self.arms, self._plan(), self.scenario.platform_goal_in_base_m()[1])
        position, orientation = parcel_pose(self.world, self._body())
        in_base = self._in_base(position)
        goal = self.scenario.platform_goal_in_base_m()
        error = math.dist(in_base, goal)
        tilt = tilt_rad(orientation)
        self._require(error <= PLACE_TOLERANCE_M and tilt <= UPRIGHT_TOLERANCE_RAD, error, tilt, "platform")
        return {
            "parcel_in_base_m": [round(c, 4) for c in in_base],
            "error_m": round(error, 4),
            "tilt_rad": round(tilt, 4),
            **centring,
        }

    def _walk(self) -> dict[str, Any]:
        gait = self.options.gait
        if gait is None:
            self._add_doorstep()
            return {"skipped": True, "message": "no gait chosen: the doorstep work runs in place"}
        from mulebot.apps.delivery.walker import WalkPlan, walk_waypoints  # the gait cores, only when walking

        sink, robot = (None, DEFAULT_ROBOT) if self.recorder is None else (self.recorder.write, self.recorder.robot)
        plan = WalkPlan(
            self.scenario.waypoints_m,
            gait,
            self.options.walk_timeout_s,
            self.scenario.parcel.mass_kg,
            self._parcel_in_base(),
        )
        result = walk_waypoints(self.world, plan, sink, robot)
        if not result.arrived:
            raise MulebotError(f"the walk did not reach the door within {self.options.walk_timeout_s} s")
        return {
            "base_m": [round(c, 4) for c in result.position_m],
            "yaw_rad": round(result.yaw_rad, 4),
            "com_x_m": round(result.com_x_m, 4),
        }

    def _take_off(self) -> dict[str, Any]:
        pick = self._parcel_in_base()
        goal = self._in_base(self.scenario.doorstep_goal_m)
        step_top = self._in_base((self.scenario.step_edge_x_m, 0.0, self.scenario.step_height_m))
        scene = self._scene().with_box(Box("doorstep", (step_top[0], step_top[0] + 1.0), (-10.0, step_top[2])))
        self.plan = plan_transfer(self.scenario.parcel, pick, (goal[0], 0.0, goal[2]), scene)
        return {"lateral_offset_m": round(goal[1], 4), **self._grasp_and_lift(pick)}

    def _set_down(self) -> dict[str, Any]:
        goal = self._in_base(self.scenario.doorstep_goal_m)
        centring = carry_and_release(self.arms, self._plan(), goal[1])
        position, orientation = parcel_pose(self.world, self._body())
        error = math.dist(position, self.scenario.doorstep_goal_m)
        tilt = tilt_rad(orientation)
        self._require(error <= PLACE_TOLERANCE_M and tilt <= UPRIGHT_TOLERANCE_RAD, error, tilt, "doorstep")
        return {"error_m": round(error, 4), "tilt_rad": round(tilt, 4), **centring}

    def _safe_stance(self) -> dict[str, Any]:
        held = self.arms.contact_m is not None
        self.world.set_joint_targets(stand_leg_targets())
        if not held:
            move_arms(self.arms, stowed_arm_targets())
        self.arms.hold(SETTLE_STEPS)
        return {"holding_parcel": held}

    # --- helpers ----------------------------------------------------------------------------------------

    def _add_doorstep(self) -> None:
        s = self.scenario
        add_doorstep(self.world, s.step_height_m, s.step_edge_x_m)
        for x, y in s.waypoints_m:
            add_marker(self.world, (x, y, 0.01))
        add_marker(self.world, s.doorstep_goal_m, rgba=(0.9, 0.2, 0.2, 0.6))

    def _scene(self) -> Scene:
        """The robot as it stands now (legs at the measured joints), for the arms' clearance checks."""
        return measured_scene(self.world.joint_state().position_rad)

    def _body(self) -> ParcelBody:
        if self.parcel is None:
            raise MulebotError("no parcel in the world")
        return self.parcel

    def _in_base(self, point_in_world_m: tuple[float, float, float]) -> tuple[float, float, float]:
        """A world point in the base frame of the robot as it stands now."""
        base = self.world.base_state()
        return to_base(base.position_m, base.orientation_xyzw, point_in_world_m)

    def _parcel_in_base(self) -> tuple[float, float, float]:
        return self._in_base(parcel_pose(self.world, self._body())[0])

    def _grasp_and_lift(self, pick: tuple[float, float, float]) -> dict[str, Any]:
        plan = self._plan()
        openings = grasp_and_lift(self.arms, plan, self._body())
        rise = self._parcel_in_base()[2] - pick[2]
        if rise < LIFTED_CLEAR_M:
            raise MulebotError(f"the parcel rose only {rise:.3f} m", rise_m=rise)
        return {
            "grasp_pitch_rad": round(plan.pitch_rad, 4),
            "pad_offset_m": [round(c, 4) for c in plan.pad_offset_xz_m],
            "gripper_m": {k: round(v, 4) for k, v in openings.items()},
            "rise_m": round(rise, 4),
            "grip": self.arms.grip,
        }

    def _plan(self) -> TransferPlan:
        if self.plan is None:
            raise MulebotError("no transfer planned")
        return self.plan

    @staticmethod
    def _require(ok: bool, error: float, tilt: float, where: str) -> None:
        if not ok:
            raise MulebotError(
                f"parcel on the {where} is {error:.3f} m from its goal and tilted {math.degrees(tilt):.1f}°",
                error_m=error,
                tilt_rad=tilt,
            )
