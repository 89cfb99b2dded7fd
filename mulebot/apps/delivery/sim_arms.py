"""The arms and grippers driven directly on a :class:`~mulebot.sim.world.SimWorld`: the in-process
:class:`~mulebot.services.mission.ports.MissionArms` (lock-step with the physics).

Trajectories are played one physics step at a time: each step sets the arm targets (which also feeds the
world's command watchdog) and advances the world. While a parcel is clamped, the pads' separation is watched:
the gripper openings add up to ``2 × contact`` while the parcel sits between the pads (it may shift sideways),
and more means a pad closed past the parcel's side: :class:`GraspSlipError`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from mulebot.robot.names import ARM_JOINTS, GRIPPER_JOINTS, gripper_joint
from mulebot.services.arms.errors import GraspSlipError
from mulebot.services.arms.grasp import CONTACT_TOLERANCE_M, centring_openings_m, check_clamped
from mulebot.services.arms.limits import arm_joint_bounds
from mulebot.services.arms.trajectory import Segment, joint_move, quintic
from mulebot.services.arms.transfer import TransferPlan
from mulebot.services.mission.ports import CENTRE_HOLD_S, CENTRE_RAMP_S, GRIPPER_SETTLE_S
from mulebot.sim.scene import GripMode, ParcelBody, release_weld, weld_to_pad
from mulebot.sim.world import SimWorld

HOLD_COMMAND_EVERY = 20
"""While holding still, targets are re-sent this often (steps) to keep the watchdog quiet."""
CHECK_EVERY = 10


class SimArms:
    """Plays arm segments and works the grippers on one world; tracks the clamp."""

    def __init__(self, world: SimWorld, grip: GripMode = "friction") -> None:
        self.world = world
        self.grip = grip
        self.contact_m: float | None = None
        self.parcel: ParcelBody | None = None
        """The parcel in the world, which :meth:`close` clamps (welds, in the constraint grip)."""
        self._weld: int | None = None

    @property
    def holding(self) -> bool:
        """True while the pads clamp a parcel."""
        return self.contact_m is not None

    def follow(self, plan: TransferPlan, before: str, after: str, payload_kg: float) -> None:
        """Play the plan's segment between two consecutive waypoints."""
        self.play(plan.segment(before, after, payload_kg))

    def move_joints(self, goal_rad: dict[str, float], payload_kg: float = 0.0) -> None:
        """A joint move of both arms from their current targets to ``goal_rad`` (rad), carrying ``payload_kg``."""
        bounds = arm_joint_bounds("left", 0.5 * payload_kg) + arm_joint_bounds("right", 0.5 * payload_kg)
        self.play(joint_move(self.arm_targets(), goal_rad, bounds))

    def arm_targets(self) -> dict[str, float]:
        """The arms' current joint targets, rad: where the next segment must start."""
        targets = self.world.targets
        return {name: targets[name] for name in ARM_JOINTS}

    def play(self, segment: Segment) -> None:
        """Follow ``segment`` at the physics rate; raises GraspSlipError if a clamped parcel is lost."""
        steps = max(1, math.ceil(segment.duration_s / self.world.dt_s))
        times = np.arange(steps + 1, dtype=np.float64) * self.world.dt_s
        rows = segment.positions(times)
        for k, row in enumerate(rows):
            self.world.set_joint_targets(dict(zip(segment.joint_names, row.tolist(), strict=True)))
            self.world.step()
            if k % CHECK_EVERY == 0:
                self.check_grip()
        self.check_grip()

    def hold(self, duration_s: float) -> None:
        """Hold the current targets for ``duration_s`` of sim time."""
        self._hold_steps(self._steps(duration_s))

    def _steps(self, duration_s: float) -> int:
        return round(duration_s * self.world.physics_hz)

    def _hold_steps(self, steps: int, extra: Mapping[str, float] | None = None) -> None:
        """Hold the current targets (plus ``extra``) for ``steps`` physics steps."""
        for k in range(steps):
            if k % HOLD_COMMAND_EVERY == 0:
                self.world.set_joint_targets({**self.arm_targets(), **(extra or {})})
            self.world.step()

    def openings_m(self) -> dict[str, float]:
        """Each gripper's measured opening, m."""
        position = self.world.joint_state().position_rad
        return {name: position[name] for name in GRIPPER_JOINTS}

    def centre(self, contact_m: float, centre_y_m: float = 0.0) -> dict[str, float]:
        """Move both pads together to the openings that put the parcel's centre at base y ``centre_y_m``.

        The pad that meets the parcel first pushes it across its support until the other one touches, so a
        parcel that sits off-centre (or drifted between the equal pads during a carry) ends where it should.
        Returns the openings reached.
        """
        goal = {gripper_joint(arm): v for arm, v in centring_openings_m(contact_m, centre_y_m).items()}
        start = {name: self.world.targets[name] for name in GRIPPER_JOINTS}
        for s in quintic(np.arange(1, self._steps(CENTRE_RAMP_S) + 1) / self._steps(CENTRE_RAMP_S)).tolist():
            self.world.set_joint_targets({name: start[name] + s * (goal[name] - start[name]) for name in goal})
            self.world.step()
        self._hold_steps(self._steps(CENTRE_HOLD_S), goal)
        return self.openings_m()

    def close(self, contact_m: float) -> dict[str, float]:
        """Centre the parcel between the arms, close both pads with force (target: the full stroke), and check
        that each stopped on the parcel."""
        self.centre(contact_m)
        stroke = self.world.robot.limits[gripper_joint("left")][1]
        self._hold_steps(self._steps(GRIPPER_SETTLE_S), dict.fromkeys(GRIPPER_JOINTS, stroke))
        openings = self.openings_m()
        check_clamped(openings, contact_m)
        self.contact_m = contact_m
        if self.grip == "constraint" and self.parcel is not None:
            self._weld = weld_to_pad(self.world, self.parcel)
        return openings

    def release(self) -> None:
        """Open both pads fully and forget the clamp."""
        if self._weld is not None:
            release_weld(self.world, self._weld)
            self._weld = None
        self.contact_m = None
        self._hold_steps(self._steps(GRIPPER_SETTLE_S), dict.fromkeys(GRIPPER_JOINTS, 0.0))

    def check_grip(self) -> None:
        """Raise GraspSlipError when the pads have closed past the clamped parcel (no-op when nothing is held)."""
        if self.contact_m is None:
            return
        openings = self.openings_m()
        past = sum(openings.values()) - 2.0 * self.contact_m
        if past > 2.0 * CONTACT_TOLERANCE_M:
            raise GraspSlipError(
                f"the parcel slipped out: the pads closed {past:.4f} m past its sides",
                closed_past_m=past,
                openings_m=openings,
            )
