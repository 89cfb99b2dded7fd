"""Walk acceptance: every gait target of the brief, measured in the sim, as a table and a results file.

Each scenario runs the in-process chain (:func:`mulebot.apps.simloop.run_chain`: the sim, gait and IK nodes'
own code on an in-memory bus, at the services' 250 Hz control rate, lock-step: the sim steps once the
controller has answered), feeds the messages into :mod:`mulebot.services.analysis.summary`, and checks the targets:

* trot, flat: ≥ 0.254 m/s for 60 s, no fall, lateral drift < 5 % of the distance, roll and pitch < 10°;
  the same at the aim of 1.5 body lengths per second (≥ 0.381 m/s, commanded 0.45 m/s);
* walk (the crawl), flat: never fewer than three feet down, margin ≥ 10 mm, ≥ 0.0508 m/s;
* pace, bound, canter, gallop: 30 s forward without a fall, measured offsets within 0.1 cycle, and the
  measured cycle within 10 % of the gait's period (offsets measured against a reference foot that touches
  down more often, or less, than once a planned cycle do not describe the planned pattern);
* turning: trot at a yaw rate ≥ 0.5 rad/s;
* trot up a 10° slope (to its top), up 2 cm steps (past the last riser), across ±1 cm rough ground (3 m),
  without a fall.

The feet are the spec's compliant pads (``LegSpec.foot_contact_stiffness_n_m``, ``..._damping_n_s_m``);
docs/walking.md says why. ``--stack`` runs each scenario through ``mulebot walk`` (Zenoh, the sim in true real
time, each late leg command a deadline miss; with ``--sync-wait-ms`` the sim waits for its controller instead,
which is lock-step whenever the services lag a tick) instead, ``--repeats`` times, since its timing varies
from run to run.

The in-process chain is deterministic, so one run says nothing of how a result depends on small changes.
``--starts 0,0.06,0.3`` runs each scenario once per start: the robot stands for that many sim seconds before
the gait command, and the measurement starts that much later (through the stack the command comes a little
after the sim starts, and a start time can decide between a pass and a fail).

Results: ``bench/results/walk.json``, or ``walk_stack.json`` with ``--stack`` (:mod:`bench.results`).

``python -m bench walk [--only NAME,...] [--starts S,...] [--stack [--repeats N] [--sync-wait-ms MS]]
[--results FILE]``
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from bench.results import LOCKSTEP_IN_PROCESS, REALTIME, REALTIME_COMMAND_SYNC, Pacing, Run, add_results_flags
from mulebot.apps.simloop import chain_stack, run_chain
from mulebot.schemas.commands import GaitName
from mulebot.services.analysis.summary import WalkAnalyzer
from mulebot.services.gait.com import stand_com_x_m
from mulebot.services.gait.gaits import GAITS
from mulebot.services.gait.planner import Command, PlannerConfig

Check = Callable[[dict[str, Any]], list[str]]
TEN_DEG = math.radians(10.0)
PERIOD_TOLERANCE = 0.1
OFFSETS_BAR = "no fall, forward, offsets within 0.1 cycle, cycle within 10 % of the gait's"


@dataclass(frozen=True)
class Scenario:
    """One acceptance run: gait, speed (m/s), yaw rate (rad/s), sim seconds, terrain, its checks and their bar."""

    name: str
    gait: GaitName
    speed_m_s: float
    yaw_rate_rad_s: float
    duration_s: float
    terrain: str
    check: Check
    bar: str
    """The check in words, for the results file and the docs."""


def _num(value: float | None, fmt: str) -> str:
    """``value`` in ``fmt``, or "none" when the analysis could not measure it."""
    return "none" if value is None else format(value, fmt)


def _no_fall(s: dict[str, Any]) -> list[str]:
    return [f"fell at {s['fall_time_s']:.1f} s"] if s["fell"] else []


def _trot(min_speed_m_s: float) -> Check:
    """No fall, at least ``min_speed_m_s``, drift under 5 % of the distance, roll and pitch under 10°."""

    def check(s: dict[str, Any]) -> list[str]:
        fails = _no_fall(s)
        if s["mean_speed_m_s"] < min_speed_m_s:
            fails.append(f"speed {s['mean_speed_m_s']:.3f} < {min_speed_m_s} m/s")
        if s["lateral_drift_fraction"] is None or s["lateral_drift_fraction"] >= 0.05:
            fails.append(f"drift fraction {_num(s['lateral_drift_fraction'], '.3f')} >= 0.05")
        if max(s["max_roll_rad"], s["max_pitch_rad"]) >= TEN_DEG:
            fails.append(f"roll/pitch {math.degrees(max(s['max_roll_rad'], s['max_pitch_rad'])):.1f} >= 10 deg")
        return fails

    return check


def _crawl(s: dict[str, Any]) -> list[str]:
    fails = _no_fall(s)
    if s["min_feet_down"] is None or s["min_feet_down"] < 3:
        fails.append(f"min feet down {s['min_feet_down']} < 3")
    if s["min_stability_margin_m"] is None or s["min_stability_margin_m"] < 0.010:
        fails.append(f"margin {_num(s['min_stability_margin_m'], '.4f')} < 0.010 m")
    if s["mean_speed_m_s"] < 0.0508:
        fails.append(f"speed {s['mean_speed_m_s']:.4f} < 0.0508 m/s")
    return fails


def _offsets(s: dict[str, Any]) -> list[str]:
    fails = _no_fall(s) + ([] if s["distance_m"] > 0.0 else [f"distance {s['distance_m']:.3f} m is not forward"])
    errors = s["offset_errors_cycles"]
    worst = max(errors.values()) if errors else None
    if worst is None or worst > 0.1:
        fails.append("no offsets measured" if worst is None else f"worst offset error {worst:.3f} > 0.1 cycle")
    planned_s, measured_s = GAITS[s["gait"]].period_s, s["period_s"]
    if measured_s is None:
        fails.append("no cycle measured")
    elif abs(measured_s - planned_s) > PERIOD_TOLERANCE * planned_s:
        tolerance = f"{PERIOD_TOLERANCE * 100:g} %"
        fails.append(f"measured cycle {measured_s:.3f} s is not within {tolerance} of the gait's {planned_s} s")
    return fails


def _turn(s: dict[str, Any]) -> list[str]:
    rate = s["mean_yaw_rate_rad_s"]
    return _no_fall(s) + ([] if rate >= 0.5 else [f"yaw rate {rate:.3f} < 0.5 rad/s"])


def _past(distance_m: float) -> Check:
    """No fall and at least ``distance_m`` forward: past the terrain feature (mulebot.terrain: it starts at 0.4 m)."""

    def check(s: dict[str, Any]) -> list[str]:
        short = [] if s["distance_m"] >= distance_m else [f"distance {s['distance_m']:.2f} < {distance_m} m"]
        return _no_fall(s) + short

    return check


SCENARIOS = (
    Scenario("trot_flat", "trot", 0.3, 0.0, 60.0, "flat", _trot(0.254), "≥ 0.254 m/s, drift < 5 %, roll/pitch < 10°"),
    Scenario("trot_fast", "trot", 0.45, 0.0, 60.0, "flat", _trot(0.381), "≥ 0.381 m/s, drift < 5 %, roll/pitch < 10°"),
    Scenario("crawl_flat", "walk", 0.06, 0.0, 60.0, "flat", _crawl, "≥ 3 feet down, margin ≥ 10 mm, ≥ 0.0508 m/s"),
    Scenario("pace", "pace", 0.3, 0.0, 30.0, "flat", _offsets, OFFSETS_BAR),
    Scenario("bound", "bound", 0.3, 0.0, 30.0, "flat", _offsets, OFFSETS_BAR),
    Scenario("canter", "canter", 0.3, 0.0, 30.0, "flat", _offsets, OFFSETS_BAR),
    Scenario("gallop", "gallop", 0.3, 0.0, 30.0, "flat", _offsets, OFFSETS_BAR),
    Scenario("trot_turn", "trot", 0.2, 1.2, 20.0, "flat", _turn, "no fall, yaw rate ≥ 0.5 rad/s"),
    # the ramp's top is at x = 4.34 m and its landing ends at 7.34 m (a drop): stop before the edge
    Scenario("trot_slope10", "trot", 0.3, 0.0, 16.0, "slope:10", _past(4.0), "no fall, ≥ 4.0 m (the ramp's top)"),
    # five 2 cm risers at x = 0.4, 0.6, ..., 1.2 m, the top (10 cm up) a landing to x = 4.2 m that ends in a
    # 10 cm drop: past the last riser with every foot (1.5 m), and stop before the front feet reach the edge
    Scenario("trot_steps2cm", "trot", 0.3, 0.0, 10.0, "steps:0.02", _past(1.5), "no fall, ≥ 1.5 m (past the risers)"),
    Scenario("trot_rough1cm", "trot", 0.3, 0.0, 15.0, "rough:0.01", _past(3.0), "no fall, ≥ 3.0 m"),
)


def run_in_process(sc: Scenario, seed: int, start_s: float = 0.0) -> dict[str, Any]:
    """The scenario on the chain in this process, its gait commanded after ``start_s`` of standing."""
    command = Command(gait=sc.gait, vx_m_s=sc.speed_m_s, yaw_rate_rad_s=sc.yaw_rate_rad_s)
    stand = Command()
    with chain_stack(sc.terrain, seed, PlannerConfig(com_x_m=stand_com_x_m())) as stack:
        chain = run_chain(stack, lambda t: command if t >= start_s else stand, start_s + sc.duration_s + 1.0)
        return WalkAnalyzer(start_s=start_s + 1.0).feed_all(chain).summary().to_dict()


def run_on_stack(sc: Scenario, seed: int, sync_wait_ms: float = 0.0) -> dict[str, Any]:
    """The scenario through ``mulebot walk --json`` (Zenoh, real time unless ``sync_wait_ms`` > 0)."""
    command = [
        sys.executable, "-m", "mulebot.cli", "walk", "--json", "--gait", sc.gait, "--speed", str(sc.speed_m_s),
        "--yaw-rate", str(sc.yaw_rate_rad_s), "--duration", str(sc.duration_s + 1.0), "--terrain", sc.terrain,
        "--seed", str(seed), "--sync-wait-ms", str(sync_wait_ms),
    ]  # fmt: skip
    done = subprocess.run(command, capture_output=True, check=True, timeout=20 * sc.duration_s + 120)
    result: dict[str, Any] = json.loads(done.stdout)
    return result


def _row(name: str, s: dict[str, Any], fails: list[str], wall_s: float) -> str:
    worst = max(s["offset_errors_cycles"].values()) if s["offset_errors_cycles"] else float("nan")
    margin = s["min_stability_margin_m"]
    period = "-" if s["period_s"] is None else f"{s['period_s']:.3f}"
    return (
        f"{name:14s} {'PASS' if not fails else 'FAIL'} v={s['mean_speed_m_s']:+.3f} m/s "
        f"d={s['distance_m']:+.2f} m drift={s['lateral_drift_m']:+.3f} m wz={s['mean_yaw_rate_rad_s']:+.2f} "
        f"roll={math.degrees(s['max_roll_rad']):4.1f} pitch={math.degrees(s['max_pitch_rad']):4.1f} deg "
        f"fell={s['fell']!s:5} feet>={s['min_feet_down']} margin={'-' if margin is None else f'{1000 * margin:.1f}'}"
        f" mm offerr={worst:.3f} T={period} s [{wall_s:.0f} s] {'; '.join(fails)}"
    )


def _parser(stack: bool) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bench walk", description=__doc__.split("\n")[0])
    parser.add_argument("--only", default="", help="comma-separated scenario names (default: all)")
    parser.add_argument(
        "--starts",
        default="0",
        help="in process: comma-separated seconds of standing before the gait command, one run each (default: 0)",
    )
    parser.add_argument("--stack", action="store_true", help="run through mulebot walk over Zenoh, in real time")
    parser.add_argument("--repeats", type=int, default=1, help="with --stack: runs of each scenario (default: 1)")
    parser.add_argument(
        "--sync-wait-ms",
        type=float,
        default=0.0,
        help="with --stack: let the sim wait this long for late leg commands (lock-step then; default 0: real time)",
    )
    parser.add_argument("--seed", type=int, default=0)
    add_results_flags(parser, "walk_stack" if stack else "walk")  # the stack's runs have a file of their own
    return parser


def _starts(parser: argparse.ArgumentParser, args: argparse.Namespace) -> list[float]:
    try:
        starts = [float(s) for s in args.starts.split(",")]
    except ValueError:
        starts = [math.nan]
    if any(not math.isfinite(s) or s < 0.0 for s in starts):
        parser.error(f"--starts must be comma-separated seconds >= 0, got {args.starts!r}")
    if args.stack and starts != [0.0]:
        parser.error("--starts is for the in-process chain; the stack's start is its own")
    if args.repeats < 1 or (args.repeats > 1 and not args.stack):
        parser.error("--repeats is for --stack (the in-process chain is deterministic), and at least 1")
    if args.sync_wait_ms != 0.0 and not args.stack:
        parser.error("--sync-wait-ms is for --stack (the in-process chain is lock-step already)")
    return starts


def run_one(sc: Scenario, args: argparse.Namespace, start_s: float, label: str) -> dict[str, Any]:
    """One run of ``sc``, printed as a row; its summary, checks and wall time."""
    started = time.monotonic()
    summary = run_on_stack(sc, args.seed, args.sync_wait_ms) if args.stack else run_in_process(sc, args.seed, start_s)
    fails = sc.check(summary)
    wall_s = time.monotonic() - started
    print(_row(label, summary, fails, wall_s), flush=True)
    return {"scenario": sc.name, "start_s": start_s, "pass": not fails, "failures": fails,
            "wall_s": round(wall_s, 1), "summary": summary}  # fmt: skip


def _pacing(args: argparse.Namespace) -> Pacing:
    """How the sim was paced: lock-step in process; through the stack real time, or synced to the controller."""
    if not args.stack:
        return LOCKSTEP_IN_PROCESS
    return REALTIME_COMMAND_SYNC if args.sync_wait_ms > 0.0 else REALTIME


def main(argv: Sequence[str] | None = None) -> int:
    """Run the scenarios and write the results file; exit code 0 whether or not they pass (a measurement)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = _parser("--stack" in argv)
    args = parser.parse_args(argv)
    starts = _starts(parser, args)
    chosen = [s for s in SCENARIOS if not args.only or s.name in args.only.split(",")]
    run = Run("walk", argv, args)
    runs = []
    for sc in chosen:
        for start_s in starts:
            for repeat in range(args.repeats):
                label = sc.name if starts == [0.0] else f"{sc.name}@{start_s:g}"
                runs.append(run_one(sc, args, start_s, label if args.repeats == 1 else f"{label}#{repeat}"))
    figures = {
        "stack": args.stack,
        "seed": args.seed,
        "starts_s": starts,
        "repeats": args.repeats,
        "scenarios": {sc.name: scenario_figures(sc) for sc in chosen},
        "runs": runs,
    }
    notes = [] if not args.only else [f"a subset of the scenarios: {args.only}"]
    run.write(figures, pacing=_pacing(args), notes=notes)
    return 0


def scenario_figures(sc: Scenario) -> dict[str, Any]:
    """What a scenario commands (its checks are in this file)."""
    return {
        "gait": sc.gait,
        "speed_m_s": sc.speed_m_s,
        "yaw_rate_rad_s": sc.yaw_rate_rad_s,
        "duration_s": sc.duration_s,
        "terrain": sc.terrain,
        "bar": sc.bar,
    }


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
