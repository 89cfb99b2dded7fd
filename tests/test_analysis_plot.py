"""A walk recorded to MCAP and read back gives the same summary as live, and ``mulebot plot`` draws it."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from mulebot.apps.simloop import chain_stack, run_chain
from mulebot.services.analysis.plot import configure, headline, planned_stances, run
from mulebot.services.analysis.summary import WalkAnalyzer
from mulebot.services.gait.com import stand_com_x_m
from mulebot.services.gait.gaits import GAITS
from mulebot.services.gait.planner import Command, PlannerConfig
from mulebot.services.recorder.provenance import provenance
from mulebot.services.recorder.reader import iter_messages
from mulebot.services.recorder.writer import RecordingWriter

pytestmark = pytest.mark.sim


def test_recorded_walk_reads_back_to_the_live_summary_and_plots(tmp_path: Path) -> None:
    """Summary from the MCAP equals the live one; ``mulebot plot`` writes the four PNGs and prints their paths."""
    path = tmp_path / "walk.mcap"
    live = WalkAnalyzer(start_s=0.5)
    writer = RecordingWriter(path, provenance(["test"], "mule1"), 0)
    try:
        with chain_stack(config=PlannerConfig(com_x_m=stand_com_x_m())) as stack:
            for key, message, stamp in run_chain(stack, lambda _t: Command(gait="trot", vx_m_s=0.2), 2.0):
                live.feed(key, message, stamp)
                writer.write(key, message.model_dump_json().encode(), stamp, stamp)
    finally:
        writer.close()
    replayed = WalkAnalyzer(start_s=0.5)
    for recorded in iter_messages(path):
        replayed.feed(recorded.key, recorded.payload, recorded.publish_time_ns)
    assert replayed.summary() == live.summary()
    assert live.summary().distance_m > 0.05
    parser = argparse.ArgumentParser()
    configure(parser)
    out = tmp_path / "plots"
    assert run(parser.parse_args([str(path), "--out", str(out), "--start", "0.5"])) == 0
    assert sorted(p.name for p in out.iterdir()) == ["com.png", "feet.png", "gait.png", "motion.png"]


def test_planned_stances_follow_the_gait_pattern() -> None:
    """The planned bars are the gait's: the trot's diagonal pairs land together half a cycle apart, each stance
    lasts duty x period, and the left front lands where it is lined up; the stand has none."""
    trot = GAITS["trot"]
    planned = planned_stances("trot", first_footfall_s=5.0, start_s=5.0, end_s=7.0)
    assert planned["left_front"] == planned["right_rear"] and planned["right_front"] == planned["left_rear"]
    assert any(t == pytest.approx(5.0) for t, _ in planned["left_front"])
    assert any(t == pytest.approx(5.0 + 0.5 * trot.period_s) for t, _ in planned["right_front"])
    assert all(length == pytest.approx(trot.duty * trot.period_s) for t, length in planned["left_front"])
    assert all(t < 7.0 and t + length > 5.0 for bars in planned.values() for t, length in bars)
    assert all(bars == [] for bars in planned_stances("stand", 5.0, 5.0, 7.0).values())


def test_titles_name_the_gait_and_the_commanded_and_measured_speed() -> None:
    """Every plot's headline names the gait, the commanded speed and the measured one."""
    analyzer = WalkAnalyzer(start_s=0.5)
    with chain_stack(config=PlannerConfig(com_x_m=stand_com_x_m())) as stack:
        analyzer.feed_all(run_chain(stack, lambda _t: Command(gait="trot", vx_m_s=0.2), 1.5))
    text = headline(analyzer)
    assert text.startswith("trot: commanded 0.20 m/s, measured ")
    assert f"{analyzer.summary().mean_speed_m_s:.3f} m/s" in text
