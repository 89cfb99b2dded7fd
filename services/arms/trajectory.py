"""Time-scaled arm trajectories: joint-space moves and straight tool lines, for one arm or both at once.

A segment is a geometric path ``q(s)``, ``s ∈ [0, 1]``, timed by the quintic ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵``
(``τ = t / T``): it starts and ends at rest with zero acceleration, its speed peaks at ``ṡ = 15/8 / T`` and
its acceleration at ``|s̈| = 10/√3 / T²``. With ``q' = dq/ds`` and ``q'' = d²q/ds²`` the joint speed is
``q' ṡ`` and the acceleration ``q'' ṡ² + q' s̈``, so ``T`` is the smallest duration with, for every joint,

    (15/8) max|q'| / T ≤ v_max        and        ((15/8)² max|q''| + (10/√3) max|q'|) / T² ≤ a_max.

For a joint move ``q(s) = q₀ + s (q₁ − q₀)`` is linear: ``q' = q₁ − q₀``, ``q'' = 0``, exact, and the path stays
between two in-range poses. For a tool line the path is the closed-form IK of ``p(s) = p₀ + s (p₁ − p₀)`` (the
tool pitch moving linearly too) on the start's elbow branch; ``max|q'|`` and ``max|q''|`` come from finite
differences on a dense grid, inflated by :data:`ESTIMATE_MARGIN`; every grid point must solve within the
joint limits, and a jump between neighbours (a branch flip or a singularity) is refused.

Several arms in one segment share one ``T`` and one ``s(t)``: the two tools of a clamp move rigidly together.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from mulebot.robot.kinematics import ElbowBranch, IkStatus, arm_ik_batch, tool_in_base
from mulebot.robot.limb import FloatArray, Vec3, wrap_angle_rad
from mulebot.robot.names import ARMS, ArmName, arm_joints
from mulebot.services.arms.errors import TrajectoryError
from mulebot.services.arms.limits import JointBounds

PEAK_SPEED = 15.0 / 8.0
PEAK_ACCELERATION = 10.0 / math.sqrt(3.0)
GRID_POINTS = 257
ESTIMATE_MARGIN = 1.1
"""Factor on the grid estimates of ``max|q'|`` and ``max|q''|`` of a tool line (the grid can miss a peak)."""
MAX_GRID_STEP_RAD = 0.05
"""Largest joint change between neighbouring grid points (1/256 of a line) before the line counts as broken."""
JOIN_TOLERANCE_RAD = 1e-6
STILL_RAD = 1e-9
"""A tool line whose joints move less than this is a hold: timing IK rounding noise would give nonsense."""

PathFn = Callable[[FloatArray], FloatArray]
"""A geometric path: path parameters ``s`` (N,) in [0, 1] → joint angles (N, J)."""


def quintic(tau: FloatArray) -> FloatArray:
    """The rest-to-rest time scaling ``s(τ)`` for ``τ`` clipped to [0, 1]."""
    t = np.clip(tau, 0.0, 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def duration_s(speed: FloatArray, curvature: FloatArray, bounds: Sequence[JointBounds]) -> float:
    """The shortest quintic duration for per-joint ``max|q'|`` (``speed``) and ``max|q''|`` (``curvature``)."""
    v = np.array([b.velocity_rad_s for b in bounds])
    a = np.array([b.acceleration_rad_s2 for b in bounds])
    by_speed = PEAK_SPEED * speed / v
    by_acceleration = np.sqrt((PEAK_SPEED**2 * curvature + PEAK_ACCELERATION * speed) / a)
    return float(max(by_speed.max(initial=0.0), by_acceleration.max(initial=0.0)))


@dataclass(frozen=True)
class Segment:
    """One rest-to-rest motion: ``path`` timed over ``duration_s``; ``kind`` is ``"joint"`` or ``"line"``."""

    kind: str
    joint_names: tuple[str, ...]
    duration_s: float
    path: PathFn
    start_rad: tuple[float, ...]
    goal_rad: tuple[float, ...]

    def positions(self, t_s: FloatArray) -> FloatArray:
        """Joint angles (N, J) at times ``t_s`` (N,) from the segment's start; clamped to its ends."""
        t = np.asarray(t_s, dtype=np.float64)
        tau = np.ones_like(t) if self.duration_s <= 0.0 else t / self.duration_s
        return self.path(quintic(tau))


@dataclass(frozen=True)
class Trajectory:
    """Segments played one after the other over the same joints; each starts where the previous ended."""

    joint_names: tuple[str, ...]
    segments: tuple[Segment, ...]

    def __post_init__(self) -> None:
        if not self.segments:
            raise TrajectoryError("a trajectory needs at least one segment")
        for before, after in zip(self.segments, self.segments[1:], strict=False):
            gap = max(abs(x - y) for x, y in zip(before.goal_rad, after.start_rad, strict=True))
            if after.joint_names != self.joint_names or gap > JOIN_TOLERANCE_RAD:
                raise TrajectoryError("segments must share joints and join end to start", gap_rad=gap)

    @property
    def duration_s(self) -> float:
        """Total duration, s."""
        return sum(seg.duration_s for seg in self.segments)

    @property
    def goal(self) -> dict[str, float]:
        """Joint angles at the end, rad."""
        return dict(zip(self.joint_names, self.segments[-1].goal_rad, strict=True))

    def positions(self, t_s: FloatArray) -> FloatArray:
        """Joint angles (N, J) at times ``t_s`` (N,) from the trajectory's start; clamped to its ends."""
        t = np.asarray(t_s, dtype=np.float64)
        ends = np.cumsum([seg.duration_s for seg in self.segments])
        which = np.minimum(np.searchsorted(ends, t, side="left"), len(self.segments) - 1)
        out = np.empty((t.shape[0], len(self.joint_names)))
        for index, seg in enumerate(self.segments):
            mask = which == index
            if mask.any():
                out[mask] = seg.positions(t[mask] - (ends[index] - seg.duration_s))
        return out

    def at(self, t_s: float) -> dict[str, float]:
        """Joint angles at time ``t_s`` by joint name, rad."""
        row = self.positions(np.array([t_s]))[0]
        return {name: float(value) for name, value in zip(self.joint_names, row, strict=True)}


def _vector(joints: Mapping[str, float], names: Sequence[str], what: str) -> FloatArray:
    missing = [n for n in names if n not in joints]
    if missing:
        raise TrajectoryError(f"{what} lacks joints {missing}", missing=missing)
    values = np.array([joints[n] for n in names], dtype=np.float64)
    if not np.isfinite(values).all():
        raise TrajectoryError(f"{what} holds a non-finite angle", joints={n: repr(joints[n]) for n in names})
    return values


def _check_range(q: FloatArray, bounds: Sequence[JointBounds], what: str) -> None:
    for value, b in zip(q, bounds, strict=True):
        if not b.lower_rad - JOIN_TOLERANCE_RAD <= value <= b.upper_rad + JOIN_TOLERANCE_RAD:
            raise TrajectoryError(
                f"{what}: {b.name} = {value:.4f} rad is outside [{b.lower_rad:.4f}, {b.upper_rad:.4f}]",
                joint=b.name,
                value_rad=float(value),
                lower_rad=b.lower_rad,
                upper_rad=b.upper_rad,
            )


def joint_move(
    start_rad: Mapping[str, float],
    goal_rad: Mapping[str, float],
    bounds: Sequence[JointBounds],
    min_duration_s: float = 0.0,
) -> Segment:
    """A straight joint-space move from ``start_rad`` to ``goal_rad`` over the joints of ``bounds``."""
    names = tuple(b.name for b in bounds)
    q0, q1 = _vector(start_rad, names, "start"), _vector(goal_rad, names, "goal")
    _check_range(q0, bounds, "start")
    _check_range(q1, bounds, "goal")
    delta = q1 - q0
    duration = max(min_duration_s, duration_s(np.abs(delta), np.zeros_like(delta), bounds))

    def path(s: FloatArray) -> FloatArray:
        return q0 + np.outer(s, delta)

    return Segment("joint", names, duration, path, tuple(q0), tuple(q1))


@dataclass(frozen=True)
class ToolGoal:
    """Where one arm's tool should go: position in the base frame (m) and pitch about +y (rad)."""

    position_m: Vec3
    pitch_rad: float


def line_move(
    start_rad: Mapping[str, float],
    goals: Mapping[ArmName, ToolGoal],
    bounds: Sequence[JointBounds],
    min_duration_s: float = 0.0,
) -> Segment:
    """Straight tool lines for the arms in ``goals``, timed together; ``bounds`` lists those arms' joints.

    The tool pitch moves linearly by the wrapped difference from the start pitch to the goal pitch.
    """
    names, q0, lines = _build_lines(start_rad, goals, bounds)

    def path(s: FloatArray) -> FloatArray:
        return np.hstack([line.angles(s) for line in lines])

    grid = path(np.linspace(0.0, 1.0, GRID_POINTS))
    _check_grid(grid, q0, names)
    if np.abs(grid - q0).max() <= STILL_RAD:  # the tools stay put: hold the start, free of IK rounding
        return Segment("line", names, max(min_duration_s, 0.0), _hold(q0), tuple(q0), tuple(q0))
    duration = max(min_duration_s, duration_s(*_grid_derivatives(grid), bounds))
    return Segment("line", names, duration, path, tuple(q0), tuple(grid[-1]))


@dataclass(frozen=True)
class _ToolLine:
    """One arm's straight tool line: from ``p0_m`` to ``p1_m`` (base frame, m), the pitch from ``pitch0_rad`` to
    ``pitch1_rad``, solved on the start's elbow branch."""

    arm: ArmName
    p0_m: FloatArray
    p1_m: FloatArray
    pitch0_rad: float
    pitch1_rad: float
    branch: ElbowBranch

    def angles(self, s: FloatArray) -> FloatArray:
        """The arm's joint angles (N, 3) at path parameters ``s`` (N,); raises where a point does not solve."""
        points = self.p0_m + np.outer(s, self.p1_m - self.p0_m)
        pitches = self.pitch0_rad + s * (self.pitch1_rad - self.pitch0_rad)
        solution = arm_ik_batch(self.arm, points, pitches, branch=self.branch)
        if not solution.ok.all():
            bad = int(np.flatnonzero(~solution.ok)[0])
            status = IkStatus(int(solution.status[bad]))
            raise TrajectoryError(
                f"{self.arm} arm: the tool line fails at s = {s[bad]:.3f}, point {points[bad].round(4).tolist()} m: "
                f"{status.code} by {solution.distance_m[bad]:.4f} on the {self.branch!r} branch",
                arm=self.arm,
                s=float(s[bad]),
                point_m=points[bad].tolist(),
                error=status.code,
                amount=float(solution.distance_m[bad]),
                branch=self.branch,
            )
        return solution.angles_rad


def _build_lines(
    start_rad: Mapping[str, float], goals: Mapping[ArmName, ToolGoal], bounds: Sequence[JointBounds]
) -> tuple[tuple[str, ...], FloatArray, tuple[_ToolLine, ...]]:
    """The joints of the goal arms, the checked start angles over them, and each arm's tool line."""
    arms = tuple(arm for arm in ARMS if arm in goals)
    names = tuple(n for arm in arms for n in arm_joints(arm))
    if tuple(b.name for b in bounds) != names:
        raise TrajectoryError("bounds must list the joints of the goal arms, in order", expected=list(names))
    q0 = _vector(start_rad, names, "start")
    _check_range(q0, bounds, "start")
    return names, q0, tuple(_tool_line(arm, q0[3 * i : 3 * i + 3], goals[arm]) for i, arm in enumerate(arms))


def _tool_line(arm: ArmName, start_rad: FloatArray, goal: ToolGoal) -> _ToolLine:
    """The line from the tool at the arm's start angles to ``goal``, the pitch turning the short way round."""
    angles = (float(start_rad[0]), float(start_rad[1]), float(start_rad[2]))
    p0, pitch0 = tool_in_base(arm, angles)
    if not all(math.isfinite(c) for c in (*goal.position_m, goal.pitch_rad)):
        raise TrajectoryError(f"{arm} arm: the tool goal must be finite", arm=arm)
    pitch1 = pitch0 + wrap_angle_rad(goal.pitch_rad - pitch0)
    branch: ElbowBranch = "up" if angles[1] >= 0.0 else "down"
    return _ToolLine(arm, np.asarray(p0), np.asarray(goal.position_m, dtype=np.float64), pitch0, pitch1, branch)


def _check_grid(grid: FloatArray, q0: FloatArray, names: tuple[str, ...]) -> None:
    """Raise unless the grid starts on the start angles and no joint jumps between neighbouring points."""
    start_gap = float(np.abs(grid[0] - q0).max())
    if start_gap > 1e-6:
        raise TrajectoryError("the start joints are not the IK of the start tool pose", gap_rad=start_gap)
    steps = np.abs(np.diff(grid, axis=0))
    if steps.max(initial=0.0) > MAX_GRID_STEP_RAD:
        row, col = np.unravel_index(int(steps.argmax()), steps.shape)
        raise TrajectoryError(
            f"the tool line jumps {steps[row, col]:.3f} rad in {names[col]} near s = {row / (GRID_POINTS - 1):.3f}: "
            "it passes a singularity or changes branch",
            joint=names[col],
            s=row / (GRID_POINTS - 1),
        )


def _grid_derivatives(grid: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per joint ``max|q'|`` and ``max|q''|`` over the grid, inflated by :data:`ESTIMATE_MARGIN`."""
    ds = 1.0 / (GRID_POINTS - 1)
    speed = ESTIMATE_MARGIN * np.abs(np.diff(grid, axis=0)).max(axis=0) / ds
    curvature = ESTIMATE_MARGIN * np.abs(np.diff(grid, n=2, axis=0)).max(axis=0, initial=0.0) / ds**2
    return speed, curvature


def _hold(q0: FloatArray) -> PathFn:
    """The path that stays at ``q0``."""

    def hold(s: FloatArray) -> FloatArray:
        return np.broadcast_to(q0, (s.shape[0], q0.shape[0])).copy()

    return hold
