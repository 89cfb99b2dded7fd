"""The gait chain in one process on the real pybullet world: it walks, and the analysis and plots read it."""

from __future__ import annotations

from pathlib import Path

import pytest

from mulebot.apps.simloop import chain_stack, run_chain
from mulebot.schemas.commands import FootTargets
from mulebot.schemas.state import FootContacts
from mulebot.services.analysis.plot import write_plots
from mulebot.services.analysis.summary import WalkAnalyzer
from mulebot.services.gait.com import stand_com_x_m
from mulebot.services.gait.gaits import gait_named
from mulebot.services.gait.planner import Command, PlannerConfig

pytestmark = pytest.mark.sim
CONFIG = PlannerConfig(com_x_m=stand_com_x_m())


def test_trot_moves_forward_and_the_analysis_sees_its_footfalls(tmp_path: Path) -> None:
    """Three sim seconds of trot go forward without a fall; the contacts give diagonal pairs; four PNGs are drawn."""
    with chain_stack(config=CONFIG) as stack:
        chain = run_chain(stack, lambda _t: Command(gait="trot", vx_m_s=0.25), 3.0)
        analyzer = WalkAnalyzer(start_s=1.0).feed_all(chain)
    summary = analyzer.summary()
    assert summary.distance_m > 0.1
    assert not summary.fell
    assert summary.gait == "trot"
    assert min(summary.touchdowns.values()) >= 3
    paths = write_plots(analyzer, tmp_path)
    assert [p.name for p in paths] == ["gait.png", "feet.png", "com.png", "motion.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)


def test_crawl_plan_never_lifts_two_feet() -> None:
    """In the crawl on the real world, every foot-target message has at most one swinging leg."""
    with chain_stack(config=CONFIG) as stack:
        chain = run_chain(stack, lambda _t: Command(gait="walk", vx_m_s=0.06), 4.0)
        targets = [m for _k, m, _t in chain if isinstance(m, FootTargets)]
    assert targets
    assert all(sum((t.swing or {}).values()) <= 1 for t in targets)
    assert any(any((t.swing or {}).values()) for t in targets)


def test_a_foot_sunk_into_the_ground_reads_in_contact_through_a_crawl() -> None:
    """Every 250 Hz sample of a crawl's first steps: a foot 0.1 mm or more into the ground reads in contact."""
    crawl, stand = Command(gait="walk", vx_m_s=0.06), Command(gait="stand")
    sunk = missed = 0
    with chain_stack(config=CONFIG) as stack:
        world = stack.world
        p, client, body, ground = world.pybullet, world.client, world.robot.body_id, min(world.terrain_bodies)
        # a 60 ms late start, as through the stack: at Bullet's default breaking threshold 9 samples here missed
        chain = run_chain(stack, lambda t: crawl if t >= 0.06 else stand, 8.0)
        for _key, message, stamp_ns in chain:
            if not isinstance(message, FootContacts) or stamp_ns < 2_000_000_000:
                continue
            for link, leg in world.robot.foot_links.items():
                closest = p.getClosestPoints(body, ground, 0.005, linkIndexA=link, physicsClientId=client)
                if min((point[8] for point in closest), default=1.0) <= -1e-4:
                    sunk += 1
                    missed += not message.feet[leg].in_contact
    assert sunk > 4000  # six seconds of feet mostly down
    assert missed == 0


@pytest.mark.parametrize("start_s", [0.06, 0.3])
def test_the_crawls_first_cycle_keeps_three_feet_and_the_margin(start_s: float) -> None:
    """The first cycle after a stand (where the margin used to fall, depending on when the command came):
    three feet in contact at every sample and a static margin of at least 10 mm, from the contacts and FK."""
    crawl, stand = Command(gait="walk", vx_m_s=0.06), Command(gait="stand")
    with chain_stack(config=CONFIG) as stack:
        chain = run_chain(stack, lambda t: crawl if t >= start_s else stand, start_s + 7.0)
        summary = WalkAnalyzer(start_s=start_s + 1.0).feed_all(chain).summary()
    assert not summary.fell and summary.min_feet_down == 3
    assert summary.min_stability_margin_m is not None and summary.min_stability_margin_m >= 0.010
    assert sum(summary.touchdowns.values()) >= 4  # every foot stepped once at least


@pytest.mark.parametrize("gait", ["bound", "gallop"])
def test_the_dynamic_gaits_step_their_planned_cycle(gait: str) -> None:
    """Bound and gallop: 8 sim seconds at 0.3 m/s give one footfall a foot per planned cycle, offsets within 0.1."""
    planned = gait_named(gait)
    with chain_stack(config=CONFIG) as stack:
        chain = run_chain(stack, lambda _t: Command(gait=gait, vx_m_s=0.3), 9.0)  # type: ignore[arg-type]
        summary = WalkAnalyzer(start_s=1.0).feed_all(chain).summary()
    assert not summary.fell
    assert summary.distance_m > 0.3
    assert summary.period_s is not None and abs(summary.period_s - planned.period_s) <= 0.1 * planned.period_s
    assert max(summary.offset_errors_cycles.values()) <= 0.1
