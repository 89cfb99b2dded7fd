"""Clearance of a clamped parcel as the arms move: its outline turns and travels with the tools (pure).

Both arms share the same angles (they mirror each other across y = 0), so every check takes the left arm's
angles. The parcel's outline (x-z) is sampled every :data:`OUTLINE_SPACING_M` and compared with the scene's
boxes as points: a box corner can reach at most half a spacing inside the outline unnoticed, which the
margins cover.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from mulebot.robot.kinematics import tool_in_base_batch
from mulebot.robot.limb import FloatArray
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.services.arms.clearance import ARM_MARGIN_M, MARGIN_M, Scene, arm_gaps_m, rectangle_gaps_m
from mulebot.services.arms.grasp import Parcel

OUTLINE_SPACING_M = 0.01
LEG_SAMPLES = 50


@dataclass(frozen=True)
class Clamp:
    """A parcel as held: the pads' offset (x, z) from its centre and the tool pitch at the grasp (rad)."""

    parcel: Parcel
    pad_offset_xz_m: tuple[float, float]
    grasp_pitch_rad: float


def parcel_outline_m(clamp: Clamp, left_rad: FloatArray, spec: RobotSpec = DEFAULT_SPEC) -> FloatArray:
    """Points (N, P, 2) on the parcel's x-z outline at left-arm poses (N, 3); it turns by ``pitch − grasp pitch``."""
    q = np.asarray(left_rad, dtype=np.float64).reshape(-1, 3)
    tools, pitch = tool_in_base_batch("left", q, spec)
    back = 0.5 * spec.arm.pad_length_m
    pads = np.column_stack((tools[:, 0] - back * np.cos(pitch), tools[:, 2] + back * np.sin(pitch)))
    p = clamp.parcel
    hx, hz = 0.5 * p.length_m, 0.5 * p.height_m
    nx = max(2, math.ceil(p.length_m / OUTLINE_SPACING_M) + 1)
    nz = max(2, math.ceil(p.height_m / OUTLINE_SPACING_M) + 1)
    xs, zs = np.linspace(-hx, hx, nx), np.linspace(-hz, hz, nz)
    sides = (
        np.column_stack((xs, np.full(nx, -hz))),
        np.column_stack((xs, np.full(nx, hz))),
        np.column_stack((np.full(nz, -hx), zs)),
        np.column_stack((np.full(nz, hx), zs)),
    )
    outline = np.vstack(sides) - np.asarray(clamp.pad_offset_xz_m)  # from the pad centre, in the parcel's frame
    turn = pitch - clamp.grasp_pitch_rad
    c, s = np.cos(turn)[:, None], np.sin(turn)[:, None]
    x = pads[:, 0:1] + c * outline[None, :, 0] + s * outline[None, :, 1]
    z = pads[:, 1:2] - s * outline[None, :, 0] + c * outline[None, :, 1]
    points: FloatArray = np.stack((x, z), axis=2)
    return points


def carry_gaps_m(
    clamp: Clamp, left_rad: FloatArray, scene: Scene, spec: RobotSpec = DEFAULT_SPEC
) -> tuple[FloatArray, FloatArray]:
    """Per left-arm pose (N, 3): the arm's gap to the ground and extras, and the parcel's gap to the whole scene."""
    q = np.asarray(left_rad, dtype=np.float64).reshape(-1, 3)
    arm = arm_gaps_m(scene, "left", q, spec)
    points = parcel_outline_m(clamp, q, spec)
    band = (-0.5 * clamp.parcel.width_m, 0.5 * clamp.parcel.width_m)
    parcel = rectangle_gaps_m(scene, points.reshape(-1, 2), 0.0, 0.0, band).reshape(q.shape[0], -1).min(axis=1)
    return arm, parcel


def carry_free(clamp: Clamp, left_rad: FloatArray, scene: Scene, spec: RobotSpec = DEFAULT_SPEC) -> np.ndarray:
    """Mask (N,) of the poses where the arm and the parcel keep their margins."""
    arm, parcel = carry_gaps_m(clamp, left_rad, scene, spec)
    free: np.ndarray = (arm >= ARM_MARGIN_M) & (parcel >= MARGIN_M)
    return free


def carry_clearance_m(clamp: Clamp, poses_rad: FloatArray, scene: Scene, spec: RobotSpec = DEFAULT_SPEC) -> float:
    """The parcel's smallest gap (m) along straight joint legs through ``poses_rad`` (M, 3)."""
    s = np.linspace(0.0, 1.0, LEG_SAMPLES)[:, None]
    dense = np.vstack([a + s * (b - a) for a, b in itertools.pairwise(poses_rad)])
    return float(carry_gaps_m(clamp, dense, scene, spec)[1].min())
