"""Delivery trials: ``mulebot deliver`` over many seeds; grasp success, placement errors, stage times.

Each seed runs the whole mission in this process on a fresh sim world (the same code path as the command).
Reported per seed: every stage's outcome, the platform and doorstep placement errors (m) and tilts, sim and
wall time; then the totals: grasp success (both pick-ups lifted the parcel clear), placements within 3 cm
and upright, whole missions.

``python -m bench.bench_deliver [--seeds 10] [--first 0] [--gait walk|trot|none] [--grip friction|constraint]
[--out FILE] [--record FILE]`` (``--record``: one MCAP per seed, ``<stem>-seed<N>.mcap``)
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from collections.abc import Sequence
from typing import Any

from mulebot.apps.delivery.command import configure, deliver


def _stage(summary: dict[str, Any], name: str) -> dict[str, Any]:
    return next((s for s in summary["stages"] if s["stage"] == name), {"success": False})


def main(argv: Sequence[str]) -> int:
    """Run the trials and print a table and the totals."""
    parser = argparse.ArgumentParser(prog="python -m bench.bench_deliver", description=__doc__.split("\n")[0])
    configure(parser)
    parser.add_argument("--seeds", type=int, default=10, help="how many seeds (default 10)")
    parser.add_argument("--first", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--out", default=None, metavar="FILE", help="also write every summary as JSON here")
    args = parser.parse_args(argv)
    record = args.record
    rows: list[dict[str, Any]] = []
    print(
        f"{'seed':>4} {'pick':>5} {'plat':>5} {'walk':>7} {'take':>5} {'down':>5} {'plat_err':>9} {'door_err':>9} "
        f"{'sim_s':>7} {'wall_s':>7}  ok"
    )
    for seed in range(args.first, args.first + args.seeds):
        args.seed = seed
        if record is not None:  # one recording per seed: <stem>-seed<N>.mcap
            args.record = record.with_name(f"{record.stem}-seed{seed}{record.suffix or '.mcap'}")
        summary = deliver(args, status=lambda line: None)
        rows.append(summary)
        stages = {
            name: _stage(summary, name) for name in ("pick_up", "place_on_platform", "walk", "take_off", "set_down")
        }
        sim_s = sum(s["duration_s"] for s in summary["stages"])
        flag = {name: ("ok" if s["success"] else s.get("outcome", "-")) for name, s in stages.items()}
        plat = stages["place_on_platform"].get("error_m", float("nan"))
        door = stages["set_down"].get("error_m", float("nan"))
        print(
            f"{seed:>4} {flag['pick_up']:>5} {flag['place_on_platform']:>5} {flag['walk']:>7} "
            f"{flag['take_off']:>5} {flag['set_down']:>5} {plat:>9.4f} {door:>9.4f} {sim_s:>7.1f} "
            f"{summary['wall_s']:>7.1f}  {summary['success']}"
        )
    n = len(rows)
    grasps = sum(_stage(r, "pick_up")["success"] for r in rows) + sum(_stage(r, "take_off")["success"] for r in rows)
    plat_errors = [_stage(r, "place_on_platform")["error_m"] for r in rows if _stage(r, "place_on_platform")["success"]]
    door_errors = [_stage(r, "set_down")["error_m"] for r in rows if _stage(r, "set_down")["success"]]
    print(f"grip: {args.grip}; gait: {args.gait}; seeds {args.first}..{args.first + n - 1}")
    print(f"grasps that lifted the parcel clear: {grasps}/{2 * n} (attempted: pick-up and take-off per seed)")
    for label, errors in (("platform", plat_errors), ("doorstep", door_errors)):
        if errors:
            print(
                f"{label} placements within 3 cm and upright: {len(errors)}/{n}; "
                f"error median {statistics.median(errors):.4f} m, max {max(errors):.4f} m"
            )
        else:
            print(f"{label} placements within 3 cm and upright: 0/{n}")
    print(f"whole missions: {sum(r['success'] for r in rows)}/{n}")
    if args.out:
        with open(args.out, "w", encoding="utf-8") as out:
            json.dump(rows, out, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
