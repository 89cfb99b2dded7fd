"""The carry: a collision-free joint-space path for the clamped parcel, found on a grid and shortened.

Why a grid search. With the ±2.8 rad limits, the poses that keep one tool pitch leave a hole around the shoulder
(the wrist cannot come near it: the elbow would have to fold past its limit), and for the pitches that reach
both the ground in front and the platform that hole sits right above the body's front edge, where the parcel
must pass. The way round turns the tool, and so tilts the parcel, for part of the carry.

The search runs on the arm's joint grid (:data:`GRID_STEP_RAD` over each joint's range), both arms mirrored
(they share angles). A node is free when the arm clears the ground and any extra box by ``ARM_MARGIN_M``, the
parcel (turned with the tool) clears the robot, the ground and the extras by ``MARGIN_M``, and the parcel's
tilt ``|q₁ + q₂ + q₃ − α|`` stays within a band. Bands are tried from :data:`TILT_BANDS_RAD` smallest first,
so the parcel tilts no more than the geometry needs. A breadth-first wave over the 26-neighbourhood (a cube
dilation, separable into three axis passes) finds a shortest path in grid steps; the path is then shortened
greedily into few straight joint-space legs, each checked at :data:`CHECK_STEP_RAD`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mulebot.robot.limb import FloatArray
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.services.arms.errors import GraspError

GRID_STEP_RAD = 0.1
CHECK_STEP_RAD = 0.02
TILT_BANDS_RAD = tuple(math.radians(d) for d in (5, 30, 60, 90))
MAX_WAVES = 2000

FreeFn = Callable[[FloatArray], np.ndarray]
"""Joint poses (N, 3) → boolean mask (N,) of the collision-free ones (tilt not included)."""


@dataclass(frozen=True)
class CarryPath:
    """Joint poses (M, 3) from start to goal (both included), each leg a straight collision-free joint move."""

    poses_rad: FloatArray
    tilt_band_rad: float
    max_tilt_rad: float


def _grid_axes(spec: RobotSpec) -> tuple[FloatArray, FloatArray, FloatArray]:
    a = spec.arm
    limits = (a.shoulder_limit, a.elbow_limit, a.wrist_limit)
    axes = tuple(np.arange(lim.lower, lim.upper + 1e-9, GRID_STEP_RAD) for lim in limits)
    return axes[0], axes[1], axes[2]


def segment_free(free: FreeFn, a: FloatArray, b: FloatArray, pitch_rad: float, band_rad: float) -> bool:
    """True when the straight joint move a → b is free at every :data:`CHECK_STEP_RAD` and within the tilt band."""
    n = max(2, math.ceil(float(np.abs(b - a).max()) / CHECK_STEP_RAD) + 1)
    q = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    tilt_ok = np.abs(q.sum(axis=1) - pitch_rad) <= band_rad + 1e-9
    return bool(tilt_ok.all() and free(q).all())


def _dilate(mask: np.ndarray) -> np.ndarray:
    """Cube (26-neighbourhood) dilation of a 3-D boolean array, as three axis passes."""
    out = mask.copy()
    for axis in range(3):
        grown = out.copy()
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        grown[tuple(lo)] |= out[tuple(hi)]
        grown[tuple(hi)] |= out[tuple(lo)]
        out = grown
    return out


def plan_carry(
    start_rad: FloatArray, goal_rad: FloatArray, pitch_rad: float, free: FreeFn, spec: RobotSpec = DEFAULT_SPEC
) -> CarryPath:
    """A short collision-free path of straight joint legs from ``start_rad`` to ``goal_rad`` (left-arm angles).

    ``pitch_rad`` is the grasp pitch (tilt 0). Raises :class:`GraspError` when no band of
    :data:`TILT_BANDS_RAD` connects the two.
    """
    start, goal = np.asarray(start_rad, dtype=np.float64), np.asarray(goal_rad, dtype=np.float64)
    widest = max(TILT_BANDS_RAD)
    if segment_free(free, start, goal, pitch_rad, TILT_BANDS_RAD[0]):
        return CarryPath(np.vstack((start, goal)), TILT_BANDS_RAD[0], _max_tilt(np.vstack((start, goal)), pitch_rad))
    axes = _grid_axes(spec)
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    tilt = np.abs(grid.sum(axis=-1) - pitch_rad)
    candidate = tilt <= widest
    free_mask = np.zeros(candidate.shape, dtype=bool)
    free_mask[candidate] = free(grid[candidate])
    for band in TILT_BANDS_RAD:
        path = _wave(_Search(grid, axes, free_mask & (tilt <= band), free, pitch_rad, band), start, goal)
        if path is not None:
            poses = _shorten(path, free, pitch_rad, band)
            return CarryPath(poses, band, _max_tilt(poses, pitch_rad))
    raise GraspError(
        f"no collision-free carry between the lift and the place poses with the parcel tilted at most "
        f"{math.degrees(widest):.0f}° ({int(free_mask.sum())} free grid poses)",
        free_poses=int(free_mask.sum()),
    )


def _max_tilt(poses: FloatArray, pitch_rad: float) -> float:
    return float(np.abs(poses.sum(axis=1) - pitch_rad).max())


@dataclass(frozen=True)
class _Search:
    """One tilt band's search: the joint grid (I, J, K, 3) and its axes, which nodes are free and within the band,
    the free check, the grasp pitch and the band (rad)."""

    grid: FloatArray
    axes: tuple[FloatArray, ...]
    allowed: np.ndarray
    free: FreeFn
    pitch_rad: float
    band_rad: float


def _attach(search: _Search, q: FloatArray) -> tuple[int, int, int] | None:
    """The nearest allowed grid node around ``q`` that a straight free move reaches, as an index."""
    grid, axes = search.grid, search.axes
    near = [np.clip(np.searchsorted(ax, v) + np.array([-1, 0]), 0, len(ax) - 1) for ax, v in zip(axes, q, strict=True)]
    options = sorted(
        {(int(i), int(j), int(k)) for i in near[0] for j in near[1] for k in near[2]},
        key=lambda idx: float(np.abs(grid[idx] - q).sum()),
    )
    for idx in options:
        if search.allowed[idx] and segment_free(search.free, q, grid[idx], search.pitch_rad, search.band_rad):
            return idx
    return None


def _wave(search: _Search, start: FloatArray, goal: FloatArray) -> list[FloatArray] | None:
    """Breadth-first wave from the start's node; the node path back from the goal's node, or None."""
    grid, allowed = search.grid, search.allowed
    a = _attach(search, start)
    b = _attach(search, goal)
    if a is None or b is None:
        return None
    distance = np.full(allowed.shape, -1, dtype=np.int32)
    distance[a] = 0
    reached = np.zeros(allowed.shape, dtype=bool)
    reached[a] = True
    wave = 0
    while distance[b] < 0:
        grown = _dilate(reached) & allowed & ~reached
        wave += 1
        if not grown.any() or wave > MAX_WAVES:
            return None
        distance[grown] = wave
        reached |= grown
    node = b
    nodes = [grid[b]]
    while distance[node] > 0:
        i, j, k = node
        window = distance[max(i - 1, 0) : i + 2, max(j - 1, 0) : j + 2, max(k - 1, 0) : k + 2]
        hits = np.argwhere(window == distance[node] - 1)
        di, dj, dk = hits[0]
        node = (max(i - 1, 0) + int(di), max(j - 1, 0) + int(dj), max(k - 1, 0) + int(dk))
        nodes.append(grid[node])
    return [start, *nodes[::-1], goal]


def _shorten(path: list[FloatArray], free: FreeFn, pitch: float, band: float) -> FloatArray:
    """Greedy shortcut: from each kept pose, jump to the farthest later pose a straight free move reaches."""
    kept = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not segment_free(free, path[i], path[j], pitch, band):
            j -= 1
        kept.append(path[j])
        i = j
    return np.vstack(kept)
