"""Pick-and-place plans for the clamp: one grasp pitch and pad spot, and the waypoints from grasp to place.

Why a search. With every arm joint limited to ±2.8 rad, the tool pitch ``α = q₁ + q₂ + q₃`` cannot wrap: the
poses that hold a parcel upright at pitch ``α`` form one family, and a pose at ``α − 2π`` (the parcel turned
over once) is another. Tools pointing down (``α = π/2``) reach the ground in front but not the platform, and
the stowed family (``−3π/2``) reaches the platform but not the ground. So the planner searches the grasp pitch
``α`` (every :data:`PITCH_STEP_RAD`) and where on the side face the pads press (an offset from the face centre)
for one family that holds every waypoint of the job. Candidates are tried with the pads nearest the parcel's
centre first (least torque on a friction grip), then farthest from the joint limits; the first that passes
every check wins. Within a family the (q₁, q₂) inside the limits form a convex set (a box cut by the
band ``|α − q₁ − q₂| ≤ 2.8``), so a straight joint-space move between two of its poses stays in the limits
and keeps the pitch: the parcel stays upright.

Waypoints, as pad centres (x, z) in the base frame, the same for both arms:
``approach`` (straight above the grasp, pads open; left out where the family cannot reach it: open pads sit
outboard of the parcel, so a joint move can bring them beside it) → ``grasp`` → close → ``lift`` (straight up)
→ joint move → ``above_place`` → ``place`` (straight down, parcel ``DROP_M`` above its new support) → open.
``lift`` and ``above_place`` rise the highest of :data:`RISES_M` that the family reaches. Straight segments
must solve on one branch, and the arms (joints, tool, pad corners) must clear the ground and extras by
``clearance.ARM_MARGIN_M``. The carry from ``lift`` to ``above_place`` is planned by
:func:`.carry.plan_carry` (straight joint legs through ``via0``, ``via1``, ...) so that the
parcel clears the robot, the ground and the extras by ``clearance.MARGIN_M``. After the release the caller
moves the open arms away (e.g. to the stow pose).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from mulebot.errors import KinematicsError
from mulebot.robot.kinematics import BranchChoice, arm_ik, tool_in_base_batch
from mulebot.robot.limb import FloatArray
from mulebot.robot.names import ARMS, ArmName, arm_joints
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.services.arms.carry import plan_carry
from mulebot.services.arms.clearance import ARM_MARGIN_M, MARGIN_M, Scene, arm_gaps_m, legs_only
from mulebot.services.arms.errors import GraspError, TrajectoryError
from mulebot.services.arms.grasp import Parcel, pad_centre_offset_m, tool_for_pad_centre
from mulebot.services.arms.limits import DEFAULT_SPEED_FRACTION, arm_joint_bounds
from mulebot.services.arms.parcel_gaps import Clamp, carry_clearance_m, carry_free, carry_gaps_m
from mulebot.services.arms.trajectory import Segment, ToolGoal, joint_move, line_move

Vec3 = tuple[float, float, float]
XZ = tuple[float, float]
RISES_M = (0.05, 0.035, 0.025)
"""Heights tried, highest first, for lifting the parcel off its support and for hovering above the new one."""
DROP_M = 0.003
APPROACH_M = 0.05
PITCH_STEP_RAD = math.radians(2.5)
OFFSET_FRACTION = 0.75
"""Pad offsets tried: 0 and ±this fraction of the room the pad has on the face, along x and z."""
PATH_SAMPLES = 60
CLAMPED_LINES = (("grasp", "lift"), ("above_place", "place"))
"""The straight segments that move the clamped parcel: besides the arms, the parcel must clear the legs there
(its support, which it leaves or reaches, is left out)."""
CARRY_SPEED_FRACTION = 0.25
"""Speed fraction (of the spec's joint speeds, see :mod:`.limits`) while a parcel is clamped: the
friction grip must also hold the parcel against the carry's accelerations."""
Joints = dict[str, float]


@dataclass(frozen=True)
class TransferPlan:
    """A planned pick-and-place: grasp pitch, pad offset from the parcel centre, the waypoints and their joints."""

    parcel: Parcel
    pitch_rad: float
    pad_offset_xz_m: XZ
    waypoints: tuple[str, ...]
    pads_xz_m: dict[str, XZ]
    joints: dict[str, Joints]
    joint_margin_rad: float
    clearance_m: float
    carry_tilt_rad: float = 0.0

    @property
    def clamp(self) -> Clamp:
        """The parcel as held: what the carry's clearance checks need."""
        return Clamp(self.parcel, self.pad_offset_xz_m, self.pitch_rad)

    def tools(self, waypoint: str) -> dict[ArmName, ToolGoal]:
        """Each arm's tool goal at ``waypoint``."""
        pad = self.pads_xz_m[waypoint]
        return {arm: ToolGoal(tool_for_pad_centre(arm, pad, self.pitch_rad), self.pitch_rad) for arm in ARMS}

    def segment(self, before: str, after: str, payload_kg: float = 0.0, spec: RobotSpec = DEFAULT_SPEC) -> Segment:
        """The timed move between two consecutive waypoints: a joint move for the carry, else a tool line."""
        speed = CARRY_SPEED_FRACTION if payload_kg > 0.0 else DEFAULT_SPEED_FRACTION
        share = 0.5 * payload_kg
        bounds = arm_joint_bounds("left", share, speed, spec=spec) + arm_joint_bounds("right", share, speed, spec=spec)
        if before == "lift" or before.startswith("via"):
            return joint_move(self.joints[before], self.joints[after], bounds)
        return line_move(self.joints[before], self.tools(after), bounds)


def _solve_family(pad_xz: XZ, pitch: float, spec: RobotSpec) -> tuple[Joints, float] | None:
    """Both arms' joints with the pad centre at ``pad_xz`` in the family of unwrapped pitch ``pitch``, and margin."""
    best: tuple[Joints, float] | None = None
    for branch in ("up", "down"):
        joints: Joints = {}
        margin = math.inf
        for arm in ARMS:
            try:
                solution = arm_ik(arm, tool_for_pad_centre(arm, pad_xz, pitch, spec), pitch, BranchChoice(branch), spec)
            except KinematicsError:
                break
            if abs(sum(solution.angles_rad) - pitch) > 1e-6:
                break
            joints.update(solution.joints())
            limits = (spec.arm.shoulder_limit, spec.arm.elbow_limit, spec.arm.wrist_limit)
            margin = min(
                margin, *(min(a - lim.lower, lim.upper - a) for a, lim in zip(solution.angles_rad, limits, strict=True))
            )
        else:
            if best is None or margin > best[1]:
                best = (joints, margin)
    return best


def _highest(
    base: XZ, rises: tuple[float, ...], pitch: float, spec: RobotSpec
) -> tuple[XZ, tuple[Joints, float]] | None:
    for rise in rises:
        pad = (base[0], base[1] + rise)
        solved = _solve_family(pad, pitch, spec)
        if solved is not None:
            return pad, solved
    return None


@dataclass(frozen=True)
class _Candidate:
    names: tuple[str, ...]
    pads: dict[str, XZ]
    joints: dict[str, Joints]
    margin_rad: float


def _candidate(pick: Vec3, place: Vec3, pitch: float, offset_xz_m: XZ, spec: RobotSpec) -> _Candidate | None:
    """The waypoints (pads, joints) and joint margin of one (pitch, pad offset), or None when one is out of reach."""
    dx, dz = offset_xz_m
    grasp = (pick[0] + dx, pick[2] + dz)
    place_pad = (place[0] + dx, place[2] + dz + DROP_M)
    fixed = {"grasp": _solve_family(grasp, pitch, spec), "place": _solve_family(place_pad, pitch, spec)}
    lift = _highest(grasp, RISES_M, pitch, spec)
    above = _highest(place_pad, RISES_M, pitch, spec)
    if lift is None or above is None or fixed["grasp"] is None or fixed["place"] is None:
        return None
    pads = {"grasp": grasp, "lift": lift[0], "above_place": above[0], "place": place_pad}
    solved = {"grasp": fixed["grasp"], "lift": lift[1], "above_place": above[1], "place": fixed["place"]}
    approach = _highest(grasp, (APPROACH_M,), pitch, spec)
    names: tuple[str, ...] = ("grasp", "lift", "above_place", "place")
    if approach is not None:
        pads["approach"], solved["approach"] = approach
        names = ("approach", *names)
    margin = min(s[1] for s in solved.values())
    return _Candidate(names, pads, {name: s[0] for name, s in solved.items()}, margin)


def plan_transfer(
    parcel: Parcel, pick_centre_m: Vec3, place_centre_m: Vec3, scene: Scene, spec: RobotSpec = DEFAULT_SPEC
) -> TransferPlan:
    """Plan moving ``parcel`` from resting with its centre at ``pick_centre_m`` to resting at ``place_centre_m``.

    Both centres are in the base frame, the parcel upright and square to the base (its sides parallel to the
    arm planes). Raises :class:`GraspError` (with how many candidates reached every waypoint and why the best
    of them failed) when no grasp pitch and pad spot hold the whole job.
    """
    if not all(math.isfinite(c) for c in (*pick_centre_m, *place_centre_m)):
        raise GraspError("pick and place centres must be finite")
    room_x = max(0.0, 0.5 * (parcel.length_m - spec.arm.pad_length_m)) * OFFSET_FRACTION
    room_z = max(0.0, 0.5 * (parcel.height_m - spec.arm.pad_height_m)) * OFFSET_FRACTION
    ranked: list[tuple[float, XZ, _Candidate]] = []
    total = 0
    for pitch in np.arange(-math.pi, math.pi, PITCH_STEP_RAD):
        for offset in ((dx, dz) for dx in (0.0, -room_x, room_x) for dz in (0.0, -room_z, room_z)):
            total += 1
            found = _candidate(pick_centre_m, place_centre_m, float(pitch), offset, spec)
            if found is not None:
                ranked.append((float(pitch), offset, found))
    ranked.sort(key=lambda r: (round(math.hypot(*r[1]), 4), -r[2].margin_rad))  # pads near the CoM, then margin
    reasons: list[str] = []
    for pitch, offset, c in ranked:
        plan = TransferPlan(parcel, pitch, offset, c.names, c.pads, c.joints, c.margin_rad, math.nan)
        try:
            return _check(plan, scene, spec)
        except (TrajectoryError, GraspError) as exc:
            reasons.append(exc.message)
    raise GraspError(
        f"no grasp pitch and pad spot carries the parcel from {pick_centre_m} to {place_centre_m} "
        f"({len(ranked)} of {total} candidates reach every waypoint"
        + (f"; the best failed: {reasons[0]}" if reasons else "")
        + ")",
        candidates_reaching=len(ranked),
        first_failure=reasons[0] if reasons else None,
    )


def _check(plan: TransferPlan, scene: Scene, spec: RobotSpec) -> TransferPlan:
    """Check every straight segment, then find a carry (direct, else through a via pose); return the final plan."""
    s = np.linspace(0.0, 1.0, PATH_SAMPLES)
    names = plan.waypoints
    legs = legs_only(scene)
    for before, after in itertools.pairwise(names):
        if (before, after) == ("lift", "above_place"):  # the carry: planned below
            continue
        q = plan.segment(before, after, spec=spec).path(s)
        gap = float(arm_gaps_m(scene, "left", q[:, 0:3], spec).min())  # the arms mirror each other
        if gap < ARM_MARGIN_M:
            raise GraspError(f"{before} → {after}: an arm comes within {gap:.3f} m of the ground", arm_gap_m=gap)
        if (before, after) in CLAMPED_LINES:
            parcel_gap = float(carry_gaps_m(plan.clamp, q[:, 0:3], legs, spec)[1].min())
            if parcel_gap < MARGIN_M:
                raise GraspError(
                    f"{before} → {after}: the parcel comes within {parcel_gap:.3f} m of a leg", parcel_gap_m=parcel_gap
                )
    start, goal = _left(plan.joints["lift"]), _left(plan.joints["above_place"])
    carry = plan_carry(start, goal, plan.pitch_rad, lambda q: carry_free(plan.clamp, q, scene, spec), spec)
    vias = carry.poses_rad[1:-1]
    names_via = tuple(f"via{i}" for i in range(len(vias)))
    index = names.index("above_place")
    joints = dict(plan.joints)
    pads = dict(plan.pads_xz_m)
    for name, pose in zip(names_via, vias, strict=True):
        joints[name] = dict(zip(arm_joints("left") + arm_joints("right"), (*pose, *pose), strict=True))
        pads[name] = _pad_of(pose, spec)
    return replace(
        plan,
        waypoints=(*names[:index], *names_via, *names[index:]),
        joints=joints,
        pads_xz_m=pads,
        carry_tilt_rad=carry.max_tilt_rad,
        clearance_m=carry_clearance_m(plan.clamp, carry.poses_rad, scene, spec),
    )


def _left(joints: Joints) -> FloatArray:
    return np.array([joints[n] for n in arm_joints("left")])


def _pad_of(left_rad: FloatArray, spec: RobotSpec) -> XZ:
    tools, pitch = tool_in_base_batch("left", left_rad[None, :], spec)
    dx, dz = pad_centre_offset_m(float(pitch[0]), spec)
    return (float(tools[0, 0] + dx), float(tools[0, 2] + dz))
