"""The walk-analysis core on synthetic streams: footfall offsets and duty, motion summary, falls, margins, JSON."""

from __future__ import annotations

import dataclasses
import json
import math
import random
from pathlib import Path

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from mulebot.cli import main
from mulebot.robot.names import LEGS, LegName
from mulebot.robot.pose import safe_stand_targets
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.base import Pose
from mulebot.schemas.commands import GaitCommand, GaitName, VelocityCommand
from mulebot.schemas.registry import CMD_GAIT, CMD_VELOCITY, STATE_BASE, STATE_CONTACTS, STATE_JOINTS, key_for
from mulebot.schemas.state import BaseState, FootContact, FootContacts, JointState, xyzw_from_rpy
from mulebot.services.analysis.footfalls import DEFAULT_HOLD_S, FootfallTracker, offset_error_cycles
from mulebot.services.analysis.report import REPORTS, SummaryFields
from mulebot.services.analysis.summary import WalkAnalyzer, WalkSummary, keeps_three_feet_down
from mulebot.services.gait.com import com_in_base_m
from mulebot.services.gait.gaits import GAITS, gait_named

ROBOT = "antest"
RATE_HZ = 250
NS = 1_000_000_000
MOVING: list[GaitName] = [g for g in GAITS if g != "stand"]


def _contacts(gait: GaitName, t: float, period_s: float, rng: random.Random, chatter: float) -> dict[LegName, bool]:
    pattern = gait_named(gait)
    down: dict[LegName, bool] = {}
    for leg in LEGS:
        phase = (t / period_s - pattern.offset(leg)) % 1.0
        down[leg] = phase < pattern.duty and rng.random() >= chatter  # a stiff leg's contact flag drops at times
    return down


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(MOVING), st.floats(0.3, 3.0), st.floats(0.0, 0.2), st.integers(0, 2**32 - 1))
def test_measured_offsets_and_duty_match_a_synthetic_gait(
    gait: GaitName, period_s: float, chatter: float, seed: int
) -> None:
    """Contacts generated from a gait's definition (with chatter) measure back its offsets and duty."""
    rng = random.Random(seed)
    tracker = FootfallTracker()
    pattern = gait_named(gait)
    assume((1.0 - pattern.duty) * period_s >= 2 * DEFAULT_HOLD_S)  # a swing must outlast the chatter filter
    for k in range(round(6 * period_s * RATE_HZ)):
        t = k / RATE_HZ
        tracker.feed(t, _contacts(gait, t, period_s, rng, chatter))
    measured = tracker.measure(since_s=period_s)
    assert measured.period_s == pytest.approx(period_s, abs=2.0 / RATE_HZ)
    # Chatter can delay a sensed touchdown, or advance a lift-off, by a few samples: allow four of them.
    samples_cycles = 4.0 / (RATE_HZ * period_s)
    for leg in LEGS:
        assert offset_error_cycles(measured.offsets_cycles[leg], pattern.offset(leg)) < max(0.02, samples_cycles)
        assert measured.duty[leg] == pytest.approx(pattern.duty, abs=max(0.05, samples_cycles))


def _base(t: float, x: float, y: float, roll: float = 0.0, yaw: float = 0.0) -> BaseState:
    return BaseState.build(
        stamp_ns=round(t * NS),
        pose=Pose(position_m=(x, y, DEFAULT_SPEC.stand_height_m), orientation_xyzw=xyzw_from_rpy(roll, 0.0, yaw)),
        linear_velocity_m_s=(0.2, 0.0, 0.0),
        angular_velocity_rad_s=(0.0, 0.0, 0.0),
        linear_acceleration_m_s2=(0.0, 0.0, 9.81),
    )


def _stand_contacts(t: float) -> FootContacts:
    feet = {leg: FootContact(in_contact=True, normal_force_n=5.0) for leg in LEGS}
    return FootContacts(stamp_ns=round(t * NS), feet=feet)


def _straight_walk(gait: GaitName) -> WalkSummary:
    """The summary of 11 s of a base moving at 0.2 m/s with 1 cm of drift per metre, on four feet, under ``gait``."""
    analyzer = WalkAnalyzer(start_s=1.0)
    joints = safe_stand_targets()
    analyzer.feed(key_for(CMD_GAIT, robot=ROBOT), GaitCommand(stamp_ns=0, gait=gait), 0)
    for k in range(11 * 100):
        t = k / 100
        base = _base(t, 0.2 * t, 0.002 * t, roll=0.05 * math.sin(t))
        analyzer.feed(key_for(STATE_BASE, robot=ROBOT), base, base.stamp_ns)
        analyzer.feed(key_for(STATE_CONTACTS, robot=ROBOT), _stand_contacts(t), base.stamp_ns)
        state = JointState(stamp_ns=base.stamp_ns, position_rad=joints)
        analyzer.feed(key_for(STATE_JOINTS, robot=ROBOT), state, base.stamp_ns)
    return analyzer.summary()


def test_straight_walk_summary_has_distance_drift_speed_and_margin() -> None:
    """A base moving at 0.2 m/s with 1 cm of drift per metre gives those numbers, and the stand's margin."""
    summary = _straight_walk("walk")
    joints = safe_stand_targets()
    assert summary.duration_s == pytest.approx(9.99)
    assert summary.distance_m == pytest.approx(0.2 * 9.99, rel=1e-6)
    assert summary.mean_speed_m_s == pytest.approx(0.2, rel=1e-6)
    assert summary.mean_speed_body_lengths_s == pytest.approx(0.2 / DEFAULT_SPEC.body.length_m, rel=1e-6)
    assert summary.lateral_drift_m == pytest.approx(0.002 * 9.99, rel=1e-6)
    assert summary.max_roll_rad == pytest.approx(0.05, abs=1e-3)
    assert not summary.fell
    assert summary.min_feet_down == 4
    com_x = com_in_base_m(joints)[0]
    hip_x, hip_y, _ = DEFAULT_SPEC.hip_in_base_m("left_front")
    assert summary.stability_margin_applies
    assert summary.min_stability_margin_m == pytest.approx(min(hip_x - com_x, hip_y), abs=1e-3)


def test_the_margin_is_not_applicable_to_gaits_that_stand_on_two_feet() -> None:
    """Only the crawl and the stand keep three feet down all cycle; the others' margin is None, marked so."""
    assert {name for name, gait in GAITS.items() if keeps_three_feet_down(gait)} == {"stand", "walk"}
    gaits: tuple[GaitName, ...] = ("trot", "canter", "gallop")
    for gait in gaits:
        summary = _straight_walk(gait)
        assert not summary.stability_margin_applies and summary.min_stability_margin_m is None
        assert summary.min_feet_down == 4  # the support measures are still given


def test_heading_error_follows_the_commanded_yaw_rate_and_a_roll_over_is_a_fall() -> None:
    """Turning at the commanded rate has no heading error; a 50° roll sets ``fell``."""
    analyzer = WalkAnalyzer(start_s=0.0)
    command = VelocityCommand(stamp_ns=0, vx_m_s=0.1, yaw_rate_rad_s=0.5)
    analyzer.feed(key_for(CMD_VELOCITY, robot=ROBOT), command, 0)
    for k in range(401):
        t = k / 100
        yaw = math.remainder(0.5 * t, math.tau)
        base = _base(t, 0.0, 0.0, yaw=yaw, roll=math.radians(50.0) if k == 400 else 0.0)
        analyzer.feed(key_for(STATE_BASE, robot=ROBOT), base, base.stamp_ns)
    summary = analyzer.summary()
    assert summary.heading_error_rad == pytest.approx(0.0, abs=1e-6)
    assert summary.mean_yaw_rate_rad_s == pytest.approx(0.5, rel=1e-6)
    assert summary.fell


def test_json_payloads_are_decoded_by_key_and_bad_ones_raise() -> None:
    """A JSON payload is validated against its key's model; a wrong one raises pydantic's error."""
    analyzer = WalkAnalyzer(start_s=0.0)
    base = _base(0.5, 1.0, 2.0)
    analyzer.feed(key_for(STATE_BASE, robot=ROBOT), base.model_dump_json().encode(), base.stamp_ns)
    assert analyzer.samples[0].position_m == (1.0, 2.0, DEFAULT_SPEC.stand_height_m)
    with pytest.raises(ValueError, match="validation error"):
        analyzer.feed(key_for(STATE_BASE, robot=ROBOT), '{"stamp_ns": 1}', 1)
    analyzer.feed("mulebot/antest/clock", b"not even json", 2)  # keys the analysis does not use are skipped
    assert len(analyzer.samples) == 1


def test_support_counts_every_sample_while_footfalls_filter_chatter() -> None:
    """A foot out of contact for one sample counts as not down then, but does not make a footfall."""
    analyzer = WalkAnalyzer(start_s=0.0)
    for k in range(100):
        t = k / RATE_HZ
        feet = {leg: FootContact(in_contact=not (leg == "left_front" and k == 50), normal_force_n=5.0) for leg in LEGS}
        analyzer.feed(
            key_for(STATE_CONTACTS, robot=ROBOT), FootContacts(stamp_ns=round(t * NS), feet=feet), round(t * NS)
        )
    summary = analyzer.summary()
    assert summary.min_feet_down == 3
    assert summary.under_three_feet_s == 0.0
    assert len(analyzer.footfalls.stances("left_front")) == 1  # one stance, no lift-off


def test_the_reports_document_every_summary_field() -> None:
    """The printed reports carry exactly the summary's fields, each field of every report has a description,
    and a real summary validates."""
    summary_fields = {f.name for f in dataclasses.fields(WalkSummary)}
    assert set(SummaryFields.model_fields) == summary_fields
    for report in REPORTS:
        schema = report.model_json_schema()
        models = [schema, *schema.get("$defs", {}).values()]
        undocumented = [
            f"{model.get('title')}.{name}"
            for model in models
            for name, prop in model.get("properties", {}).items()
            if "description" not in prop and "$ref" not in prop
        ]
        assert not undocumented, undocumented
    SummaryFields.model_validate(_straight_walk("trot").to_dict())


def test_mulebot_schemas_exports_the_reports(tmp_path: Path) -> None:
    """`mulebot schemas DIR` writes WalkReport.json and DriveReport.json beside the message schemas."""
    assert main(["schemas", str(tmp_path)]) == 0
    walk = json.loads((tmp_path / "WalkReport.json").read_text())
    assert "mean_speed_m_s" in walk["properties"] and "m/s" in walk["properties"]["mean_speed_m_s"]["description"]
    assert "stopped_by" in json.loads((tmp_path / "DriveReport.json").read_text())["properties"]
