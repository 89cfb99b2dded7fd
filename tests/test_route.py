"""The walk's steering phases (pure): the stance check and the stepping in place that squares it.

A stop leaves each foot where its last step landed. With a front foot 6 cm ahead of the others, the arms find no
path from the platform to a doorstep 26 cm ahead (the failure a loaded CI worker met); squared, they do.
"""

from __future__ import annotations

from collections.abc import Mapping

import pytest

from mulebot.robot.kinematics import leg_ik
from mulebot.robot.names import LEGS
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.services.arms.clearance import Box, measured_scene
from mulebot.services.arms.errors import GraspError
from mulebot.services.arms.transfer import plan_transfer
from mulebot.services.gait.gaits import gait_named
from mulebot.services.mission.route import (
    SQUARE_ATTEMPTS,
    SQUARE_CYCLES,
    SQUARE_TOLERANCE_M,
    Route,
    Steer,
    Walking,
    WalkPlan,
    stance_spread_m,
    step_in_place,
    walk_route,
)
from mulebot.services.mission.scenario import make_scenario


def _legs(forward_m: Mapping[str, float]) -> dict[str, float]:
    """Leg joints with each foot under its hip at the stand height, moved ``forward_m[leg]`` along base x."""
    joints: dict[str, float] = {}
    z = DEFAULT_SPEC.stance.foot_z_in_base_m
    for leg in LEGS:
        x, y, _ = DEFAULT_SPEC.hip_in_base_m(leg)
        joints.update(leg_ik(leg, (x + forward_m.get(leg, 0.0), y, z)).joints())
    return joints


def test_the_spread_is_how_far_the_feet_are_out_of_line() -> None:
    assert stance_spread_m(_legs({})) == pytest.approx(0.0, abs=1e-9)
    assert stance_spread_m(_legs(dict.fromkeys(LEGS, 0.03))) == pytest.approx(0.0, abs=1e-9)  # all shifted: square
    assert stance_spread_m(_legs({"left_front": 0.04, "right_rear": -0.01})) == pytest.approx(0.05, abs=1e-9)


def test_stepping_in_place_is_a_trot_at_zero_speed_for_its_cycles() -> None:
    now = [10.0]
    steer = step_in_place(lambda: now[0])
    command = steer((0.0, 0.0, 0.0), 0.0)
    assert command is not None and (command.gait, command.vx_m_s, command.yaw_rate_rad_s) == ("trot", 0.0, 0.0)
    end_s = 10.0 + SQUARE_CYCLES * gait_named("trot").period_s
    now[0] = end_s - 1e-6
    assert steer((0.0, 0.0, 0.0), 0.0) is not None
    now[0] = end_s
    assert steer((0.0, 0.0, 0.0), 0.0) is None


def _plan_take_off(joints: Mapping[str, float]) -> float:
    """Plan seed 1's take-off with the robot stopped 2 cm past its stop point (as in that CI run); the pitch."""
    s = make_scenario(1)
    goal = (0.265, 0.0, -0.066)
    base_x = s.doorstep_goal_m[0] - goal[0]
    edge = s.step_edge_x_m - base_x
    scene = measured_scene(joints).with_box(Box("doorstep", (edge, edge + 1.0), (-10.0, goal[2] - 0.06)))
    return plan_transfer(s.parcel, (0.019, 0.001, 0.096), goal, scene).pitch_rad


def test_a_foot_left_forward_blocks_the_take_off_and_a_square_stance_clears_it() -> None:
    with pytest.raises(GraspError, match="of the ground"):
        _plan_take_off(_legs({"right_front": 0.06}))
    assert stance_spread_m(_legs({"right_front": 0.06})) > SQUARE_TOLERANCE_M
    _plan_take_off(_legs({}))


class _Robot:
    """A scripted robot for the phase order: each drive runs its steer once, then lands the feet as told."""

    def __init__(self, spreads: list[float]) -> None:
        self.spreads = spreads
        self.driven: list[str] = []
        self.time_s = 0.0

    def drive(self, steer: Steer) -> bool:
        command = steer((1.0, 0.0, 0.0), 0.0)
        self.driven.append("none" if command is None else f"{command.gait}:{command.vx_m_s}")
        self.time_s += 100.0  # past any stepping in place
        return True

    def joints(self) -> dict[str, float]:
        spread = self.spreads.pop(0) if self.spreads else 0.0
        return _legs({"left_front": spread})


def _walk(spreads: list[float]) -> list[str]:
    robot = _Robot(spreads)
    route = Route(WalkPlan(((0.5, 0.0), (1.0, 0.0)), "walk", 90.0), (0.0, 0.0))
    assert walk_route(route, Walking(robot.drive, lambda: 0.0, robot.joints, lambda: robot.time_s))
    return robot.driven


def test_the_walk_squares_the_stance_only_when_a_foot_is_out_of_line() -> None:
    assert _walk([0.0]) == ["none"]  # at the stop already, heading right, feet in line: one phase
    assert _walk([0.04, 0.0]) == ["none", "trot:0.0"]
    assert _walk([0.04] * 5) == ["none"] + ["trot:0.0"] * SQUARE_ATTEMPTS  # bounded
