"""Plots of a walk (matplotlib, Agg, PNG) and ``mulebot plot FILE.mcap``: gait diagram, foot paths, CoM, speed.

* ``gait.png``: measured stance intervals per leg (debounced contacts) over a window of the walk, each above
  the gait's planned pattern (its offsets, duty and period), lined up on the left front's first measured
  footfall of the window: the planned bars show where each foot would land if the walk kept the plan's timing;
* ``feet.png``: each foot's path in its hip frame (x forward, z up), measured (FK of the joints) and planned;
* ``com.png``: the CoM's ground track over the support polygons (three or more feet down), world frame;
* ``motion.png``: forward speed (measured and commanded) and roll / pitch / yaw in degrees over time.

Every figure's title names the gait and the commanded and measured speed (:func:`headline`), and every
colour has its legend entry.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from mulebot.robot.names import LEGS
from mulebot.services.analysis.geometry import feet_in_base
from mulebot.services.analysis.summary import WalkAnalyzer
from mulebot.services.gait.gaits import GAITS
from mulebot.services.gait.stability import convex_hull

WINDOW_S = 3.0
"""The gait diagram shows this much of the walk, ending at its last sample."""
POLYGONS_SHOWN = 12


MEASURED = "0.15"
PLANNED = "tab:blue"


def headline(analyzer: WalkAnalyzer) -> str:
    """The gait, its commanded and measured speed (and turn rate, when one was commanded)."""
    summary = analyzer.summary()
    text = (
        f"{analyzer.gait}: commanded {analyzer.commanded_speed_m_s:.2f} m/s, measured {summary.mean_speed_m_s:.3f} m/s"
    )
    if analyzer.commanded_yaw_rate_rad_s:
        text += f", turn {analyzer.commanded_yaw_rate_rad_s:+.2f} rad/s commanded, {summary.mean_yaw_rate_rad_s:+.2f}"
    return text + (", fell" if summary.fell else "")


def _window(analyzer: WalkAnalyzer, window_s: float) -> tuple[float, float]:
    end = analyzer.samples[-1].time_s if analyzer.samples else 0.0
    return max(analyzer.start_s, end - window_s), end


def planned_stances(
    gait_name: str, first_footfall_s: float, start_s: float, end_s: float
) -> dict[str, list[tuple[float, float]]]:
    """The planned stance intervals ``(start s, length s)`` of each leg between ``start_s`` and ``end_s``: the
    pattern of ``gait_name``, with the left front landing at ``first_footfall_s`` (empty for the stand)."""
    gait = GAITS.get(gait_name)  # type: ignore[call-overload]
    if gait is None or gait.name == "stand":
        return {leg: [] for leg in LEGS}
    period = gait.period_s
    first_cycle = math.floor((start_s - first_footfall_s) / period) - 1
    cycles = range(first_cycle, first_cycle + math.ceil((end_s - start_s) / period) + 3)
    out: dict[str, list[tuple[float, float]]] = {}
    for leg in LEGS:
        landings = (first_footfall_s + (k + gait.offset(leg)) * period for k in cycles)
        out[leg] = [(t, gait.duty * period) for t in landings if t < end_s and t + gait.duty * period > start_s]
    return out


def gait_diagram(analyzer: WalkAnalyzer, path: Path, window_s: float = WINDOW_S) -> None:
    """Measured stance bars per leg over the last ``window_s`` seconds, each above the planned pattern."""
    start, end = _window(analyzer, window_s)
    fig, ax = plt.subplots(figsize=(9, 3.2))
    measured = {leg: [(a, b - a) for a, b in analyzer.footfalls.stances(leg) if b >= start] for leg in LEGS}
    landings = [a for a, _ in measured["left_front"] if a >= start]
    planned = planned_stances(analyzer.gait, landings[0], start, end) if landings else {leg: [] for leg in LEGS}
    for row, leg in enumerate(LEGS):
        ax.broken_barh(measured[leg], (row - 0.4, 0.45), color=MEASURED, label="measured stance" if row == 0 else None)
        ax.broken_barh(planned[leg], (row + 0.1, 0.3), color=PLANNED, alpha=0.55,
                       label="planned stance" if row == 0 else None)  # fmt: skip
    ax.set_yticks(range(len(LEGS)), [f"{i + 1} {leg}" for i, leg in enumerate(LEGS)])
    ax.set_ylim(len(LEGS) - 0.5, -0.5)
    ax.set_xlim(start, end)
    ax.set_xlabel("sim time (s)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.28), ncol=2, fontsize=8, frameon=False)
    aligned = "planned lined up on left_front's first footfall shown" if landings else "no footfall to line up on"
    ax.set_title(f"{headline(analyzer)}\nfootfalls: stance per foot, measured above planned ({aligned})", fontsize=9)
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
    fig.suptitle(f"{headline(analyzer)}; foot paths in each hip's frame, the last {window_s:g} s", fontsize=9)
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
    ax.plot([], [], color="tab:green", lw=0.8, label="support polygon, CoM inside")
    ax.plot([], [], color="tab:red", lw=0.8, label="support polygon, CoM outside")
    summary = analyzer.summary()
    if stability:
        ax.plot([s.com_xy_m[0] for s in stability], [s.com_xy_m[1] for s in stability], "k-", lw=0.6,
                label="CoM ground projection")  # fmt: skip
        worst = min(stability, key=lambda s: s.margin_m)
        if summary.stability_margin_applies:
            detail = f"min static margin {1000 * worst.margin_m:.1f} mm at {worst.time_s:.2f} s"
        else:
            detail = f"static margin not applicable: {analyzer.gait} stands on two feet or fewer part of each cycle"
    else:
        detail = "no instant with three or more feet down"
    ax.set_title(f"{headline(analyzer)}\nCoM over the support polygons; {detail}", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def motion(analyzer: WalkAnalyzer, path: Path) -> None:
    """Forward speed (m/s, measured and commanded) and roll, pitch, yaw (degrees) over time."""
    samples = analyzer.samples
    t = [s.time_s for s in samples]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    top.plot(t, [s.forward_speed_m_s for s in samples], lw=0.6, color="tab:blue", label="measured")
    top.axhline(analyzer.commanded_speed_m_s, color="tab:orange", lw=1.0, ls="--", label="commanded")
    top.set_ylabel("forward speed (m/s)")
    top.legend(fontsize=8, loc="lower right")
    for i, (name, colour) in enumerate((("roll", "tab:green"), ("pitch", "tab:red"), ("yaw", "tab:purple"))):
        bottom.plot(t, [math.degrees(s.rpy_rad[i]) for s in samples], lw=0.8, color=colour, label=name)
    bottom.set_ylabel("attitude (deg)")
    bottom.set_xlabel("sim time (s)")
    bottom.legend(fontsize=8)
    fig.suptitle(headline(analyzer), fontsize=9)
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
