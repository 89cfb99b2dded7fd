"""The heading hold of the gait's feedback: it follows a commanded turn, and a turn the robot cannot keep up
with neither winds the reference up nor turns the correction against the command."""

from __future__ import annotations

from mulebot.services.gait.feedback import (
    BaseEstimate,
    FeedbackGains,
    FeedbackInputs,
    FeedbackState,
    step_feedback,
    wrap_rad,
)

DT_S = 0.004
GAINS = FeedbackGains()


def _turn(commanded_rad_s: float, achieved_rad_s: float, seconds: float) -> tuple[list[float], list[float]]:
    """Heading errors (rad) and yaw corrections (rad/s) while the robot turns at ``achieved_rad_s``."""
    state, yaw = FeedbackState(), 0.0
    errors, corrections = [], []
    for _ in range(round(seconds / DT_S)):
        base = BaseEstimate(0.0, 0.0, yaw, 0.2)
        state, corr = step_feedback(state, base, FeedbackInputs(0.0, commanded_rad_s, 0.2, True), DT_S, GAINS)
        assert state.heading_ref_rad is not None
        errors.append(wrap_rad(state.heading_ref_rad - yaw))
        corrections.append(corr.yaw_rate_correction_rad_s)
        yaw = wrap_rad(yaw + achieved_rad_s * DT_S)
    return errors, corrections


def test_a_turn_the_robot_lags_keeps_the_error_bounded_and_the_correction_with_the_command() -> None:
    """Commanded 1.2 rad/s, turning at 0.55 for 20 s (the error would pass π after 5 s): the reference stays
    within heading_error_limit_rad ahead, so the correction stays positive, at kp times the limit (and the
    bounded integral)."""
    errors, corrections = _turn(1.2, 0.55, 20.0)
    assert max(abs(e) for e in errors) <= GAINS.heading_error_limit_rad + 1.2 * DT_S
    assert min(corrections[10:]) > 0.0
    held = GAINS.heading_kp_per_s * GAINS.heading_error_limit_rad  # plus what the integral took in at the start
    assert held <= corrections[-1] <= held + GAINS.heading_integral_limit_rad_s


def test_a_turn_the_robot_follows_is_not_clipped() -> None:
    """Turning as commanded (0.5 rad/s, through ±π several times) the error is one step's worth at most and
    the correction stays near zero: the bound does not touch a turn that is followed."""
    errors, corrections = _turn(0.5, 0.5, 20.0)
    assert max(abs(e) for e in errors) <= 0.5 * DT_S + 1e-9
    assert max(abs(c) for c in corrections) < 0.01


def test_a_straight_walk_integrates_a_heading_error_beyond_the_band() -> None:
    """Commanded straight but yawing at 0.3 rad/s (a bound's steady disturbance), the integral keeps growing
    past the band's 0.2 rad error up to its limit, so the correction saturates against the yaw."""
    errors, corrections = _turn(0.0, 0.3, 10.0)
    assert min(errors) <= -GAINS.heading_integral_band_rad
    wanted = GAINS.heading_kp_per_s * GAINS.heading_error_limit_rad + GAINS.heading_integral_limit_rad_s
    assert corrections[-1] <= -min(GAINS.yaw_correction_limit_rad_s, wanted) + 1e-6
