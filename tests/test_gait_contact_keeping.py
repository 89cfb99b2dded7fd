"""Contact keeping of the leg machine: a stance foot that lost contact mid-stance follows the ground, bounded."""

from __future__ import annotations

import itertools

import pytest

from mulebot.errors import ConfigError
from mulebot.services.gait.gaits import GAITS, Gait
from mulebot.services.gait.legs import LegInputs, LegParams, LegState, step_leg

DT_S = 0.004
PARAMS = LegParams()


def _inputs(contact: bool | None, keep_m: float = 0.01) -> LegInputs:
    """Mid-stance (phase 0.3 of a duty-0.7 gait), standing still."""
    return LegInputs(0.3, 0.7, 0.3, 0.02, 0.0, 0.0, contact, True, keep_m=keep_m)


def _run(ls: LegState, contacts: list[bool | None], keep_m: float = 0.01) -> tuple[LegState, list[float]]:
    heights = []
    for contact in contacts:
        ls = step_leg(ls, _inputs(contact, keep_m), DT_S, PARAMS)
        heights.append(ls.foot_xz_m[1])
    return ls, heights


def test_a_foot_off_the_ground_mid_stance_extends_at_a_bounded_rate_to_the_limit() -> None:
    """Past keep_after_s without contact the leg extends at keep_rate_m_s, and never beyond the gait's keep_m."""
    ls, z = _run(LegState(), [False] * 100)
    assert not ls.swinging
    start = round(PARAMS.keep_after_s / DT_S)  # the first step that counts as off the ground
    assert all(h == 0.0 for h in z[: start - 1])
    steps = [a - b for a, b in itertools.pairwise(z)]
    assert max(steps) == pytest.approx(PARAMS.keep_rate_m_s * DT_S)
    assert min(z) == pytest.approx(-0.01) and ls.keep_m == pytest.approx(0.01)


def test_contact_chatter_does_not_extend_the_leg() -> None:
    """Gaps shorter than keep_after_s (the flag of a standing stiff leg drops for a sample or two) change nothing."""
    _, z = _run(LegState(), [True, False, False, True] * 25)
    assert all(h == 0.0 for h in z)


def test_the_extension_relaxes_back_once_the_foot_touches() -> None:
    """With contact again the extension decays towards zero (time constant keep_relax_s), monotonically."""
    ls, _ = _run(LegState(), [False] * 30)
    extended = ls.keep_m
    ls, z = _run(ls, [True] * round(3 * PARAMS.keep_relax_s / DT_S))
    assert all(b >= a for a, b in itertools.pairwise(z))
    assert 0.0 <= ls.keep_m < 0.06 * extended


def test_no_keeping_without_a_limit_or_without_contact_sensing() -> None:
    """keep_m = 0 (the crawl, the trot, the pace) and a missing contact stream leave the stance height alone."""
    _, z_off = _run(LegState(), [False] * 50, keep_m=0.0)
    _, z_none = _run(LegState(), [None] * 50)
    assert all(h == 0.0 for h in z_off + z_none)
    assert GAITS["walk"].keep_m == GAITS["trot"].keep_m == 0.0


def test_negative_or_nan_keeping_is_a_config_error() -> None:
    """A gait with a negative or NaN keep_m is rejected with a ConfigError."""
    with pytest.raises(ConfigError, match="keeping"):
        Gait("bound", (0.0, 0.0, 0.5, 0.5), 0.6, 0.2, 0.02, keep_m=-0.001)
    with pytest.raises(ConfigError, match="finite"):
        Gait("bound", (0.0, 0.0, 0.5, 0.5), 0.6, 0.2, 0.02, keep_m=float("nan"))
