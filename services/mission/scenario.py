"""The delivery scenario of one seed (pure): where the parcel starts, the route, the doorstep and the goals.

World frame: the robot spawns standing over the origin, facing +x (through the stack the gait's stand, which
centres the feet under the CoM, sets the base a little back; the arms plan from where it stands). The parcel
lies on the ground in front of it, its centre :data:`PICK_X_M` ahead (the front knees reach x ≈ 0.18 m, the clamp's
ground reach ends near 0.27 m), with small seeded offsets in x, y and yaw. The doorstep is laid out from a
stop point: its near edge :data:`STEP_EDGE_AHEAD_M` and the parcel's goal on the step top
:data:`PLACE_AHEAD_M` beyond it. The route runs straight along +x to :data:`STAND_OFF_M` short of that stop
point. The platform goal is :data:`PLATFORM_GOAL_X_M` on the tray in the base frame.

Parcel size default 0.10 × 0.20 × 0.12 m (length x, width y, height z), 0.5 kg. Why 0.12 m tall rather than
0.08: with the ±2.8 rad arm joints, the grasp that carries a parcel from the ground onto the platform points
the tools up, so the wrist sits 0.07 m below the pads; pads high on a 0.12 m face keep it clear of the ground,
and no grasp of an 0.08 m parcel passes the planner's checks (see docs/arms.md).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import Final

from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.services.arms.grasp import Parcel

Vec3 = tuple[float, float, float]

PICK_X_M: Final = 0.25
PICK_JITTER_X_M: Final = 0.005
PICK_JITTER_Y_M: Final = 0.005
PICK_JITTER_YAW_RAD: Final = math.radians(2.0)
PLATFORM_GOAL_X_M: Final = 0.0
PLACE_AHEAD_M: Final = 0.25
STEP_EDGE_AHEAD_M: Final = 0.19
"""How far ahead of the stop point the doorstep's near edge is (the parcel's goal: :data:`PLACE_AHEAD_M`)."""
STAND_OFF_M: Final = 0.03
"""The route's last waypoint is this far short of the stop point the doorstep is laid out from, so the parcel
goes down about 0.28 m ahead of the base with its near face 4 cm clear of the front knees: nearer, a parcel
turned a few degrees in the pads can catch a knee (after a walk the knees stand further forward than in the
nominal stand). The arms reach far enough beyond that point to cover the walk's stopping error.
docs/decisions/delivery-placement.md has what was measured."""
DOOR_DISTANCE_M: Final = (0.5, 0.9)
STEP_HEIGHT_M: Final = (0.03, 0.06)
DEFAULT_PARCEL: Final = Parcel(length_m=0.10, width_m=0.20, height_m=0.12, mass_kg=0.5)


@dataclass(frozen=True)
class Scenario:
    """Everything a run needs that the seed decides."""

    seed: int
    parcel: Parcel
    parcel_centre_m: Vec3
    parcel_yaw_rad: float
    stop_x_m: float
    waypoints_m: tuple[tuple[float, float], ...]
    step_height_m: float
    step_edge_x_m: float
    doorstep_goal_m: Vec3

    def platform_goal_in_base_m(self, spec: RobotSpec = DEFAULT_SPEC) -> Vec3:
        """Where the parcel's centre should rest on the tray, in the base frame."""
        return (PLATFORM_GOAL_X_M, 0.0, spec.platform_top_z_m + 0.5 * self.parcel.height_m)


def make_scenario(
    seed: int,
    parcel: Parcel = DEFAULT_PARCEL,
    step_height_m: float | None = None,
    door_distance_m: float | None = None,
) -> Scenario:
    """The scenario of ``seed``; ``step_height_m`` and ``door_distance_m`` override the seeded values.

    A door distance of 0 is the in-place variant: the route is empty and the doorstep is laid out from a stop
    point :data:`STAND_OFF_M` ahead of the spawn point, where a walk would have stopped short of it, so the
    parcel goes down as far ahead of the base as after a walk (the doorstep covers where the parcel starts, so
    the runner adds it once the parcel is on the platform).
    """
    rng = random.Random(seed)
    dx = rng.uniform(-PICK_JITTER_X_M, PICK_JITTER_X_M)
    dy = rng.uniform(-PICK_JITTER_Y_M, PICK_JITTER_Y_M)
    yaw = rng.uniform(-PICK_JITTER_YAW_RAD, PICK_JITTER_YAW_RAD)
    distance = rng.uniform(*DOOR_DISTANCE_M) if door_distance_m is None else door_distance_m
    height = rng.uniform(*STEP_HEIGHT_M) if step_height_m is None else step_height_m
    stop = distance if distance > 0.0 else STAND_OFF_M
    edge = stop + STEP_EDGE_AHEAD_M
    return Scenario(
        seed=seed,
        parcel=parcel,
        parcel_centre_m=(PICK_X_M + dx, dy, 0.5 * parcel.height_m),
        parcel_yaw_rad=yaw,
        stop_x_m=distance,
        waypoints_m=((0.5 * distance, 0.0), (distance - STAND_OFF_M, 0.0)) if distance > 0.0 else (),
        step_height_m=height,
        step_edge_x_m=edge,
        doorstep_goal_m=(stop + PLACE_AHEAD_M, 0.0, height + 0.5 * parcel.height_m),
    )
