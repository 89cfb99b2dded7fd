"""Forward and closed-form inverse kinematics of the legs and arms, in the base frame, SI units.

Legs: (hip, knee) → foot centre. Two knee branches: ``"forward"`` has knee ≥ 0, which puts the knee
ahead of the hip-foot line when the foot is below the hip (the report's stance); ``"backward"`` has
knee ≤ 0.

Arms: (shoulder, elbow, wrist) → tool position and tool pitch about +y. Two elbow branches:
``"up"`` has elbow ≥ 0 (the elbow above the shoulder-wrist line when reaching forward), ``"down"``
elbow ≤ 0. With no pitch given, IK uses ``ArmSpec.default_tool_pitch_rad`` (π/2: pointing down).

Every failure raises a typed :class:`mulebot.errors.KinematicsError` whose details say which limb,
why and by how much. Batch forms never raise for a bad item: they return a status per item.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property, lru_cache
from typing import Literal, NamedTuple

import numpy as np

from mulebot.errors import (
    JointLimitError,
    KinematicsError,
    NonFiniteInputError,
    OutOfPlaneError,
    UnknownNameError,
    UnreachableTargetError,
)
from mulebot.robot.limb import (
    PLANE_TOLERANCE_M,
    FloatArray,
    PlanarLimb,
    Vec3,
    solve_two_link,
    solve_two_link_batch,
    wrap_angle_rad,
    wrap_angle_rad_batch,
)
from mulebot.robot.names import (
    ALL_JOINTS,
    ARMS,
    LEGS,
    ArmName,
    LegName,
    arm_joints,
    foot_frame,
    leg_joints,
    tool_frame,
)
from mulebot.robot.spec import DEFAULT_SPEC, JointLimit, RobotSpec

KneeBranch = Literal["forward", "backward"]
ElbowBranch = Literal["up", "down"]
Quat = tuple[float, float, float, float]

REACH_EPS_M = 1e-12
"""Rounding slack at the workspace boundary: a target this close outside still counts as reachable."""

LIMIT_EPS_RAD = 1e-7
"""Rounding slack at a joint limit. Near a straight limb the law of cosines loses half its digits
(an angle error of ~1e-8 rad), so a configuration exactly at a limit may come back this far past it."""


class IkStatus(IntEnum):
    """Per-item outcome of a batch IK; ``code`` matches the error codes of the scalar form."""

    OK = 0
    NON_FINITE = 1
    OUT_OF_PLANE = 2
    UNREACHABLE = 3
    JOINT_LIMIT = 4

    @property
    def code(self) -> str:
        """The error code this status stands for (``"ok"`` for success)."""
        return _STATUS_CODES[self]


_STATUS_CODES = {
    IkStatus.OK: "ok",
    IkStatus.NON_FINITE: NonFiniteInputError.code,
    IkStatus.OUT_OF_PLANE: OutOfPlaneError.code,
    IkStatus.UNREACHABLE: UnreachableTargetError.code,
    IkStatus.JOINT_LIMIT: JointLimitError.code,
}


class LimbSolution(NamedTuple):
    """One IK answer: joint angles (rad) in chain order, the branch, and the distal pitch (rad).

    A named tuple rather than a dataclass: it is built once per IK call, and this keeps a call fast.
    """

    limb: str
    joint_names: tuple[str, ...]
    angles_rad: tuple[float, ...]
    branch: str
    pitch_rad: float

    def joints(self) -> dict[str, float]:
        """The answer as ``{URDF joint name: radians}``."""
        return dict(zip(self.joint_names, self.angles_rad, strict=True))


@dataclass(frozen=True)
class BatchSolution:
    """A batch IK answer: angles (N, n_joints), a status per item, and how far each failure missed."""

    joint_names: tuple[str, ...]
    angles_rad: FloatArray
    status: np.ndarray
    distance_m: FloatArray

    @property
    def ok(self) -> np.ndarray:
        """Boolean mask of the items that solved."""
        return np.asarray(self.status == IkStatus.OK)


@dataclass
class _Chain:
    """A limb with its joint names, limits and branch names: what the shared solver needs."""

    limb: PlanarLimb
    kind: Literal["leg", "arm"]
    joint_names: tuple[str, ...]
    limits: tuple[JointLimit, ...]
    branches: tuple[str, str]  # (name of the q2 ≥ 0 branch, name of the q2 ≤ 0 branch)

    @property
    def where(self) -> dict[str, str]:
        """Error detail naming the limb: ``{"leg": ...}`` or ``{"arm": ...}``."""
        return {self.kind: self.limb.name.removesuffix("_arm")}

    @cached_property
    def joint_name_set(self) -> frozenset[str]:
        """The joint names as a set, for checking the names a caller gives."""
        return frozenset(self.joint_names)

    @cached_property
    def bounds(self) -> tuple[tuple[float, float], ...]:
        """(lower, upper) of each joint, for the fast limit check."""
        return tuple((lim.lower, lim.upper) for lim in self.limits)

    @cached_property
    def reach_m(self) -> tuple[float, float]:
        """The limb's two-link reach, cached."""
        return self.limb.reach_m

    @cached_property
    def l1(self) -> float:
        """First link length (m)."""
        return self.limb.lengths_m[0]

    @cached_property
    def l2(self) -> float:
        """Second link length (m)."""
        return self.limb.lengths_m[1]


@lru_cache(maxsize=64)
def leg_limb(leg: LegName, spec: RobotSpec = DEFAULT_SPEC) -> PlanarLimb:
    """The leg as a planar chain: rooted at the hip, pointing straight down at zero."""
    return PlanarLimb(leg, spec.hip_in_base_m(leg), (0.0, -1.0), (spec.leg.thigh_length_m, spec.leg.shank_length_m))


@lru_cache(maxsize=64)
def arm_limb(arm: ArmName, spec: RobotSpec = DEFAULT_SPEC) -> PlanarLimb:
    """The arm as a planar chain: rooted at the shoulder, pointing straight forward at zero."""
    a = spec.arm
    return PlanarLimb(
        f"{arm}_arm",
        spec.shoulder_in_base_m(arm),
        (1.0, 0.0),
        (a.upper_length_m, a.forearm_length_m, a.hand_length_m),
    )


@lru_cache(maxsize=64)
def _leg_chain(leg: LegName, spec: RobotSpec) -> _Chain:
    if leg not in LEGS:
        raise UnknownNameError(f"no leg named {leg!r}", name=leg, valid=list(LEGS))
    return _Chain(
        leg_limb(leg, spec),
        "leg",
        leg_joints(leg),
        (spec.leg.hip_limit, spec.leg.knee_limit),
        ("forward", "backward"),
    )


@lru_cache(maxsize=64)
def _arm_chain(arm: ArmName, spec: RobotSpec) -> _Chain:
    if arm not in ARMS:
        raise UnknownNameError(f"no arm named {arm!r}", name=arm, valid=list(ARMS))
    a = spec.arm
    return _Chain(
        arm_limb(arm, spec),
        "arm",
        arm_joints(arm),
        (a.shoulder_limit, a.elbow_limit, a.wrist_limit),
        ("up", "down"),
    )


def pitch_quaternion_xyzw(pitch_rad: float) -> Quat:
    """The unit quaternion (x, y, z, w) of a rotation by ``pitch_rad`` about +y."""
    return (0.0, math.sin(0.5 * pitch_rad), 0.0, math.cos(0.5 * pitch_rad))


# --- forward kinematics ----------------------------------------------------------------------------------


def foot_in_base_m(leg: LegName, hip_rad: float, knee_rad: float, spec: RobotSpec = DEFAULT_SPEC) -> Vec3:
    """Foot-centre position of ``leg`` in the base frame."""
    return _leg_chain(leg, spec).limb.forward((hip_rad, knee_rad))[0]


def feet_in_base_m_batch(
    leg: LegName, hip_rad: FloatArray, knee_rad: FloatArray, spec: RobotSpec = DEFAULT_SPEC
) -> FloatArray:
    """Batch :func:`foot_in_base_m`: arrays of shape (N,) → positions (N, 3)."""
    angles = np.column_stack((np.asarray(hip_rad, dtype=np.float64), np.asarray(knee_rad, dtype=np.float64)))
    return _leg_chain(leg, spec).limb.forward_batch(angles)[0]


def tool_in_base(
    arm: ArmName, angles_rad: tuple[float, float, float], spec: RobotSpec = DEFAULT_SPEC
) -> tuple[Vec3, float]:
    """Tool position of ``arm`` in the base frame (m) and its pitch about +y (rad)."""
    return _arm_chain(arm, spec).limb.forward(angles_rad)


def tool_in_base_batch(
    arm: ArmName, angles_rad: FloatArray, spec: RobotSpec = DEFAULT_SPEC
) -> tuple[FloatArray, FloatArray]:
    """Batch :func:`tool_in_base`: angles (N, 3) → positions (N, 3) and pitches (N,)."""
    return _arm_chain(arm, spec).limb.forward_batch(angles_rad)


def frames_in_base(joints_rad: Mapping[str, float], spec: RobotSpec = DEFAULT_SPEC) -> dict[str, tuple[Vec3, Quat]]:
    """Every foot and tool frame whose limb is fully given, as (position m, quaternion xyzw) in the base frame.

    Unknown joint names and partly given limbs raise; gripper joints are accepted and do not move a frame.
    """
    unknown = sorted(set(joints_rad) - set(ALL_JOINTS))
    if unknown:
        raise UnknownNameError(f"unknown joint names {unknown}", names=unknown, valid=list(ALL_JOINTS))
    frames: dict[str, tuple[Vec3, Quat]] = {}
    limbs: list[tuple[str, _Chain]] = [(foot_frame(leg), _leg_chain(leg, spec)) for leg in LEGS]
    limbs += [(tool_frame(arm), _arm_chain(arm, spec)) for arm in ARMS]
    for frame, chain in limbs:
        given = [name in joints_rad for name in chain.joint_names]
        if not any(given):
            continue
        if not all(given):
            missing = [n for n, g in zip(chain.joint_names, given, strict=True) if not g]
            raise KinematicsError(
                f"{chain.limb.name}: joints {missing} missing; give a limb whole",
                limb=chain.limb.name,
                missing=missing,
            )
        angles = tuple(float(joints_rad[n]) for n in chain.joint_names)
        if not all(math.isfinite(a) for a in angles):
            raise NonFiniteInputError(f"{chain.limb.name}: non-finite joint angle", limb=chain.limb.name)
        position, pitch = chain.limb.forward(angles)
        frames[frame] = (position, pitch_quaternion_xyzw(pitch))
    return frames


# --- inverse kinematics ----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class BranchChoice:
    """Which of a limb's two IK answers to return: ``branch`` if named; otherwise the feasible one nearest
    ``current_rad`` (the limb's joint angles by name, rad, any subset); otherwise the limb's default branch if
    feasible, else the other."""

    branch: KneeBranch | ElbowBranch | None = None
    current_rad: Mapping[str, float] | None = None


def leg_ik(
    leg: LegName, foot_in_base_m: Vec3, choice: BranchChoice = BranchChoice(), spec: RobotSpec = DEFAULT_SPEC
) -> LimbSolution:
    """Joint angles that put ``leg``'s foot centre at ``foot_in_base_m``.

    ``choice`` picks the knee branch (hip and knee by joint name in its ``current_rad``); the default is
    ``"forward"``.
    """
    return _solve(_leg_chain(leg, spec), foot_in_base_m, None, choice)


def arm_ik(
    arm: ArmName,
    tool_in_base_m: Vec3,
    pitch_rad: float | None = None,
    choice: BranchChoice = BranchChoice(),
    spec: RobotSpec = DEFAULT_SPEC,
) -> LimbSolution:
    """Joint angles that put ``arm``'s tool at ``tool_in_base_m`` with pitch ``pitch_rad`` about +y.

    ``choice`` picks the elbow branch as in :func:`leg_ik`, with ``"up"`` as the default.
    """
    pitch = spec.arm.default_tool_pitch_rad if pitch_rad is None else pitch_rad
    return _solve(_arm_chain(arm, spec), tool_in_base_m, pitch, choice)


def _solve(chain: _Chain, target: Vec3, pitch: float | None, choice: BranchChoice) -> LimbSolution:
    """Build the problem (checked inputs, both branches' angles for the target), then pick the branch that fits."""
    _check_inputs(chain, target, pitch, choice)
    return _pick(chain, _candidates(chain, target, pitch), choice)


def _check_inputs(chain: _Chain, target: Vec3, pitch: float | None, choice: BranchChoice) -> None:
    """Raise unless the target, the pitch and the current angles are finite and the branch is the limb's."""
    x, y, z = target
    current_rad = choice.current_rad
    check = x + y + z + (0.0 if pitch is None else pitch) + (sum(current_rad.values()) if current_rad else 0.0)
    if not math.isfinite(check) and not all(
        math.isfinite(c) for c in (x, y, z, *([] if pitch is None else [pitch]), *(current_rad or {}).values())
    ):
        raise NonFiniteInputError(
            f"{chain.limb.name}: target, pitch and current angles must be finite",
            **chain.where,
            target=[repr(c) for c in target],
        )
    _check_branch(chain, choice.branch)


def _candidates(chain: _Chain, target: Vec3, pitch: float | None) -> dict[str, tuple[float, ...]]:
    """Both branches' joint angles for ``target`` (with ``pitch``: for its wrist point, and the wrist angle).

    Raises when the target is off the limb's plane or out of its reach.
    """
    limb = chain.limb
    y, oy = target[1], limb.origin_in_base_m[1]
    if abs(y - oy) > PLANE_TOLERANCE_M:
        raise OutOfPlaneError(
            f"{limb.name}: target y = {y:.6f} m is {abs(y - oy):.6f} m off the limb plane y = {oy:.6f} m "
            "(pitch joints only)",
            **chain.where,
            distance_m=abs(y - oy),
            plane_y_m=oy,
        )
    u, v = limb.to_plane(target)
    if pitch is not None:
        l3 = limb.lengths_m[2]
        u -= l3 * math.cos(pitch)
        v -= l3 * math.sin(pitch)
    _check_reach(chain, math.hypot(u, v), pitch is not None)
    positive, negative = solve_two_link(u, v, chain.l1, chain.l2)
    if pitch is None:
        return {chain.branches[0]: positive, chain.branches[1]: negative}
    return {
        name: (q1, q2, wrap_angle_rad(pitch - q1 - q2))
        for name, (q1, q2) in zip(chain.branches, (positive, negative), strict=True)
    }


def _check_reach(chain: _Chain, r: float, wrist: bool) -> None:
    """Raise unless the point ``r`` metres from the first joint (the wrist point if ``wrist``) is within reach."""
    r_min, r_max = chain.reach_m
    if r > r_max + REACH_EPS_M or r < r_min - REACH_EPS_M:
        distance = r - r_max if r > r_max else r_min - r
        point = "wrist point" if wrist else "target"
        raise UnreachableTargetError(
            f"{chain.limb.name}: {point} is {r:.6f} m from the first joint, {distance:.6f} m outside the reach "
            f"[{r_min:.6f}, {r_max:.6f}] m",
            **chain.where,
            distance_m=distance,
            reach_min_m=r_min,
            reach_max_m=r_max,
        )


def _pick(chain: _Chain, candidates: dict[str, tuple[float, ...]], choice: BranchChoice) -> LimbSolution:
    """The first branch in the choice's order that is within the joint limits; raises naming the nearest miss."""
    order = _branch_order(chain, candidates, choice)
    for name in order:
        angles = candidates[name]
        if _within_limits(chain, angles):
            return LimbSolution(chain.limb.name, chain.joint_names, angles, name, sum(angles))
    excess = {name: _limit_excess(chain, candidates[name]) for name in order}
    best = min(order, key=lambda n: excess[n][0])
    amount, joint, value, limit = excess[best]
    raise JointLimitError(
        f"{chain.limb.name}: {joint} = {value:.4f} rad on the {best!r} branch is {amount:.4f} rad beyond its limit "
        f"[{limit.lower:.4f}, {limit.upper:.4f}]" + ("" if choice.branch else " (and no other branch fits)"),
        **chain.where,
        branch=best,
        joint=joint,
        value_rad=value,
        lower_rad=limit.lower,
        upper_rad=limit.upper,
        excess_rad=amount,
    )


def _check_branch(chain: _Chain, branch: str | None) -> None:
    if branch is not None and branch not in chain.branches:
        raise KinematicsError(
            f"{chain.limb.name}: no branch {branch!r}; use one of {list(chain.branches)}",
            **chain.where,
            branch=branch,
            valid=list(chain.branches),
        )


def _within_limits(chain: _Chain, angles: tuple[float, ...]) -> bool:
    for angle, (lower, upper) in zip(angles, chain.bounds, strict=True):
        if not lower - LIMIT_EPS_RAD <= angle <= upper + LIMIT_EPS_RAD:
            return False
    return True


def _limit_excess(chain: _Chain, angles: tuple[float, ...]) -> tuple[float, str, float, JointLimit]:
    """The worst (amount beyond limit, joint, angle, limit) over the chain's joints; amount ≤ 0 is inside."""
    worst: tuple[float, str, float, JointLimit] | None = None
    for name, angle, limit in zip(chain.joint_names, angles, chain.limits, strict=True):
        amount = max(limit.lower - angle, angle - limit.upper)
        if worst is None or amount > worst[0]:
            worst = (amount, name, angle, limit)
    assert worst is not None
    return worst


def _branch_order(chain: _Chain, candidates: dict[str, tuple[float, ...]], choice: BranchChoice) -> list[str]:
    if choice.branch is not None:
        return [choice.branch]
    current_rad = choice.current_rad
    if current_rad:
        names = chain.joint_names
        if not chain.joint_name_set.issuperset(current_rad):
            unknown = sorted(set(current_rad) - chain.joint_name_set)
            raise UnknownNameError(
                f"{chain.limb.name}: current names {unknown} are not this limb's joints",
                names=unknown,
                valid=list(names),
            )

        def distance(name: str) -> float:
            return sum(
                wrap_angle_rad(a - current_rad[j]) ** 2
                for j, a in zip(names, candidates[name], strict=True)
                if j in current_rad
            )

        first, second = chain.branches
        return [first, second] if distance(first) <= distance(second) else [second, first]
    return list(chain.branches)


def leg_ik_batch(
    leg: LegName, feet_in_base_m: FloatArray, branch: KneeBranch | None = None, spec: RobotSpec = DEFAULT_SPEC
) -> BatchSolution:
    """Batch :func:`leg_ik` over feet (N, 3); without ``branch``, per item ``"forward"`` else ``"backward"``."""
    return _solve_batch(_leg_chain(leg, spec), np.asarray(feet_in_base_m, dtype=np.float64), None, branch)


def arm_ik_batch(
    arm: ArmName,
    tools_in_base_m: FloatArray,
    pitch_rad: FloatArray | float | None = None,
    branch: ElbowBranch | None = None,
    spec: RobotSpec = DEFAULT_SPEC,
) -> BatchSolution:
    """Batch :func:`arm_ik` over tools (N, 3) and pitches (N,) or one pitch for all."""
    tools = np.asarray(tools_in_base_m, dtype=np.float64)
    pitch = spec.arm.default_tool_pitch_rad if pitch_rad is None else pitch_rad
    pitches = np.broadcast_to(np.asarray(pitch, dtype=np.float64), (tools.shape[0],))
    return _solve_batch(_arm_chain(arm, spec), tools, pitches, branch)


@dataclass(frozen=True)
class _BatchProblem:
    """A batch IK problem in the limb's plane: the targets (N, 3) with non-finite rows zeroed and which rows were
    finite, the plane coordinates (m) of each target or wrist point and its pitch (rad), how far each lies
    beyond the reach (m)."""

    targets: FloatArray
    finite: np.ndarray
    u: FloatArray
    v: FloatArray
    pitches: FloatArray | None
    beyond_m: FloatArray


def _solve_batch(chain: _Chain, targets: FloatArray, pitches: FloatArray | None, branch: str | None) -> BatchSolution:
    """Build the problem in the limb's plane, solve both branches where needed, then grade every item."""
    if targets.ndim != 2 or targets.shape[1] != 3:
        raise KinematicsError(
            f"{chain.limb.name}: targets must have shape (N, 3), got {targets.shape}", shape=list(targets.shape)
        )
    _check_branch(chain, branch)
    problem = _batch_problem(chain, targets, pitches)
    angles, excess = _batch_angles(chain, problem, branch)
    status, distance = _batch_status(chain, problem, excess)
    angles[status != IkStatus.OK] = 0.0
    return BatchSolution(chain.joint_names, angles, status, distance)


def _batch_problem(chain: _Chain, targets: FloatArray, pitches: FloatArray | None) -> _BatchProblem:
    """Every target (or, with pitches, its wrist point) in the limb's plane, non-finite items zeroed."""
    limb = chain.limb
    finite = np.asarray(np.isfinite(targets).all(axis=1))
    if pitches is not None:
        finite &= np.isfinite(pitches)
    all_finite = bool(finite.all())
    safe = targets if all_finite else np.where(finite[:, None], targets, 0.0)
    ox, _oy, oz = limb.origin_in_base_m
    (ux, uz), (vx, vz) = limb.zero_direction, limb.v_direction
    dx, dz = safe[:, 0] - ox, safe[:, 2] - oz
    u, v = dx * ux + dz * uz, dx * vx + dz * vz
    safe_pitch = None
    if pitches is not None:
        safe_pitch = pitches if all_finite else np.where(finite, pitches, 0.0)
        l3 = limb.lengths_m[2]
        u, v = u - l3 * np.cos(safe_pitch), v - l3 * np.sin(safe_pitch)
    r = np.hypot(u, v)
    r_min, r_max = chain.reach_m
    return _BatchProblem(safe, finite, u, v, safe_pitch, np.maximum(r - r_max, r_min - r))


def _batch_angles(chain: _Chain, problem: _BatchProblem, branch: str | None) -> tuple[FloatArray, FloatArray]:
    """Angles (N, n) on ``branch`` (default: the first, else the other where it breaks a limit), and the excess."""
    q1_pos, q1_neg, q2_abs = solve_two_link_batch(problem.u, problem.v, chain.l1, chain.l2)
    branches = {chain.branches[0]: (q1_pos, q2_abs), chain.branches[1]: (q1_neg, -q2_abs)}
    names = list(chain.branches) if branch is None else [branch]
    pitches = problem.pitches
    angles, excess = _batch_branch(chain, *branches[names[0]], pitches)
    need = excess > LIMIT_EPS_RAD
    if len(names) == 2 and need.any():  # the other branch, only where the first breaks a limit
        alt_q1, alt_q2 = (a[need] for a in branches[names[1]])
        alt_angles, alt_excess = _batch_branch(chain, alt_q1, alt_q2, None if pitches is None else pitches[need])
        use_alt = alt_excess < excess[need]
        rows = np.flatnonzero(need)[use_alt]
        angles[rows] = alt_angles[use_alt]
        excess[rows] = alt_excess[use_alt]
    return angles, excess


def _batch_status(chain: _Chain, problem: _BatchProblem, excess: FloatArray) -> tuple[np.ndarray, FloatArray]:
    """Each item's status and how far it missed; later checks take precedence, as in the scalar form."""
    n = problem.targets.shape[0]
    off_plane = np.abs(problem.targets[:, 1] - chain.limb.origin_in_base_m[1])
    status = np.zeros(n, dtype=np.int8)
    distance = np.zeros(n)
    checks = (
        (excess > LIMIT_EPS_RAD, IkStatus.JOINT_LIMIT, excess),
        (problem.beyond_m > REACH_EPS_M, IkStatus.UNREACHABLE, problem.beyond_m),
        (off_plane > PLANE_TOLERANCE_M, IkStatus.OUT_OF_PLANE, off_plane),
        (~problem.finite, IkStatus.NON_FINITE, np.zeros(n)),
    )
    for mask, code, amount in checks:
        status[mask] = code
        distance[mask] = amount[mask]
    return status, distance


def _batch_branch(
    chain: _Chain, q1: FloatArray, q2: FloatArray, pitch: FloatArray | None
) -> tuple[FloatArray, FloatArray]:
    """Angles (N, n) of one branch and each item's worst excess beyond a joint limit (≤ 0 inside)."""
    columns = [q1, q2] if pitch is None else [q1, q2, wrap_angle_rad_batch(pitch - q1 - q2)]
    angles = np.column_stack(columns)
    lower = np.array([lim.lower for lim in chain.limits])
    upper = np.array([lim.upper for lim in chain.limits])
    excess = np.maximum(lower - angles, angles - upper).max(axis=1)
    return angles, excess
