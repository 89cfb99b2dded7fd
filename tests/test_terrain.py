"""Terrain strings, their geometry, and the pybullet bodies built from them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mulebot.errors import ConfigError
from mulebot.sim.world import SimWorld
from mulebot.terrain import (
    FEATURE_START_X_M,
    ROUGH_FLAT_HALF_M,
    ROUGH_X_RANGE_M,
    ROUGH_Y_RANGE_M,
    STEP_COUNT,
    STEP_TREAD_M,
    Terrain,
    feature_boxes,
    parse_terrain,
    rough_axis,
    rough_heights,
    slope_boxes,
    step_boxes,
)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("flat", Terrain("flat")),
        ("slope:10", Terrain("slope", 10.0)),
        ("steps:0.05", Terrain("steps", 0.05)),
        ("rough:0.02", Terrain("rough", 0.02)),
        ("rough:0.02:7", Terrain("rough", 0.02, 7)),
    ],
)
def test_valid_strings_parse_and_print_back(text: str, expected: Terrain) -> None:
    """Each documented form parses to its Terrain, and str() gives a string that parses to the same."""
    assert parse_terrain(text) == expected
    assert parse_terrain(str(expected)) == expected


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("hills", "unknown kind 'hills'"),
        ("slope", "slope takes 1 parameter"),
        ("slope:abc", "DEG 'abc' is not a number"),
        ("slope:50", "DEG must be in (0, 45)"),
        ("slope:nan", "DEG must be finite"),
        ("steps:0", "HEIGHT_M must be in (0, 0.3]"),
        ("steps:0.1:3", "steps takes 1 parameter"),
        ("rough:-0.01", "AMPLITUDE_M must be in (0, 0.1]"),
        ("rough:0.02:x", "SEED 'x' is not an integer"),
        ("flat:1", "flat takes 0 parameter"),
    ],
)
def test_bad_strings_raise_config_errors_that_list_the_forms(text: str, fragment: str) -> None:
    """A bad terrain string raises ConfigError saying what is wrong and listing the valid forms."""
    with pytest.raises(ConfigError) as caught:
        parse_terrain(text)
    assert fragment in caught.value.message
    assert "rough:AMPLITUDE_M[:SEED]" in caught.value.message
    assert caught.value.details["terrain"] == text


def test_slope_ramp_starts_on_the_ground_and_rises_at_the_angle() -> None:
    """The ramp's top face passes through (start, 0) and its far edge is at length·sin(θ), level with the landing."""
    deg = 12.0
    ramp, landing = slope_boxes(deg)
    theta = -ramp.pitch_rad
    assert theta == pytest.approx(math.radians(deg))
    hx, _, hz = ramp.half_extents_m
    cx, _, cz = ramp.centre_m

    def top_corner(sign: float) -> tuple[float, float]:
        return (
            cx + sign * hx * math.cos(theta) - hz * math.sin(theta),
            cz + sign * hx * math.sin(theta) + hz * math.cos(theta),
        )

    start, end = top_corner(-1.0), top_corner(1.0)
    assert start == pytest.approx((FEATURE_START_X_M, 0.0), abs=1e-12)
    assert (end[1] - start[1]) / (end[0] - start[0]) == pytest.approx(math.tan(theta))
    assert landing.centre_m[2] + landing.half_extents_m[2] == pytest.approx(end[1])
    assert landing.centre_m[0] - landing.half_extents_m[0] == pytest.approx(end[0])


def test_steps_rise_by_the_height_every_tread() -> None:
    """Step k's top is at (k+1)·h, the treads are contiguous 0.2 m, and every box rests on the ground."""
    boxes = step_boxes(0.07)
    assert len(boxes) == STEP_COUNT
    for k, box in enumerate(boxes):
        assert box.centre_m[2] + box.half_extents_m[2] == pytest.approx((k + 1) * 0.07)
        assert box.centre_m[2] - box.half_extents_m[2] == pytest.approx(0.0)
        assert box.centre_m[0] - box.half_extents_m[0] == pytest.approx(FEATURE_START_X_M + k * STEP_TREAD_M)
    assert feature_boxes(Terrain("flat")) == [] == feature_boxes(Terrain("rough", 0.02))


def test_rough_heights_are_seeded_bounded_and_flat_under_the_start() -> None:
    """The noise is within ±amplitude, zero on the start patch, the same for a seed and different across seeds."""
    xs, ys = rough_axis(ROUGH_X_RANGE_M), rough_axis(ROUGH_Y_RANGE_M)
    heights = rough_heights(0.03, seed=5)
    assert heights.shape == (ys.size, xs.size)
    assert np.abs(heights).max() <= 0.03
    assert np.abs(heights).max() > 0.02
    patch = (np.abs(xs)[None, :] <= ROUGH_FLAT_HALF_M[0]) & (np.abs(ys)[:, None] <= ROUGH_FLAT_HALF_M[1])
    assert np.all(heights[patch] == 0.0)
    assert np.array_equal(heights, rough_heights(0.03, seed=5))
    assert not np.array_equal(heights, rough_heights(0.03, seed=6))


@pytest.mark.sim
def test_the_heightfield_in_pybullet_matches_the_grid() -> None:
    """Ray casts on the built heightfield find the grid's heights at its vertices (orientation and offset right)."""
    terrain = parse_terrain("rough:0.05:9")
    heights = rough_heights(0.05, seed=9)
    xs, ys = rough_axis(ROUGH_X_RANGE_M), rough_axis(ROUGH_Y_RANGE_M)
    rng = np.random.default_rng(1)
    with SimWorld(terrain=terrain) as world:
        for _ in range(40):
            ix, iy = int(rng.integers(1, xs.size - 1)), int(rng.integers(1, ys.size - 1))
            assert world.ground_height_m(float(xs[ix]), float(ys[iy])) == pytest.approx(heights[iy, ix], abs=1e-6)
        # the rough kind's seed wins over the world's; without one, the world's seed picks the noise
        assert world.seed == 0
    with SimWorld(terrain="rough:0.05", seed=9) as world:
        assert world.ground_height_m(float(xs[10]), float(ys[10])) == pytest.approx(heights[10, 10], abs=1e-6)
