"""The arm controller's pure core: goals in, timed joint targets and statuses out; the caller brings the clock.

:meth:`ArmController.accept` plans a goal from where the joints are commanded to be (their last targets; the
measured angles for joints never commanded), so a new goal starts without a jump in the command: IK with the
nearest branch, then a joint move or straight tool lines (see :mod:`.trajectory`), or a joint move to given
joint targets, plus a smooth gripper ramp. A goal that cannot be planned fails at once with the error's code.
:meth:`ArmController.tick` samples the active trajectory at ``now_ns`` (holding its end until the goal's hold
time is over) and, while a parcel is clamped (``clamp_width_m``), checks the measured pad separation for a slip.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from mulebot.errors import MulebotError
from mulebot.robot.kinematics import BranchChoice, arm_ik
from mulebot.robot.names import ARMS, GRIPPER_JOINTS, arm_joints, gripper_joint
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.arms import ArmGoal, ArmStatus
from mulebot.services.arms.errors import GraspSlipError, TrajectoryError
from mulebot.services.arms.grasp import CONTACT_TOLERANCE_M, Parcel, contact_opening_m
from mulebot.services.arms.limits import arm_joint_bounds
from mulebot.services.arms.trajectory import Segment, ToolGoal, joint_move, line_move, quintic

NS_PER_S = 1_000_000_000
SLOPE_DT_S = 0.001
"""The trajectory's velocity is its forward difference over this time."""


@dataclass(frozen=True)
class Tick:
    """One control step: arm joint targets (None when idle) and their velocities (rad/s), gripper targets (None:
    unchanged), a status or None."""

    arms_rad: dict[str, float] | None
    grippers_m: dict[str, float] | None
    status: ArmStatus | None
    arms_rad_s: dict[str, float] | None = None


class ArmController:
    """Holds the active goal, its arm trajectory and gripper ramp; emits targets for them."""

    def __init__(self) -> None:
        self.goal: ArmGoal | None = None
        self.segment: Segment | None = None
        self.started_ns = 0
        self.duration_s = 0.0
        self._ramp: _GripperRamp | None = None
        self._contact_m: float | None = None
        self._finished = True

    def accept(self, goal: ArmGoal, start_rad: Mapping[str, float], now_ns: int) -> ArmStatus:
        """Plan ``goal`` from ``start_rad`` (the joints' last targets, else their measured values); the first
        status: moving, or failed with the error's code."""
        self.goal, self.segment, self.started_ns, self._finished = goal, None, now_ns, True
        self._ramp, self.duration_s = None, 0.0
        try:
            self.segment = self._plan(goal, start_rad)
            self._ramp = None if goal.gripper_m is None else _GripperRamp.start(goal, start_rad)
        except MulebotError as exc:
            return self._status(now_ns, "failed", 0.0, exc.code, exc.message)
        moves = [0.0 if self.segment is None else self.segment.duration_s, goal.gripper_ramp_s]
        self.duration_s = max(moves) + goal.hold_s
        self._finished = False
        self._contact_m = None if goal.clamp_width_m is None else contact_opening_m(Parcel(width_m=goal.clamp_width_m))
        return self._status(now_ns, "moving", 0.0)

    @property
    def active(self) -> bool:
        """True while a goal runs: only then does :meth:`tick` emit targets or read the measured joints."""
        return self.goal is not None and not self._finished

    def tick(self, now_ns: int, measured_rad: Mapping[str, float]) -> Tick:
        """Targets at ``now_ns`` and, when the goal ends or fails now, its status."""
        if self.goal is None or self._finished:
            return Tick(None, None, None)
        if now_ns < self.started_ns:  # the sim's time went back (a reset): the goal starts over from now
            self.started_ns = now_ns
        elapsed_s = (now_ns - self.started_ns) / NS_PER_S
        grippers = None if self._ramp is None else self._ramp.at(elapsed_s)
        if self._ramp is not None and elapsed_s >= self._ramp.ramp_s:
            self._ramp = None  # the final openings went out: the sim holds them
        if self._contact_m is not None and all(name in measured_rad for name in GRIPPER_JOINTS):
            past = sum(measured_rad[name] for name in GRIPPER_JOINTS) - 2.0 * self._contact_m
            if past > 2.0 * CONTACT_TOLERANCE_M:
                self._finished = True
                error = GraspSlipError(f"the parcel slipped: the pads closed {past:.4f} m past it", closed_past_m=past)
                return Tick(
                    None, grippers, self._status(now_ns, "failed", self._progress(now_ns), error.code, error.message)
                )
        targets = velocities = None
        if self.segment is not None:
            segment = self.segment
            t_s = min(elapsed_s, segment.duration_s)
            after_s = min(t_s + SLOPE_DT_S, segment.duration_s)
            rows = segment.positions(np.array([t_s, after_s]))
            slope = (rows[1] - rows[0]) / SLOPE_DT_S if after_s > t_s else np.zeros_like(rows[0])
            targets = {name: float(v) for name, v in zip(segment.joint_names, rows[0], strict=True)}
            velocities = {name: float(v) for name, v in zip(segment.joint_names, slope, strict=True)}
        status = None
        if elapsed_s >= self.duration_s:
            self._finished = True
            status = self._status(now_ns, "done", 1.0)
        return Tick(targets, grippers, status, velocities)

    def _plan(self, goal: ArmGoal, start: Mapping[str, float]) -> Segment | None:
        if goal.joints_rad:
            arms = tuple(arm for arm in ARMS if any(name in goal.joints_rad for name in arm_joints(arm)))
            unknown = sorted(set(goal.joints_rad) - {n for arm in ARMS for n in arm_joints(arm)})
            if unknown:
                raise TrajectoryError(f"not arm joints: {unknown}", unknown=unknown)
        else:
            arms = tuple(arm for arm in ARMS if arm in goal.tools)
        if not arms:
            return None
        names = [n for arm in arms for n in arm_joints(arm)]
        missing = [n for n in names if n not in start]
        if missing:
            raise TrajectoryError(f"no measured angle yet for {missing}", missing=missing)
        share = 0.5 * goal.payload_kg if len(arms) == 2 else goal.payload_kg
        bounds = tuple(b for arm in arms for b in arm_joint_bounds(arm, share, goal.speed_fraction))
        begin = {n: start[n] for n in names}
        if goal.joints_rad:
            return joint_move(begin, {n: goal.joints_rad.get(n, begin[n]) for n in names}, bounds)
        if goal.path == "line":
            tools = {}
            for arm in arms:
                target = goal.tools[arm]
                pitch = arm_ik(arm, target.tool_in_base_m, target.pitch_rad).pitch_rad  # checks reach at the goal
                tools[arm] = ToolGoal(target.tool_in_base_m, pitch)
            return line_move(begin, tools, bounds)
        final: dict[str, float] = {}
        for arm in arms:
            target = goal.tools[arm]
            current = {n: start[n] for n in arm_joints(arm)}
            final.update(
                arm_ik(arm, target.tool_in_base_m, target.pitch_rad, BranchChoice(current_rad=current)).joints()
            )
        return joint_move(begin, final, bounds)

    def _progress(self, now_ns: int) -> float:
        if self.duration_s <= 0.0:
            return 1.0
        return min(1.0, max(0.0, (now_ns - self.started_ns) / NS_PER_S / self.duration_s))

    def _status(
        self, now_ns: int, state: str, progress: float, error: str | None = None, message: str = ""
    ) -> ArmStatus:
        assert self.goal is not None
        return ArmStatus(
            stamp_ns=now_ns,
            goal_id=self.goal.goal_id,
            state=state,  # type: ignore[arg-type]
            progress=progress,
            duration_s=self.duration_s,
            error=error,
            message=message,
        )


@dataclass(frozen=True)
class _GripperRamp:
    """The grippers' move of one goal: from their start openings to the goal's over ``ramp_s`` (quintic)."""

    start_m: dict[str, float]
    goal_m: dict[str, float]
    ramp_s: float

    @staticmethod
    def start(goal: ArmGoal, start_rad: Mapping[str, float]) -> _GripperRamp:
        assert goal.gripper_m is not None
        goal_m = {gripper_joint(arm): value for arm, value in goal.gripper_m.items()}
        if goal.gripper_ramp_s > 0.0:
            missing = [n for n in goal_m if n not in start_rad]
            if missing:
                raise TrajectoryError(f"no measured opening yet for {missing}", missing=missing)
        limit = DEFAULT_SPEC.arm.gripper_limit
        # a measured opening can sit a hair outside the range (a pad pressed into a parcel); the sim refuses a
        # target there, so the ramp starts from the nearest opening inside it
        start_m = {n: min(limit.upper, max(limit.lower, start_rad.get(n, 0.0))) for n in goal_m}
        return _GripperRamp(start_m, goal_m, goal.gripper_ramp_s)

    def at(self, elapsed_s: float) -> dict[str, float]:
        """The gripper targets ``elapsed_s`` into the goal, m."""
        if self.ramp_s <= 0.0 or elapsed_s >= self.ramp_s:
            return dict(self.goal_m)
        s = float(quintic(np.array([elapsed_s / self.ramp_s]))[0])
        return {n: self.start_m[n] + s * (self.goal_m[n] - self.start_m[n]) for n in self.goal_m}
