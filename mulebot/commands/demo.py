"""``mulebot demo``: the main job on the embedded default, in three steps.

1. The kinematics against pybullet (``mulebot validate``'s check, on fewer random configurations).
2. Walks through the whole stack (router in this process; sim, IK, gait, FK, viz and recorder as
   supervised children), the crawl and the trot, each recorded to MCAP, each summarised from the
   message stream by the walk-analysis core.
3. Where the recordings and the plots are, and what the recordings hold.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from mulebot.apps import stack_walk
from mulebot.commands.validate import collect_rows
from mulebot.services.recorder.info import describe

DEMO_WALKS: tuple[tuple[str, float, float], ...] = (("walk", 0.06, 12.0), ("trot", 0.3, 12.0))
"""(gait, speed m/s, sim seconds) of each demo walk: the report's crawl, then the trot."""

COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("gait", "gait", "s"),
    ("distance_m", "distance m", ".2f"),
    ("mean_speed_m_s", "speed m/s", ".3f"),
    ("mean_speed_body_lengths_s", "body len/s", ".2f"),
    ("lateral_drift_m", "drift m", "+.3f"),
    ("heading_error_rad", "heading rad", "+.3f"),
    ("max_roll_rad", "max roll rad", ".3f"),
    ("max_pitch_rad", "max pitch rad", ".3f"),
    ("fell", "fell", "s"),
    ("min_stability_margin_m", "min margin m", "+.4f"),
    ("pacing.real_time_factor", "real-time factor", ".2f"),
    ("pacing.late_fraction", "late ticks", ".0%"),
)
"""(key in the walk's result, a dotted key inside ``pacing``; title; format) of each column of the table."""


def configure(parser: argparse.ArgumentParser) -> None:
    """Where to write, and how long each walk runs."""
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("recordings"),
        metavar="DIR",
        help="directory for the recordings and plots (default: recordings)",
    )
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S", help="sim seconds of each walk (default: 12)"
    )


def _say(text: str) -> None:
    print(text, flush=True)


def _cell(value: object, fmt: str) -> str:
    if value is None:
        return "-"
    return str(value) if fmt == "s" or isinstance(value, str) else format(value, fmt)


def _value(result: dict[str, Any], key: str) -> object:
    """``result[key]``, or for ``pacing.NAME`` the walk's pacing record (``late_fraction``: the share of the sim's
    ticks whose leg command came late). The margin of a gait it does not apply to is ``n/a``."""
    if key == "min_stability_margin_m" and result.get("stability_margin_applies") is False:
        return "n/a"
    if not key.startswith("pacing."):
        return result.get(key)
    pacing = result.get("pacing", {})
    name = key.removeprefix("pacing.")
    if name == "late_fraction":
        ticks = pacing.get("ticks") or 0
        return pacing.get("deadline_misses", 0) / ticks if ticks else None
    return pacing.get(name)


def _table(results: list[dict[str, Any]]) -> str:
    header = [title for _, title, _ in COLUMNS]
    rows = [[_cell(_value(r, key), fmt) for key, _, fmt in COLUMNS] for r in results]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in rows]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run the three steps; exit 1 if a check fails or the robot fell."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    out = args.out / f"demo-{stamp}"
    out.mkdir(parents=True, exist_ok=True)

    _say("== 1/3 kinematics: our FK/IK against pybullet on the same URDF ==")
    rows = collect_rows(200, seed=0)
    worst_fk, worst_ik = max(r.fk_error_m for r in rows), max(r.ik_error_m for r in rows)
    _say(
        f"{len(rows)} configurations (the report's joint angles and random ones): "
        f"FK error ≤ {worst_fk:.1e} m, IK round trip ≤ {worst_ik:.1e} m"
    )

    _say("\n== 2/3 walking through the whole stack (gait → IK → sim), recorded ==")
    walk_parser = argparse.ArgumentParser()
    stack_walk.configure(walk_parser)
    results = []
    for gait, speed, duration in DEMO_WALKS:
        seconds = duration if args.duration is None else args.duration
        _say(f"-- {gait} at {speed} m/s for {seconds:g} s of sim time (live status on stderr)")
        walk_args = walk_parser.parse_args(
            [
                "--gait",
                gait,
                "--speed",
                str(speed),
                "--duration",
                str(seconds),
                "--record",
                str(out / f"{gait}.mcap"),
                "--plots",
                str(out / f"{gait}-plots"),
            ]
        )
        result, _ = stack_walk.walk_once(walk_args)
        results.append(result)
    _say(_table(results))

    _say("\n== 3/3 recordings ==")
    for result in results:
        info = describe(Path(result["recording"]))
        _say(
            f"{result['recording']}: {info.messages} messages on {len(info.channels)} channels, "
            f"{info.duration_s:.1f} s; plots in {Path(result['plots'][0]).parent}"
        )
    _say(
        f"\nOpen a recording in Foxglove with the URDF from `mulebot urdf` (see the README), or run "
        f"`mulebot info {results[0]['recording']}`."
    )
    ok = max(worst_fk, worst_ik) <= 1e-9 and not any(r["fell"] for r in results)
    if not ok:
        print("mulebot demo: a check failed (see above)", file=sys.stderr)
    return 0 if ok else 1
