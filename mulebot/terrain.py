"""Terrain: the ``--terrain`` strings, their parser, and the geometry they describe (pure, no pybullet).

``flat``
    The ground plane z = 0 only.
``slope:DEG``
    A ramp rising along +x at DEG degrees (0 < DEG < 45), its foot on the ground at x = 0.4 m, 4 m long
    (along the incline) and 2 m wide, then a 3 m landing at the ramp's top height.
``steps:HEIGHT_M``
    A staircase climbing along +x: 5 steps of riser HEIGHT_M (0 < HEIGHT_M ≤ 0.3) and tread 0.2 m, the
    first riser at x = 0.4 m, then a 3 m landing; 2 m wide.
``rough:AMPLITUDE_M[:SEED]``
    A heightfield over x ∈ [-2, 6] m, y ∈ [-2, 2] m on a 0.05 m grid: uniform noise in ±AMPLITUDE_M
    (0 < AMPLITUDE_M ≤ 0.1) drawn on a 0.2 m lattice and interpolated bilinearly (uneven ground rather
    than gravel: at 0.02 m the steepest facet is about 11°), flat (z = 0) under the start pose and
    blended into the noise around it. SEED (an integer ≥ 0) fixes the noise; without it the world's seed
    does. Around the heightfield the ground plane lies at z = -AMPLITUDE_M.

The start pose (base over x = y = 0) is on flat ground at z = 0 for every terrain. The 45° limit is where
the feet's friction coefficient of 1.0 (see :mod:`mulebot.sim.world`) no longer holds a foot at rest.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np
import numpy.typing as npt

from mulebot.errors import ConfigError

TerrainKind = Literal["flat", "slope", "steps", "rough"]
FORMS: Final = ("flat", "slope:DEG", "steps:HEIGHT_M", "rough:AMPLITUDE_M[:SEED]")

FEATURE_START_X_M: Final = 0.4
"""Where a slope's foot or the first riser is: 0.3 m ahead of the front feet in the stand."""
FEATURE_WIDTH_M: Final = 2.0
SLOPE_LENGTH_M: Final = 4.0
SLOPE_THICKNESS_M: Final = 0.1
MAX_SLOPE_DEG: Final = 45.0
STEP_TREAD_M: Final = 0.2
STEP_COUNT: Final = 5
LANDING_DEPTH_M: Final = 3.0
MAX_STEP_HEIGHT_M: Final = 0.3
ROUGH_SPACING_M: Final = 0.05
ROUGH_NOISE_SPACING_M: Final = 0.2
ROUGH_X_RANGE_M: Final = (-2.0, 6.0)
ROUGH_Y_RANGE_M: Final = (-2.0, 2.0)
ROUGH_FLAT_HALF_M: Final = (0.25, 0.25)
"""Half extents (x, y) of the flat patch under the start pose; the feet stand at about (±0.10, ±0.10) m."""
ROUGH_BLEND_M: Final = 0.15
MAX_ROUGH_AMPLITUDE_M: Final = 0.1


@dataclass(frozen=True)
class Terrain:
    """A parsed terrain string: the kind and its one parameter (and a rough terrain's optional seed)."""

    kind: TerrainKind
    value: float = 0.0
    seed: int | None = None

    def __str__(self) -> str:
        if self.kind == "flat":
            return "flat"
        text = f"{self.kind}:{self.value!r}"
        return text if self.seed is None else f"{text}:{self.seed}"


@dataclass(frozen=True)
class Box:
    """A static box: centre in the world (m), half extents (m), and pitch about +y (rad, negative: nose up)."""

    centre_m: tuple[float, float, float]
    half_extents_m: tuple[float, float, float]
    pitch_rad: float = 0.0


def _error(text: str, why: str) -> ConfigError:
    return ConfigError(f"bad terrain {text!r}: {why}; use one of {', '.join(FORMS)}", terrain=text, forms=list(FORMS))


def _number(text: str, part: str, name: str) -> float:
    try:
        value = float(part)
    except ValueError:
        raise _error(text, f"{name} {part!r} is not a number") from None
    if not math.isfinite(value):
        raise _error(text, f"{name} must be finite")
    return value


def parse_terrain(text: str) -> Terrain:
    """The :class:`Terrain` of a ``--terrain`` string; :class:`ConfigError` naming the valid forms otherwise."""
    kind, *params = text.strip().split(":")
    if kind not in _PARSERS:
        raise _error(text, f"unknown kind {kind!r}")
    low, high, parse = _PARSERS[kind]
    if not low <= len(params) <= high:
        raise _error(text, f"{kind} takes {low if low == high else f'{low} or {high}'} parameter(s)")
    return parse(text, params)


def _flat(_text: str, _params: list[str]) -> Terrain:
    return Terrain("flat")


def _slope(text: str, params: list[str]) -> Terrain:
    deg = _number(text, params[0], "DEG")
    if not 0.0 < deg < MAX_SLOPE_DEG:
        raise _error(text, f"DEG must be in (0, {MAX_SLOPE_DEG:g})")
    return Terrain("slope", deg)


def _steps(text: str, params: list[str]) -> Terrain:
    height = _number(text, params[0], "HEIGHT_M")
    if not 0.0 < height <= MAX_STEP_HEIGHT_M:
        raise _error(text, f"HEIGHT_M must be in (0, {MAX_STEP_HEIGHT_M:g}]")
    return Terrain("steps", height)


def _rough(text: str, params: list[str]) -> Terrain:
    amplitude = _number(text, params[0], "AMPLITUDE_M")
    if not 0.0 < amplitude <= MAX_ROUGH_AMPLITUDE_M:
        raise _error(text, f"AMPLITUDE_M must be in (0, {MAX_ROUGH_AMPLITUDE_M:g}]")
    seed = None
    if len(params) == 2:
        if not params[1].isdigit():
            raise _error(text, f"SEED {params[1]!r} is not an integer ≥ 0")
        seed = int(params[1])
    return Terrain("rough", amplitude, seed)


_PARSERS: Final[dict[str, tuple[int, int, Callable[[str, list[str]], Terrain]]]] = {
    "flat": (0, 0, _flat),
    "slope": (1, 1, _slope),
    "steps": (1, 1, _steps),
    "rough": (1, 2, _rough),
}
"""Each kind's fewest and most parameters and its parser (given the whole text, for the error, and the parameters)."""


def feature_boxes(terrain: Terrain) -> list[Box]:
    """The static boxes on the ground plane: a slope's ramp and landing, or the steps; none otherwise."""
    if terrain.kind == "slope":
        return slope_boxes(terrain.value)
    if terrain.kind == "steps":
        return step_boxes(terrain.value)
    return []


def slope_boxes(deg: float) -> list[Box]:
    """The ramp of ``slope:deg`` (its top face starts on the ground at ``FEATURE_START_X_M``) and its landing."""
    theta = math.radians(deg)
    hx, hy, hz = 0.5 * SLOPE_LENGTH_M, 0.5 * FEATURE_WIDTH_M, 0.5 * SLOPE_THICKNESS_M
    centre = (
        FEATURE_START_X_M + hx * math.cos(theta) + hz * math.sin(theta),
        0.0,
        hx * math.sin(theta) - hz * math.cos(theta),
    )
    top_x_m = FEATURE_START_X_M + SLOPE_LENGTH_M * math.cos(theta)
    top_z_m = SLOPE_LENGTH_M * math.sin(theta)
    landing = Box((top_x_m + 0.5 * LANDING_DEPTH_M, 0.0, 0.5 * top_z_m), (0.5 * LANDING_DEPTH_M, hy, 0.5 * top_z_m))
    return [Box(centre, (hx, hy, hz), -theta), landing]


def step_boxes(height_m: float) -> list[Box]:
    """The staircase of ``steps:height_m``: one box per step, resting on the ground, the last one the landing."""
    boxes = []
    for i in range(STEP_COUNT):
        depth = LANDING_DEPTH_M if i == STEP_COUNT - 1 else STEP_TREAD_M
        top = (i + 1) * height_m
        x0 = FEATURE_START_X_M + i * STEP_TREAD_M
        boxes.append(Box((x0 + 0.5 * depth, 0.0, 0.5 * top), (0.5 * depth, 0.5 * FEATURE_WIDTH_M, 0.5 * top)))
    return boxes


def rough_heights(amplitude_m: float, seed: int) -> npt.NDArray[np.float64]:
    """Heights (m) of the rough grid, indexed ``[iy, ix]``: vertex (ix, iy) is at ``ROUGH_*_RANGE_M[0] + i·spacing``.

    Uniform noise in ±``amplitude_m`` from ``numpy.random.default_rng(seed)`` on the
    ``ROUGH_NOISE_SPACING_M`` lattice, interpolated bilinearly onto the grid and multiplied by a weight
    that is 0 on the flat patch under the start pose and rises linearly to 1 over ``ROUGH_BLEND_M``.
    """
    xs = rough_axis(ROUGH_X_RANGE_M)
    ys = rough_axis(ROUGH_Y_RANGE_M)
    lattice_x = rough_axis(ROUGH_X_RANGE_M, ROUGH_NOISE_SPACING_M)
    lattice_y = rough_axis(ROUGH_Y_RANGE_M, ROUGH_NOISE_SPACING_M)
    lattice = np.random.default_rng(seed).uniform(-amplitude_m, amplitude_m, size=(lattice_y.size, lattice_x.size))
    along_x = np.array([np.interp(xs, lattice_x, row) for row in lattice])
    noise = np.array([np.interp(ys, lattice_y, column) for column in along_x.T]).T
    beyond_x = np.clip((np.abs(xs) - ROUGH_FLAT_HALF_M[0]) / ROUGH_BLEND_M, 0.0, 1.0)
    beyond_y = np.clip((np.abs(ys) - ROUGH_FLAT_HALF_M[1]) / ROUGH_BLEND_M, 0.0, 1.0)
    weight = np.maximum(beyond_x[None, :], beyond_y[:, None])
    heights: npt.NDArray[np.float64] = noise * weight
    return heights


def rough_axis(range_m: tuple[float, float], spacing_m: float = ROUGH_SPACING_M) -> npt.NDArray[np.float64]:
    """Vertex coordinates (m) along one axis of the rough grid (or, with ``spacing_m``, of its noise lattice)."""
    count = round((range_m[1] - range_m[0]) / spacing_m) + 1
    axis: npt.NDArray[np.float64] = range_m[0] + spacing_m * np.arange(count, dtype=np.float64)
    return axis
