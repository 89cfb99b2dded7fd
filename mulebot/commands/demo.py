"""``mulebot demo``: the main job on the embedded default, in four steps.

1. The kinematics against pybullet (``mulebot validate``'s check, on fewer random configurations).
2. Walks through the whole stack (router in this process; sim, IK, gait, FK, viz and recorder as
   supervised children), the crawl and the trot, each recorded to MCAP, each summarised from the
   message stream by the walk-analysis core.
3. One delivery through the stack (``mulebot deliver``: the mission service drives the arms and gait
   services; sim, IK, gait, arms, mission, FK, viz and recorder as children), recorded.
4. Where the recordings and the plots are, and what the recordings hold.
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


def _deliver(record: Path) -> dict[str, Any]:
    """Seed 0's delivery through a stack of its own, recorded to ``record``; its summary, told in a few lines."""
    from mulebot.apps.delivery import command as deliver_command

    parser = argparse.ArgumentParser()
    deliver_command.configure(parser)
    summary = deliver_command.deliver(parser.parse_args(["--seed", "0", "--record", str(record)]))
    for stage in summary["stages"]:
        note = f" [{stage['error']}] {stage.get('message', '')}" if stage.get("error") else ""
        _say(f"  {stage['stage']:<18} {stage['outcome']:<7} {stage['duration_s']:6.2f} s{note}")
    final = summary.get("parcel_final") or {}
    pacing = summary.get("pacing", {})
    _say(
        f"delivered: {summary['success']}; the parcel {final.get('error_m', float('nan')):.3f} m from its goal on "
        f"the doorstep, tilted {final.get('tilt_rad', float('nan')):.3f} rad; real-time factor "
        f"{pacing.get('real_time_factor')}; {pacing.get('wall_s')} s of wall time"
    )
    return summary


def _recordings(results: list[dict[str, Any]], delivery: dict[str, Any]) -> None:
    """Step 4: what each recording holds, and where the plots are."""
    _say("\n== 4/4 recordings ==")
    for result in results:
        info = describe(Path(result["recording"]))
        _say(
            f"{result['recording']}: {info.messages} messages on {len(info.channels)} channels, "
            f"{info.duration_s:.1f} s; plots in {Path(result['plots'][0]).parent}"
        )
    info = describe(Path(delivery["recording"]))
    _say(f"{delivery['recording']}: {info.messages} messages on {len(info.channels)} channels, {info.duration_s:.1f} s")
    _say(
        f"\nOpen a recording in Foxglove with the URDF from `mulebot urdf` (see the README), or run "
        f"`mulebot info {results[0]['recording']}`."
    )


def run(args: argparse.Namespace) -> int:
    """Run the four steps; exit 1 if a check fails, the robot fell or the delivery failed."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    out = args.out / f"demo-{stamp}"
    out.mkdir(parents=True, exist_ok=True)

    _say("== 1/4 kinematics: our FK/IK against pybullet on the same URDF ==")
    rows = collect_rows(200, seed=0)
    worst_fk, worst_ik = max(r.fk_error_m for r in rows), max(r.ik_error_m for r in rows)
    _say(
        f"{len(rows)} configurations (the report's joint angles and random ones): "
        f"FK error ≤ {worst_fk:.1e} m, IK round trip ≤ {worst_ik:.1e} m"
    )

    _say("\n== 2/4 walking through the whole stack (gait → IK → sim), recorded ==")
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

    _say("\n== 3/4 a delivery through the stack: pick up, carry on the platform, walk, set down on a doorstep ==")
    delivery = _deliver(out / "delivery.mcap")

    _recordings(results, delivery)
    ok = max(worst_fk, worst_ik) <= 1e-9 and not any(r["fell"] for r in results) and delivery["success"]
    if not ok:
        print("mulebot demo: a check failed (see above)", file=sys.stderr)
    return 0 if ok else 1
