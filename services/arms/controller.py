"""The arm controller's pure core: goals in, timed joint targets and statuses out; the caller brings the clock.

:meth:`ArmController.accept` plans a goal from the latest measured joints (IK with the nearest branch, then a
joint move or straight tool lines, see :mod:`.trajectory`); a goal that cannot be planned fails at
once with the error's code. :meth:`ArmController.tick` samples the active trajectory at ``now_ns`` and, while a
parcel is clamped (``clamp_width_m``), checks the measured pad separation for a slip.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mulebot.errors import MulebotError
from mulebot.robot.kinematics import BranchChoice, arm_ik
from mulebot.robot.names import ARMS, GRIPPER_JOINTS, arm_joints, gripper_joint
from mulebot.schemas.arms import ArmGoal, ArmStatus
from mulebot.services.arms.errors import GraspSlipError, TrajectoryError
from mulebot.services.arms.grasp import CONTACT_TOLERANCE_M, Parcel, contact_opening_m
from mulebot.services.arms.limits import arm_joint_bounds
from mulebot.services.arms.trajectory import Segment, ToolGoal, joint_move, line_move

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class Tick:
    """One control step: arm joint targets (None when idle), gripper targets (None: unchanged), a status or None."""

    arms_rad: dict[str, float] | None
    grippers_m: dict[str, float] | None
    status: ArmStatus | None


class ArmController:
    """Holds the active goal and trajectory; emits targets for the arms of the goal."""

    def __init__(self) -> None:
        self.goal: ArmGoal | None = None
        self.segment: Segment | None = None
        self.started_ns = 0
        self._gripper_pending: dict[str, float] | None = None
        self._contact_m: float | None = None
        self._finished = True

    def accept(self, goal: ArmGoal, measured_rad: Mapping[str, float], now_ns: int) -> ArmStatus:
        """Plan ``goal`` from the measured joints; the first status (moving, or failed with the error's code)."""
        self.goal, self.segment, self.started_ns, self._finished = goal, None, now_ns, True
        try:
            self.segment = self._plan(goal, measured_rad)
        except MulebotError as exc:
            return self._status(now_ns, "failed", 0.0, exc.code, exc.message)
        self._finished = False
        self._gripper_pending = (
            None if goal.gripper_m is None else {gripper_joint(arm): value for arm, value in goal.gripper_m.items()}
        )
        self._contact_m = None if goal.clamp_width_m is None else contact_opening_m(Parcel(width_m=goal.clamp_width_m))
        return self._status(now_ns, "moving", 0.0)

    def tick(self, now_ns: int, measured_rad: Mapping[str, float]) -> Tick:
        """Targets at ``now_ns`` and, when the goal ends or fails now, its status."""
        grippers, self._gripper_pending = self._gripper_pending, None
        if self.segment is None or self._finished:
            return Tick(None, grippers, None)
        if self._contact_m is not None and all(name in measured_rad for name in GRIPPER_JOINTS):
            past = sum(measured_rad[name] for name in GRIPPER_JOINTS) - 2.0 * self._contact_m
            if past > 2.0 * CONTACT_TOLERANCE_M:
                self._finished = True
                error = GraspSlipError(f"the parcel slipped: the pads closed {past:.4f} m past it", closed_past_m=past)
                return Tick(
                    None, grippers, self._status(now_ns, "failed", self._progress(now_ns), error.code, error.message)
                )
        elapsed_s = max(0.0, (now_ns - self.started_ns) / NS_PER_S)
        row = self.segment.positions(np.array([elapsed_s]))[0]
        targets = {name: float(v) for name, v in zip(self.segment.joint_names, row, strict=True)}
        status = None
        if elapsed_s >= self.segment.duration_s:
            self._finished = True
            status = self._status(now_ns, "done", 1.0)
        return Tick(targets, grippers, status)

    def _plan(self, goal: ArmGoal, measured: Mapping[str, float]) -> Segment:
        arms = tuple(arm for arm in ARMS if arm in goal.tools)
        names = [n for arm in arms for n in arm_joints(arm)]
        missing = [n for n in names if n not in measured]
        if missing:
            raise TrajectoryError(f"no measured angle yet for {missing}", missing=missing)
        share = 0.5 * goal.payload_kg if len(arms) == 2 else goal.payload_kg
        bounds = tuple(b for arm in arms for b in arm_joint_bounds(arm, share, goal.speed_fraction))
        start = {n: measured[n] for n in names}
        if goal.path == "line":
            tools = {}
            for arm in arms:
                target = goal.tools[arm]
                pitch = arm_ik(arm, target.tool_in_base_m, target.pitch_rad).pitch_rad  # checks reach at the goal
                tools[arm] = ToolGoal(target.tool_in_base_m, pitch)
            return line_move(start, tools, bounds)
        final: dict[str, float] = {}
        for arm in arms:
            target = goal.tools[arm]
            current = {n: measured[n] for n in arm_joints(arm)}
            final.update(
                arm_ik(arm, target.tool_in_base_m, target.pitch_rad, BranchChoice(current_rad=current)).joints()
            )
        return joint_move(start, final, bounds)

    def _progress(self, now_ns: int) -> float:
        if self.segment is None or self.segment.duration_s <= 0.0:
            return 1.0
        return min(1.0, max(0.0, (now_ns - self.started_ns) / NS_PER_S / self.segment.duration_s))

    def _status(
        self, now_ns: int, state: str, progress: float, error: str | None = None, message: str = ""
    ) -> ArmStatus:
        assert self.goal is not None
        duration = 0.0 if self.segment is None else self.segment.duration_s
        return ArmStatus(
            stamp_ns=now_ns,
            goal_id=self.goal.goal_id,
            state=state,  # type: ignore[arg-type]
            progress=progress,
            duration_s=duration,
            error=error,
            message=message,
        )
