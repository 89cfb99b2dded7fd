"""Delivery trials: ``mulebot deliver`` over many seeds; grasp success, placement errors, stage times.

Each seed runs the whole mission as ``mulebot deliver`` does (the same code path as the command).
Reported per seed: every stage's outcome, the platform and doorstep placement errors (m) and tilts, sim and
wall time; then the totals: grasp success (both pick-ups lifted the parcel clear), placements within 3 cm
and upright, whole missions.

By default each mission runs in process, lock-step: the mission, sim, gait, IK and arms nodes on an in-memory
bus, a fresh stack per seed (the sim steps once the nodes have answered).
``--stack`` runs each through the stack instead: ``mulebot deliver`` starts the router and the services as
separate processes, and the mission service drives the arms and gait services over Zenoh in true real time
(each summary carries its real-time factor). Results: ``bench/results/deliver.json`` and
``deliver_stack.json`` (:mod:`bench.results`); a variant (``--gait trot``, ``--parcel-mass 1``, ...) belongs
in a file of its own (``--results bench/results/deliver_trot.json``).

``python -m bench deliver [--stack] [--seeds 10] [--first 0] [--gait walk|trot|none]
[--results FILE] [--record FILE]`` (``--record``: one MCAP per seed, ``<stem>-seed<N>.mcap``)
"""

from __future__ import annotations

import argparse
import statistics
import sys
from collections.abc import Sequence
from typing import Any

from bench.results import LOCKSTEP_IN_PROCESS, REALTIME, Run, add_results_flags
from mulebot.apps.delivery.command import configure, deliver


def _stage(summary: dict[str, Any], name: str) -> dict[str, Any]:
    return next((s for s in summary["stages"] if s["stage"] == name), {"success": False})


def _print_seed(seed: int, summary: dict[str, Any]) -> None:
    stages = {name: _stage(summary, name) for name in ("pick_up", "place_on_platform", "walk", "take_off", "set_down")}
    sim_s = sum(s["duration_s"] for s in summary["stages"])
    flag = {name: ("ok" if s["success"] else s.get("outcome", "-")) for name, s in stages.items()}
    plat = stages["place_on_platform"].get("error_m", float("nan"))
    door = stages["set_down"].get("error_m", float("nan"))
    print(
        f"{seed:>4} {flag['pick_up']:>5} {flag['place_on_platform']:>5} {flag['walk']:>7} "
        f"{flag['take_off']:>5} {flag['set_down']:>5} {plat:>9.4f} {door:>9.4f} {sim_s:>7.1f} "
        f"{summary['wall_s']:>7.1f}  {summary['success']}",
        flush=True,
    )


def trials(args: argparse.Namespace) -> list[dict[str, Any]]:
    """Every seed's mission summary, each printed as a row as it ends."""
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
        rows.append(deliver(args, status=lambda line: None))
        _print_seed(seed, rows[-1])
    return rows


def totals(args: argparse.Namespace, rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The totals over the seeds: grasps, placements within 3 cm and upright (median, max error), missions."""
    n = len(rows)
    plat_errors = [_stage(r, "place_on_platform")["error_m"] for r in rows if _stage(r, "place_on_platform")["success"]]
    door_errors = [_stage(r, "set_down")["error_m"] for r in rows if _stage(r, "set_down")["success"]]
    return {
        "seeds": list(range(args.first, args.first + n)),
        "gait": args.gait,
        "grasps_lifted": sum(_stage(r, "pick_up")["success"] + _stage(r, "take_off")["success"] for r in rows),
        "grasps_attempted": 2 * n,
        "platform_within_3cm_upright": len(plat_errors),
        "platform_error_median_m": statistics.median(plat_errors) if plat_errors else None,
        "platform_error_max_m": max(plat_errors) if plat_errors else None,
        "doorstep_within_3cm_upright": len(door_errors),
        "doorstep_error_median_m": statistics.median(door_errors) if door_errors else None,
        "doorstep_error_max_m": max(door_errors) if door_errors else None,
        "missions": sum(r["success"] for r in rows),
        "per_seed": rows,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Run the trials, print a table and the totals, and write the results file."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="python -m bench deliver", description=__doc__.split("\n")[0])
    configure(parser)
    parser.add_argument("--seeds", type=int, default=10, help="how many seeds (default 10)")
    parser.add_argument("--first", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--stack", action="store_true", help="each mission through the stack, in real time")
    stack = "--stack" in argv
    add_results_flags(parser, "deliver_stack" if stack else "deliver")
    args = parser.parse_args(argv)
    args.in_process = not args.stack
    run = Run("deliver", argv, args)
    f = totals(args, trials(args))
    n = len(f["seeds"])
    print(f"gait: {f['gait']}; seeds {args.first}..{args.first + n - 1}")
    print(
        f"grasps that lifted the parcel clear: {f['grasps_lifted']}/{2 * n} (attempted: pick-up and take-off per seed)"
    )
    for label in ("platform", "doorstep"):
        within, median, worst = (f[f"{label}_{k}"] for k in ("within_3cm_upright", "error_median_m", "error_max_m"))
        errors = "" if not within else f"; error median {median:.4f} m, max {worst:.4f} m"
        print(f"{label} placements within 3 cm and upright: {within}/{n}{errors}")
    print(f"whole missions: {f['missions']}/{n}")
    if args.stack:
        factors = [r["pacing"]["real_time_factor"] for r in f["per_seed"] if r["pacing"].get("real_time_factor")]
        f["real_time_factor_median"] = statistics.median(factors) if factors else None
        print(f"real-time factor, median over the missions: {f['real_time_factor_median']}")
        run.write(f, pacing=REALTIME)
    else:
        run.write(f, pacing=LOCKSTEP_IN_PROCESS)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
