"""The delivery state machine and the seeded scenario (pure)."""

from __future__ import annotations

import pytest

from mulebot.errors import ConfigError
from mulebot.services.mission.machine import ORDER, DeliveryMachine, StageResult
from mulebot.services.mission.scenario import DEFAULT_PARCEL, STAND_OFF_M, STEP_EDGE_AHEAD_M, make_scenario


def run_machine(outcomes: dict[str, str]) -> DeliveryMachine:
    """Feed the machine each stage's outcome (default ok) until it ends; bounded by the stage count."""
    machine = DeliveryMachine()
    for _ in range(len(ORDER) + 1):
        if machine.stage is None:
            break
        machine.advance(StageResult(machine.stage, outcomes.get(machine.stage, "ok"), 0.0, 1.0))  # type: ignore[arg-type]
    return machine


def test_all_stages_ok_is_a_successful_mission() -> None:
    """Every stage in order, then done; success is true and the summary lists the six stages."""
    machine = run_machine({})
    assert machine.status == "done" and machine.success
    assert [s["stage"] for s in machine.summary()["stages"]] == list(ORDER)


def test_any_failure_goes_to_the_safe_stance_then_fails() -> None:
    """A failed pick-up is followed by safe_stance and nothing else; the mission fails."""
    machine = run_machine({"pick_up": "failed"})
    assert [r.stage for r in machine.results] == ["spawn", "pick_up", "safe_stance"]
    assert machine.status == "failed" and not machine.success


def test_a_skipped_walk_runs_on_but_is_not_success() -> None:
    """Walking skipped: the doorstep stages still run, the status is done, success is false."""
    machine = run_machine({"walk": "skipped"})
    assert [r.stage for r in machine.results] == list(ORDER)
    assert machine.status == "done" and not machine.success
    walk = next(s for s in machine.summary()["stages"] if s["stage"] == "walk")
    assert walk["success"] is False and walk["outcome"] == "skipped"


def test_a_result_for_the_wrong_stage_is_refused() -> None:
    """Reporting pick_up while the machine waits for spawn is a ConfigError naming the stage."""
    with pytest.raises(ConfigError) as info:
        DeliveryMachine().advance(StageResult("pick_up", "ok", 0.0, 0.0))
    assert info.value.details["stage"] == "pick_up"


def test_scenario_is_a_function_of_the_seed() -> None:
    """Same seed, same scenario; another seed moves the parcel; overrides win; routes stop short; in place: none."""
    assert make_scenario(3) == make_scenario(3)
    assert make_scenario(3).parcel_centre_m != make_scenario(4).parcel_centre_m
    fixed = make_scenario(3, step_height_m=0.05, door_distance_m=0.7)
    assert fixed.step_height_m == 0.05 and fixed.waypoints_m[-1] == pytest.approx((0.7 - STAND_OFF_M, 0.0))
    assert fixed.step_edge_x_m == pytest.approx(0.7 + STEP_EDGE_AHEAD_M)
    assert fixed.doorstep_goal_m[2] == pytest.approx(0.05 + 0.5 * DEFAULT_PARCEL.height_m)
    in_place = make_scenario(3, door_distance_m=0.0)
    assert in_place.waypoints_m == ()
    # the doorstep lies as far ahead of the unmoved robot as it does of a walked one at its last waypoint
    walked_goal_ahead_m = fixed.doorstep_goal_m[0] - fixed.waypoints_m[-1][0]
    assert in_place.doorstep_goal_m[0] == pytest.approx(walked_goal_ahead_m)
    assert in_place.step_edge_x_m == pytest.approx(fixed.step_edge_x_m - fixed.waypoints_m[-1][0])
