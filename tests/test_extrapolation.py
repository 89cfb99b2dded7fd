"""A streamed joint command caught up with the sim along its velocity (``mulebot.sim.extrapolation``)."""

from __future__ import annotations

import pytest

from mulebot.sim.extrapolation import caught_up
from mulebot.sim.world import CARRY_S


def test_a_late_command_is_caught_up_along_its_velocity() -> None:
    """20 ms after its stamp, a target moving at 0.5 rad/s is 0.01 rad on; a joint without a velocity holds."""
    positions = {"left_arm_shoulder": 1.0, "left_arm_elbow": -0.5}
    targets = caught_up(positions, {"left_arm_shoulder": 0.5}, 1_000_000_000, 1_020_000_000)
    assert targets["left_arm_shoulder"] == pytest.approx(1.01)
    assert targets["left_arm_elbow"] == -0.5


def test_the_catch_up_is_bounded_and_never_backwards() -> None:
    """Long after its stamp it moves at most CARRY_S along the velocity; stamped after now (a reset) it holds."""
    positions, speeds = {"left_arm_shoulder": 1.0}, {"left_arm_shoulder": 0.5}
    assert caught_up(positions, speeds, 0, 10_000_000_000)["left_arm_shoulder"] == pytest.approx(1.0 + 0.5 * CARRY_S)
    assert caught_up(positions, speeds, 5_000_000_000, 0) == positions
    assert caught_up(positions, None, 0, 10_000_000) == positions
