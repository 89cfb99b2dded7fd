"""The README's walk plots: ``python docs/images/plots.py [--out docs/images]``.

A trot at 0.3 m/s and the crawl at 0.06 m/s, each on flat ground, on the gait chain in one process
(:func:`mulebot.apps.simloop.run_chain`: the sim, gait and IK nodes on the in-memory bus, lock-step, so the
picture is the same on any machine), analysed by the walk-analysis core and drawn by ``mulebot plot``'s code.
Each gait's gait diagram goes to ``OUT/<gait>-gait.png`` (the README shows them); ``--all`` also writes its
other three plots.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mulebot.apps.simloop import chain_stack, run_chain
from mulebot.services.analysis.plot import write_plots
from mulebot.services.analysis.summary import WalkAnalyzer
from mulebot.services.gait.com import stand_com_x_m
from mulebot.services.gait.planner import Command, PlannerConfig

WALKS = (("trot", "trot", 0.3, 8.0), ("crawl", "walk", 0.06, 14.0))
"""(file prefix, gait, speed m/s, sim seconds) of each walk."""


def draw(out: Path, everything: bool = False) -> list[Path]:
    """Walk each of :data:`WALKS` and write its gait diagram (``everything``: all its plots) into ``out``; the
    files written."""
    written = []
    for prefix, gait, speed_m_s, duration_s in WALKS:
        with chain_stack(config=PlannerConfig(com_x_m=stand_com_x_m())) as stack:
            command = Command(gait=gait, vx_m_s=speed_m_s)
            chain = run_chain(stack, lambda _t, c=command: c, duration_s)
            analyzer = WalkAnalyzer(start_s=1.0).feed_all(chain)
        for path in write_plots(analyzer, out / f".{prefix}"):
            if everything or path.name == "gait.png":
                target = out / f"{prefix}-{path.name}"
                path.replace(target)
                written.append(target)
            else:
                path.unlink()
        (out / f".{prefix}").rmdir()
    return written


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).parent, help="directory for the PNGs")
    parser.add_argument("--all", action="store_true", help="all four plots of each walk, not only the gait diagram")
    args = parser.parse_args()
    for written_path in draw(args.out, everything=args.all):
        print(written_path)
