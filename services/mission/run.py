"""The delivery's stages on a :class:`.ports.MissionWorld`, behind the pure machine (:mod:`.machine`).

Each handler does one stage and returns the numbers it measured, or raises a :class:`MulebotError`, which the
loop records as that stage's failure and answers with the safe stance (any other exception propagates). The
parcel's pose comes from the world's ``state/objects`` (there is no perception yet); everything the arms do is
planned from it in the base frame. Times are sim seconds. The same code runs in the mission service over the
bus and in process on the sim core: only the world differs.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from mulebot.errors import MissionCancelledError, MulebotError
from mulebot.robot.pose import stowed_arm_targets
from mulebot.schemas.commands import GaitName
from mulebot.schemas.mission import MissionStage, StageEvent
from mulebot.services.arms.clearance import Box, Scene, measured_scene
from mulebot.services.arms.transfer import TransferPlan, plan_transfer
from mulebot.services.mission.frames import parcel_report, tilt_rad, to_base
from mulebot.services.mission.handling import carry_and_release, grasp_and_lift
from mulebot.services.mission.machine import DeliveryMachine, Outcome, Stage, StageResult
from mulebot.services.mission.ports import MissionWorld, Vec3
from mulebot.services.mission.route import WalkPlan
from mulebot.services.mission.scenario import Scenario

SETTLE_S = 0.5
"""The world settles this long (sim time) before the parcel appears, and again after it lands."""
LIFTED_CLEAR_M = 0.02
"""The pick-up succeeds when the parcel's bottom is at least this far above where it rested."""
PLACE_TOLERANCE_M = 0.03
UPRIGHT_TOLERANCE_RAD = math.radians(5.0)
Status = Callable[[str], None]
StageSink = Callable[[Stage, StageEvent, float, Mapping[str, Any]], None]
"""Told of each stage transition: the stage, the event, the stage's start (sim s) and, at its end, its detail."""


@dataclass(frozen=True)
class MissionOptions:
    """How to run: the walking gait (None: stay in place) and the walk's time bound (s of sim time)."""

    gait: GaitName | None = "walk"
    walk_timeout_s: float = 90.0


def stage_message(
    stage: Stage, event: StageEvent, start_s: float, stamp_ns: int, detail: Mapping[str, Any]
) -> MissionStage:
    """The ``mission/stage`` message for a transition at ``stamp_ns`` of a stage begun at ``start_s`` (sim s);
    an ended stage's ``detail`` may carry its error code and message."""
    return MissionStage(
        stamp_ns=stamp_ns,
        stage=stage,
        event=event,
        duration_s=max(0.0, stamp_ns / 1e9 - start_s),
        error=detail.get("error"),
        message=str(detail.get("message", "")),
    )


class DeliveryRun:
    """One delivery in one world; :meth:`run` steps the machine through every stage."""

    def __init__(
        self,
        world: MissionWorld,
        scenario: Scenario,
        options: MissionOptions,
        status: Status,
        on_stage: StageSink | None = None,
    ) -> None:
        self.world = world
        self.scenario = scenario
        self.options = options
        self.status = status
        self.on_stage = on_stage
        self.stage: Stage | None = None
        self.cancelled = False
        self.plan: TransferPlan | None = None
        self.parcel_placed = False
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
        sim_start = self.world.time_s()
        while machine.stage is not None:
            machine.advance(self._run_stage(machine.stage))
        self.stage = None
        summary = machine.summary()
        if self.cancelled:
            summary["status"] = "cancelled"
        wall_s = time.perf_counter() - wall
        sim_s = self.world.time_s() - sim_start
        summary.update(
            seed=self.scenario.seed,
            gait=self.options.gait,
            wall_s=round(wall_s, 3),
            sim_s=round(sim_s, 3),
            real_time_factor=round(sim_s / wall_s, 3) if wall_s > 0.0 else None,
            scenario=self._scenario_summary(),
        )
        if self.parcel_placed:
            summary["parcel_final"] = parcel_report(*self.world.parcel_pose(), self.scenario.doorstep_goal_m)
        return summary

    def _run_stage(self, stage: Stage) -> StageResult:
        """Run one stage's handler; its result, failed with the error's code when it raised a MulebotError."""
        self.stage = stage
        start = self.world.time_s()
        self.status(f"[{start:7.2f} s] {stage}: start")
        self._tell(stage, "start", start, {})
        outcome: Outcome
        try:
            detail = self.handlers[stage]()
            outcome = "skipped" if detail.pop("skipped", False) else "ok"
        except MulebotError as exc:
            self.cancelled = self.cancelled or isinstance(exc, MissionCancelledError)
            detail, outcome = {"error": exc.code, "message": exc.message}, "failed"
        end = self.world.time_s()
        self._tell(stage, outcome, start, detail)
        self.status(f"[{end:7.2f} s] {stage}: {outcome}" + (f" ({detail['message']})" if "message" in detail else ""))
        return StageResult(stage, outcome, start, end - start, detail)

    def _tell(self, stage: Stage, event: StageEvent, start_s: float, detail: Mapping[str, Any]) -> None:
        if self.on_stage is not None:
            self.on_stage(stage, event, start_s, detail)

    def _scenario_summary(self) -> dict[str, Any]:
        s = self.scenario
        return {
            "parcel_size_m": [s.parcel.length_m, s.parcel.width_m, s.parcel.height_m],
            "parcel_mass_kg": s.parcel.mass_kg,
            "step_height_m": round(s.step_height_m, 4),
            "door_distance_m": round(s.stop_x_m, 4),
        }

    # --- stages -----------------------------------------------------------------------------------------

    def _spawn(self) -> dict[str, Any]:
        s = self.scenario
        self.world.settle(SETTLE_S)
        (x, y, _), _ = self.world.base_pose()
        self.world.spawn_parcel(s.parcel, s.parcel_centre_m, s.parcel_yaw_rad)
        self.parcel_placed = True
        if self.options.gait is not None:  # in place, the doorstep appears once the parcel is off the ground
            self.world.add_doorstep(s.step_height_m, s.step_edge_x_m)
        self.world.arms.hold(SETTLE_S)
        return {
            "robot_at_m": [round(x, 4), round(y, 4)],
            "parcel_centre_m": list(s.parcel_centre_m),
            "parcel_yaw_rad": round(s.parcel_yaw_rad, 4),
        }

    def _pick_up(self) -> dict[str, Any]:
        pick = self._parcel_in_base()
        goal = self.scenario.platform_goal_in_base_m()
        self.plan = plan_transfer(self.scenario.parcel, pick, goal, self._scene())
        return {"pick_in_base_m": [round(c, 4) for c in pick], **self._grasp_and_lift(pick)}

    def _place_on_platform(self) -> dict[str, Any]:
        goal = self.scenario.platform_goal_in_base_m()
        centring = carry_and_release(self.world.arms, self._plan(), goal[1])
        position, orientation = self.world.parcel_pose()
        in_base = self._in_base(position)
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
            self.world.add_doorstep(self.scenario.step_height_m, self.scenario.step_edge_x_m)
            return {"skipped": True, "message": "no gait chosen: the doorstep work runs in place"}
        plan = WalkPlan(
            self.scenario.waypoints_m,
            gait,
            self.options.walk_timeout_s,
            self.scenario.parcel.mass_kg,
            self._parcel_in_base(),
        )
        result = self.world.walk(plan)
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
        centring = carry_and_release(self.world.arms, self._plan(), goal[1])
        position, orientation = self.world.parcel_pose()
        error = math.dist(position, self.scenario.doorstep_goal_m)
        tilt = tilt_rad(orientation)
        self._require(error <= PLACE_TOLERANCE_M and tilt <= UPRIGHT_TOLERANCE_RAD, error, tilt, "doorstep")
        return {"error_m": round(error, 4), "tilt_rad": round(tilt, 4), **centring}

    def _safe_stance(self) -> dict[str, Any]:
        arms = self.world.arms
        held = arms.holding
        self.world.stand()
        if not held:
            arms.move_joints(stowed_arm_targets())
        arms.hold(SETTLE_S)
        return {"holding_parcel": held}

    # --- helpers ----------------------------------------------------------------------------------------

    def _scene(self) -> Scene:
        """The robot as it stands now (legs at the measured joints), for the arms' clearance checks."""
        return measured_scene(self.world.joint_positions())

    def _in_base(self, point_in_world_m: Vec3) -> Vec3:
        """A world point in the base frame of the robot as it stands now."""
        position, orientation = self.world.base_pose()
        return to_base(position, orientation, point_in_world_m)

    def _parcel_in_base(self) -> Vec3:
        return self._in_base(self.world.parcel_pose()[0])

    def _grasp_and_lift(self, pick: Vec3) -> dict[str, Any]:
        plan = self._plan()
        openings = grasp_and_lift(self.world.arms, plan)
        rise = self._parcel_in_base()[2] - pick[2]
        if rise < LIFTED_CLEAR_M:
            raise MulebotError(f"the parcel rose only {rise:.3f} m", rise_m=rise)
        return {
            "grasp_pitch_rad": round(plan.pitch_rad, 4),
            "pad_offset_m": [round(c, 4) for c in plan.pad_offset_xz_m],
            "gripper_m": {k: round(v, 4) for k, v in openings.items()},
            "rise_m": round(rise, 4),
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
