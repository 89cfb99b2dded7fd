"""Plots of a walk (matplotlib, Agg, PNG) and ``mulebot plot FILE.mcap``: gait diagram, foot paths, CoM, speed.

* ``gait.png``: measured stance intervals per leg (debounced contacts) over a window of the walk;
* ``feet.png``: each foot's path in its hip frame (x forward, z up), measured (FK of the joints) and planned;
* ``com.png``: the CoM's ground track over the support polygons (three or more feet down), world frame;
* ``motion.png``: forward speed and roll / pitch / yaw over time.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from mulebot.robot.names import LEGS
from mulebot.services.analysis.geometry import feet_in_base
from mulebot.services.analysis.summary import WalkAnalyzer
from mulebot.services.gait.stability import convex_hull

WINDOW_S = 3.0
"""The gait diagram shows this much of the walk, ending at its last sample."""
POLYGONS_SHOWN = 12


def gait_diagram(analyzer: WalkAnalyzer, path: Path, window_s: float = WINDOW_S) -> None:
    """Stance bars per leg over the last ``window_s`` seconds."""
    end = analyzer.samples[-1].time_s if analyzer.samples else 0.0
    start = max(analyzer.start_s, end - window_s)
    fig, ax = plt.subplots(figsize=(9, 2.6))
    for row, leg in enumerate(LEGS):
        bars = [(a, b - a) for a, b in analyzer.footfalls.stances(leg) if b >= start]
        ax.broken_barh(bars, (row - 0.35, 0.7), color="0.2")
    ax.set_yticks(range(len(LEGS)), [f"{i + 1} {leg}" for i, leg in enumerate(LEGS)])
    ax.set_ylim(len(LEGS) - 0.5, -0.5)
    ax.set_xlim(start, end)
    ax.set_xlabel("sim time (s)")
    ax.set_title(f"{analyzer.gait}: measured stance (black)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def foot_paths(analyzer: WalkAnalyzer, path: Path, window_s: float = WINDOW_S) -> None:
    """Measured (solid) and planned (dashed) foot paths in each hip's frame, one panel per leg."""
    spec = analyzer.spec
    end = analyzer.samples[-1].time_s if analyzer.samples else 0.0
    start = max(analyzer.start_s, end - window_s)
    fig, axes = plt.subplots(1, 4, figsize=(12, 3.4), sharey=True)
    measured = [feet_in_base(msg.position_rad, spec) for t, msg in analyzer.feet_in_base if t >= start]
    for ax, leg in zip(axes, LEGS, strict=True):
        hx, _, hz = spec.hip_in_base_m(leg)
        ax.plot([f[leg][0] - hx for f in measured], [f[leg][2] - hz for f in measured], lw=1.2, label="measured")
        planned = [msg.feet_in_base_m[leg] for t, msg in analyzer.targets if t >= start and leg in msg.feet_in_base_m]
        ax.plot([p[0] - hx for p in planned], [p[2] - hz for p in planned], "--", lw=0.9, label="planned")
        ax.set_title(leg)
        ax.set_xlabel("x from hip (m)")
    axes[0].set_ylabel("z from hip (m)")
    axes[0].legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def com_track(analyzer: WalkAnalyzer, path: Path) -> None:
    """The CoM's ground track with a sample of support polygons, coloured by margin sign."""
    fig, ax = plt.subplots(figsize=(8, 4))
    stability = analyzer.stability
    step = max(1, len(stability) // POLYGONS_SHOWN)
    for s in stability[::step]:
        hull = convex_hull(s.support_xy_m)
        xs, ys = zip(*[*hull, hull[0]], strict=True)
        ax.plot(xs, ys, color="tab:green" if s.margin_m >= 0.0 else "tab:red", lw=0.8, alpha=0.7)
        ax.plot(*s.com_xy_m, "k.", ms=3)
    if stability:
        ax.plot([s.com_xy_m[0] for s in stability], [s.com_xy_m[1] for s in stability], "k-", lw=0.6, label="CoM")
        worst = min(stability, key=lambda s: s.margin_m)
        ax.set_title(f"CoM over support polygons; min margin {1000 * worst.margin_m:.1f} mm at {worst.time_s:.2f} s")
    else:
        ax.set_title("no instant with three or more feet down")
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def motion(analyzer: WalkAnalyzer, path: Path) -> None:
    """Forward speed (m/s) and roll, pitch, yaw (rad) over time."""
    samples = analyzer.samples
    t = [s.time_s for s in samples]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    top.plot(t, [s.forward_speed_m_s for s in samples], lw=0.6)
    top.set_ylabel("forward speed (m/s)")
    for i, name in enumerate(("roll", "pitch", "yaw")):
        bottom.plot(t, [s.rpy_rad[i] for s in samples], lw=0.8, label=name)
    bottom.set_ylabel("rad")
    bottom.set_xlabel("sim time (s)")
    bottom.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_plots(analyzer: WalkAnalyzer, directory: Path) -> list[Path]:
    """All four PNGs into ``directory`` (created); returns their paths."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = [directory / name for name in ("gait.png", "feet.png", "com.png", "motion.png")]
    for draw, target in zip((gait_diagram, foot_paths, com_track, motion), paths, strict=True):
        draw(analyzer, target)
    return paths


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot plot``."""
    parser.add_argument("recording", type=Path, help="an MCAP file written by mulebot record (or mulebot walk)")
    parser.add_argument("--out", type=Path, default=Path("plots"), help="directory for the PNGs (default: plots)")
    parser.add_argument("--start", type=float, default=1.0, metavar="S", help="sim time where analysis starts")


def run(args: argparse.Namespace) -> int:
    """Read the recording into the analysis core and write the PNGs; prints their paths."""
    from mulebot.services.recorder.reader import iter_messages

    analyzer = WalkAnalyzer(start_s=args.start)
    for message in iter_messages(args.recording):
        analyzer.feed(message.key, message.payload, message.publish_time_ns)
    for path in write_plots(analyzer, args.out):
        print(path)
    return 0
