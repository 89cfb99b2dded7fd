"""Pure properties of the gait planner: continuity, leg planes and reach, the crawl's stance count and margin."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mulebot.errors import ConfigError
from mulebot.robot.kinematics import leg_ik
from mulebot.robot.names import LEGS
from mulebot.robot.pose import stowed_arm_targets
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.commands import GaitName
from mulebot.services.gait.com import com_in_base_m, stand_com_x_m
from mulebot.services.gait.crawl import plan_sway
from mulebot.services.gait.feedback import BaseEstimate
from mulebot.services.gait.gaits import GAITS, gait_named
from mulebot.services.gait.planner import Command, PlannerConfig, Sensing, initial_state, step
from mulebot.services.gait.stability import stability_margin_m

DT_S = 0.005
FINE_DT_S = 0.001
MAX_FOOT_SPEED_M_S = 4.0
"""No planned foot moves faster than this: the fastest legitimate motion seen, a 0.08 s pace swing down from
a 4 cm step, peaks near 2.5 m/s; a jump would not shrink with the 1 ms step and would exceed 4 mm."""
CONFIG = PlannerConfig(com_x_m=stand_com_x_m())
MOVING: list[GaitName] = [g for g in GAITS if g != "stand"]

segments = st.lists(
    st.tuples(
        st.sampled_from(list(GAITS)),
        st.floats(-0.3, 0.3),
        st.floats(-0.6, 0.6),
        st.integers(100, 1000),
    ),
    min_size=1,
    max_size=5,
)
attitudes = st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.floats(-0.5, 0.5), st.floats(-0.3, 0.3))


@settings(max_examples=30, deadline=None)
@given(segments, attitudes, st.booleans())
def test_targets_are_continuous_in_plane_and_reachable(
    plan: list[tuple[GaitName, float, float, int]], attitude: tuple[float, float, float, float], sensed: bool
) -> None:
    """Across phase boundaries, gait changes and speed changes, no foot target jumps, leaves its plane or reach."""
    state = initial_state()
    previous = None
    tick = 0
    for gait, vx, yaw_rate, ticks in plan:
        for _ in range(ticks):
            tick += 1
            contacts = {leg: (tick // 35 + i) % 3 != 0 for i, leg in enumerate(LEGS)} if sensed else None
            sensing = Sensing(BaseEstimate(*attitude), contacts)
            command = Command(gait=gait, vx_m_s=vx, yaw_rate_rad_s=yaw_rate)
            state, out = step(state, command, sensing, FINE_DT_S, CONFIG)
            for leg, foot in out.feet_in_base_m.items():
                assert foot[1] == DEFAULT_SPEC.hip_in_base_m(leg)[1]
                leg_ik(leg, foot)  # raises if out of reach or beyond a joint limit
                if previous is not None:
                    assert math.dist(foot, previous[leg]) <= MAX_FOOT_SPEED_M_S * FINE_DT_S
            previous = out.feet_in_base_m


@pytest.mark.parametrize("gait", MOVING)
def test_steady_gait_follows_its_definition(gait: GaitName) -> None:
    """After the start, each leg swings once a cycle, lifting at its offset + duty and landing at its offset."""
    pattern = gait_named(gait)
    state = initial_state()
    lifts: dict[str, list[float]] = {leg: [] for leg in LEGS}
    swinging = dict.fromkeys(LEGS, False)
    for _ in range(round(4 * pattern.period_s / DT_S)):
        state, out = step(state, Command(gait=gait, vx_m_s=0.1), Sensing(), DT_S, CONFIG)
        for leg in LEGS:
            if out.swing[leg] and not swinging[leg]:
                lifts[leg].append(state.clock.phase_cycles)
            swinging[leg] = out.swing[leg]
    for leg in LEGS:
        expected = (pattern.offset(leg) + pattern.duty) % 1.0
        assert len(lifts[leg]) >= 3
        for phase in lifts[leg][1:]:
            assert abs((phase - expected + 0.5) % 1.0 - 0.5) < 2 * DT_S / pattern.period_s


def test_report_gait_definitions() -> None:
    """The walk's footfalls follow 1-3-2-4, trot pairs diagonals, pace sides, bound ends, canter and gallop beats."""
    walk = gait_named("walk")
    order = sorted(LEGS, key=walk.offset)
    assert [LEGS.index(leg) + 1 for leg in order] == [1, 3, 2, 4]
    assert walk.duty >= 0.75
    assert all(walk.stance_count(k / 200) >= 3 for k in range(200))
    trot, pace, bound = gait_named("trot"), gait_named("pace"), gait_named("bound")
    assert trot.offset("left_front") == trot.offset("right_rear") != trot.offset("right_front")
    assert trot.offset("right_front") == trot.offset("left_rear")
    assert pace.offset("left_front") == pace.offset("left_rear") != pace.offset("right_front")
    assert bound.offset("left_front") == bound.offset("right_front") != bound.offset("left_rear")
    canter = gait_named("canter")
    beats = sorted(LEGS, key=lambda leg: (canter.offset(leg) - canter.offset("right_rear")) % 1.0)
    assert beats[0] == "right_rear" and set(beats[1:3]) == {"left_rear", "right_front"} and beats[3] == "left_front"
    assert canter.offset("left_rear") == canter.offset("right_front")
    gallop = gait_named("gallop")
    beats = sorted(LEGS, key=lambda leg: (gallop.offset(leg) - gallop.offset("right_rear")) % 1.0)
    assert beats == ["right_rear", "left_rear", "right_front", "left_front"]
    # duty 0.6: no suspension, two feet down at least (a pair, or LF + RR as the lead hands over)
    assert min(gallop.stance_count(k / 200) for k in range(200)) == 2


def test_unknown_gait_and_bad_dt_raise_typed_errors() -> None:
    """A gait name outside the table and a negative or NaN dt are ConfigErrors naming the problem."""
    with pytest.raises(ConfigError, match="no gait named"):
        gait_named("hop")
    with pytest.raises(ConfigError):
        step(initial_state(), Command(), Sensing(), -0.01)
    with pytest.raises(ConfigError):
        step(initial_state(), Command(vx_m_s=math.nan), Sensing(), DT_S)


@pytest.mark.parametrize("speed", [0.03, 0.06])
def test_crawl_keeps_three_feet_and_the_margin(speed: float) -> None:
    """In the crawl, at every planned instant at least three feet stand and the CoM is 10 mm inside their polygon."""
    walk = gait_named("walk")
    state = initial_state()
    arms = stowed_arm_targets()
    worst = math.inf
    for tick in range(round(4 * walk.period_s / DT_S)):
        state, out = step(state, Command(gait="walk", vx_m_s=speed), Sensing(), DT_S, CONFIG)
        stance = [leg for leg in LEGS if not out.swing[leg]]
        assert len(stance) >= 3
        if tick * DT_S < 1.0:  # the feet move under the CoM first
            continue
        joints = dict(arms)
        for leg, foot in out.feet_in_base_m.items():
            joints.update(leg_ik(leg, foot).joints())
        com_x, com_y, _ = com_in_base_m(joints)
        support = [(out.feet_in_base_m[leg][0], out.feet_in_base_m[leg][1]) for leg in stance]
        worst = min(worst, stability_margin_m((com_x, com_y), support))
    assert worst >= 0.010


def test_crawl_unloads_a_foot_before_it_lifts() -> None:
    """A crawling stance foot rises by the gait's unloading height just before its swing, smoothly from zero."""
    walk = gait_named("walk")
    state = initial_state()
    rises: list[float] = []
    z_stance = None
    for _ in range(round(3 * walk.period_s / DT_S)):
        state, out = step(state, Command(gait="walk", vx_m_s=0.04), Sensing(), DT_S, CONFIG)
        if out.swing["left_front"]:
            if rises:
                break
            continue
        z = out.feet_in_base_m["left_front"][2]
        lifts_in = (walk.duty - out.leg_phase["left_front"]) % 1.0 * walk.period_s
        if lifts_in > walk.unload_s + 0.05:
            z_stance = z
        elif z_stance is not None:
            rises.append(z - z_stance)
    assert rises and rises[0] == pytest.approx(0.0, abs=2e-4)
    assert max(rises) == pytest.approx(walk.unload_m, abs=3e-4)


@pytest.mark.parametrize("stride_mm", [0, 50, 100, 140])
def test_sway_plan_reaches_its_target_margin(stride_mm: int) -> None:
    """The planned sway gives each swing the requested 15 mm margin, aft for the front swings, forward for the rear."""
    plan = plan_sway(gait_named("walk"), stride_mm, 15.0)
    assert all(m >= 0.015 - 1e-6 for m in plan.margin_m)
    assert plan.during("left_front") < 0 < plan.during("right_rear")
