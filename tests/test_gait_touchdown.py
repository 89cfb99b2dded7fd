"""The start of a gait from a stand (always at phase 0) and the press after an early touchdown."""

from __future__ import annotations

import itertools

import pytest

from mulebot.errors import ConfigError
from mulebot.services.gait.gaits import GAITS, Gait, gait_named
from mulebot.services.gait.legs import LegInputs, LegParams, LegState, step_leg
from mulebot.services.gait.phase import GaitClock

DT_S = 0.004
PARAMS = LegParams()
SWING_S = 0.26


def _swing(progress: float) -> LegState:
    """A swing of the crawl (2 cm clearance) that has gone ``progress`` of its way."""
    return LegState(True, False, progress, SWING_S, (-0.05, 0.0), (0.0, 0.0))


def _inputs(phase: float, contact: bool, press_m: float) -> LegInputs:
    """The crawl's timing, standing still, with the given contact and press limit."""
    return LegInputs(phase, 0.9, 2.6, 0.02, 0.0, 0.04, contact, True, press_m=press_m)


def _land(progress: float, press_m: float, steps: int = 60) -> tuple[LegState, list[float]]:
    """Touch down early (contact at ``progress`` of the swing) and stand ``steps`` more steps in contact."""
    ls = step_leg(_swing(progress), _inputs(0.99, True, press_m), DT_S, PARAMS)
    assert not ls.swinging
    heights = [ls.foot_xz_m[1]]
    for k in range(steps):
        ls = step_leg(ls, _inputs(0.01 + k * DT_S / 2.6, True, press_m), DT_S, PARAMS)
        heights.append(ls.foot_xz_m[1])
    return ls, heights


def test_an_early_touchdown_above_the_stance_height_is_pressed_down_to_it() -> None:
    """A foot that touched 1.4 mm high goes on down to the stance height at press_rate_m_s, and no further."""
    ls, z = _land(0.9, 0.002)
    touched = z[0]
    assert 0.001 < touched < 0.002
    steps = [a - b for a, b in itertools.pairwise(z)]
    assert max(steps) <= PARAMS.press_rate_m_s * DT_S + touched * DT_S / PARAMS.height_relax_s + 1e-12
    # at the stance height, less at most the 3 % the height relaxation also took while the press ran
    assert abs(z[-1]) < 0.03 * touched and ls.press_m == pytest.approx(0.0, abs=1e-9)
    assert min(z) > -0.03 * touched


def test_a_step_up_keeps_all_but_the_press_limit_of_its_height() -> None:
    """A foot that touched 10 mm high (a step) is pressed by 2 mm, then only the slow height relaxation acts."""
    ls, z = _land(0.75, 0.002, steps=25)  # 0.1 s: the press is done, the 1 s relaxation has barely begun
    _, z_unpressed = _land(0.75, 0.0, steps=25)
    assert z[0] > 0.009 and ls.press_m == pytest.approx(0.0, abs=1e-9)
    assert 0.0018 < z_unpressed[-1] - z[-1] <= 0.002  # the 2 mm, less what the relaxation took of them


def test_no_press_without_a_limit_or_after_a_planned_touchdown() -> None:
    """press_m = 0 (every gait but the crawl) leaves the touchdown height; a swing that ran its course is not
    pressed either (it ended at the stance height)."""
    _, z_off = _land(0.9, 0.0)
    assert z_off[-1] == pytest.approx(z_off[0] * (1.0 - DT_S / PARAMS.height_relax_s) ** 60)
    planned = LegState(True, False, 1.0 - DT_S / SWING_S, SWING_S, (-0.05, 0.0), (0.04, 0.0))
    assert step_leg(planned, _inputs(0.99, False, 0.002), DT_S, PARAMS).press_m == 0.0
    assert GAITS["walk"].press_m == 0.002
    assert all(g.press_m == 0.0 for name, g in GAITS.items() if name != "walk")


def test_a_negative_press_is_a_config_error() -> None:
    """A gait with a negative press limit is rejected with a ConfigError that names it."""
    with pytest.raises(ConfigError, match="press"):
        Gait("walk", (0.0, 0.5, 0.25, 0.75), 0.9, 2.6, 0.02, press_m=-0.001)


@pytest.mark.parametrize("stand_s", [0.0, 0.06, 0.3, 0.77])
def test_a_gait_started_from_a_stand_begins_at_phase_zero(stand_s: float) -> None:
    """Whatever the stand's clock shows when the command comes, the crawl starts at phase 0, so its first
    steps do not depend on when it was commanded."""
    stand = gait_named("stand")
    clock = GaitClock(0.0, stand, stand).step(stand_s)
    started = clock.switch_to(gait_named("walk"))
    assert started.phase_cycles == 0.0 and started.blend == 1.0
    assert started.source == started.target == gait_named("walk")
