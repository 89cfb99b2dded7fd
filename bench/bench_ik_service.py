"""IK service benchmark, each number beside its anchor from the same run.

1. Query round trip of ``mulebot/ik/leg`` against a bare echo queryable on the same router (both child
   processes, same payload), in runs of ``--queries`` each, the runs of the keys interleaved and their order
   alternated: medians of per-run medians and their ratio (aim: ≤ 1.10×). A third anchor, an echo that first
   validates the request with the service's own pydantic model, shows what parsing alone costs. (Runs, not
   alternating single queries: those leave every process's caches cold, which is not what a client sees.)
2. Batch IK through Zenoh (``mulebot/ik/leg/batch``): leg solutions per second, end to end (client JSON
   encoding with ``pydantic_core.to_json`` and reply validation included) and on the wire (request sent →
   reply bytes back). Aim: ≥ 500k/s.
3. Local IK (``mulebot.robot.kinematics``, per call and batch) against ``pybullet.calculateInverseKinematics`` on the
   same URDF (jointDamping 1e-3), with each one's position error (pybullet's via its double-precision COM
   position, the foot link's COM being its frame origin).

Results: ``bench/results/ik_service.json`` (:mod:`bench.results`).

``python -m bench ik_service [--runs N] [--queries N] [--batches 10000,100000] [--results FILE]``
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pydantic_core
import zenoh

from bench.results import NO_SIM, Run, add_results_flags
from mulebot.bus import (
    SignalStop,
    add_service_flags,
    free_loopback_endpoint,
    open_session,
    router_config,
    wait_for_stop,
    wait_token,
    zenoh_config,
)
from mulebot.bus.context import JSON
from mulebot.robot.kinematics import feet_in_base_m_batch, foot_in_base_m, leg_ik, leg_ik_batch
from mulebot.robot.names import LegName, foot_frame
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.kinematics import IkLegBatchReply, IkLegRequest
from mulebot.schemas.registry import IK_LEG, IK_LEG_BATCH
from mulebot.services.supervisor.children import stop_process

ECHO_KEY = "bench/echo"
ECHO_TOKEN = "bench/echo/alive"
PARSE_KEY = "bench/echo_parsed"
PARSE_TOKEN = "bench/echo_parsed/alive"
ROBOT = "bench"
LEG: LegName = "left_front"
READY_S = 30.0
REQUEST = json.dumps({"leg": LEG, "foot": [0.1016, 0.1038, -0.16]}).encode()
ROOT = Path(__file__).resolve().parent.parent
AIM_RATIO = 1.10
"""The round trip's aim (issue #3): at most 10 % over a bare echo's."""
AIM_BATCH_PER_S = 500_000.0
"""The batch's aim: leg solutions per second, request sent to reply bytes back."""
LOCAL_BATCH = 100_000
Figures = dict[str, Any]


def serve_echo(args: argparse.Namespace) -> int:
    """Child mode: a queryable that replies each query's payload, until SIGTERM.

    With ``--parse`` it serves ``bench/echo_parsed`` and validates each payload as an ``IkLegRequest`` first.
    """
    stop = threading.Event()
    SignalStop(lambda _signum: stop.set(), (signal.SIGTERM,))
    key, alive = (PARSE_KEY, PARSE_TOKEN) if args.parse else (ECHO_KEY, ECHO_TOKEN)
    with open_session(args) as session:

        def echo(query: zenoh.Query) -> None:
            payload = query.payload
            body = payload.to_bytes() if payload is not None else b""
            if args.parse:
                IkLegRequest.model_validate_json(body)
            query.reply(key, body, encoding=JSON)

        queryable = session.declare_queryable(key, echo)
        token = session.liveliness().declare_token(alive)
        wait_for_stop(stop)
        token.undeclare()  # type: ignore[no-untyped-call]
        queryable.undeclare()  # type: ignore[no-untyped-call]
    return 0


@contextmanager
def child(session: zenoh.Session, command: list[str], token: str) -> Iterator[subprocess.Popen[bytes]]:
    """A child process, yielded once its liveliness token is up; SIGTERM (then SIGKILL) by pid on exit."""
    process = subprocess.Popen(command, cwd=ROOT)
    try:
        wait_token(session, token, READY_S)
        yield process
    finally:
        stop_process(process)


def _round_trips_s(session: zenoh.Session, key: str, payload: bytes, n: int) -> list[float]:
    times = []
    for _ in range(n):
        start = time.perf_counter()
        replies = list(session.get(key, payload=payload, encoding=JSON))
        times.append(time.perf_counter() - start)
        if len(replies) != 1 or replies[0].ok is None:
            raise RuntimeError(f"{key}: expected one good reply, got {len(replies)}")
    return times


def bench_round_trip(session: zenoh.Session, runs: int, queries: int) -> Figures:
    """Median round trips of the IK query and both echoes over ``runs`` interleaved runs of ``queries`` each."""
    keys = (IK_LEG, ECHO_KEY, PARSE_KEY)
    medians: dict[str, list[float]] = {key: [] for key in keys}
    for run in range(runs):
        for key in keys if run % 2 == 0 else keys[::-1]:
            medians[key].append(statistics.median(_round_trips_s(session, key, REQUEST, queries)))
    ik_s, echo_s, parsed_s = (statistics.median(medians[key]) for key in keys)
    return {
        "runs": runs,
        "queries_per_run": queries,
        "ik_median_s": ik_s,
        "echo_median_s": echo_s,
        "validating_echo_median_s": parsed_s,
        "ratio_ik_echo": ik_s / echo_s,
        "ratio_validating_echo_echo": parsed_s / echo_s,
        "aim_ratio_ik_echo": AIM_RATIO,
        "per_run_ratio_ik_echo": [i / e for i, e in zip(medians[IK_LEG], medians[ECHO_KEY], strict=True)],
        "per_run_echo_median_s": medians[ECHO_KEY],
    }


def round_trip_rows(f: Figures) -> list[tuple[str, str]]:
    """The round-trip part as printed."""
    return [
        ("IK leg query round trip (median)", f"{f['ik_median_s'] * 1e6:.0f} µs"),
        ("echo queryable round trip (median)", f"{f['echo_median_s'] * 1e6:.0f} µs"),
        ("echo that validates the request first (median)", f"{f['validating_echo_median_s'] * 1e6:.0f} µs"),
        (f"ratio IK / echo (aim ≤ {AIM_RATIO:.2f})", f"{f['ratio_ik_echo']:.3f}"),
        ("ratio validating echo / echo", f"{f['ratio_validating_echo_echo']:.3f}"),
        ("per-run ratios IK / echo", ", ".join(f"{r:.2f}" for r in f["per_run_ratio_ik_echo"])),
    ]


def _reachable_feet(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    limits = DEFAULT_SPEC.leg
    hip = rng.uniform(limits.hip_limit.lower, limits.hip_limit.upper, n)
    knee = rng.uniform(0.05, limits.knee_limit.upper, n)
    return feet_in_base_m_batch(LEG, hip, knee)


def bench_batches(session: zenoh.Session, sizes: Sequence[int], repeats: int) -> list[Figures]:
    """Leg solutions per second through Zenoh for each batch size (medians of ``repeats``)."""
    results = []
    for n in sizes:
        feet = _reachable_feet(n, seed=n)
        end_to_end, wire = [], []
        for _ in range(repeats):
            start = time.perf_counter()
            body = pydantic_core.to_json({"leg": LEG, "feet": feet.tolist()})
            sent = time.perf_counter()
            replies = list(session.get(IK_LEG_BATCH, payload=body, encoding=JSON, timeout=120))
            if len(replies) != 1 or replies[0].ok is None:
                raise RuntimeError(f"batch of {n}: no good reply")
            received = time.perf_counter()
            reply = IkLegBatchReply.model_validate_json(replies[0].ok.payload.to_bytes())
            done = time.perf_counter()
            if reply.failures:
                raise RuntimeError(f"batch of {n}: {len(reply.failures)} failures on reachable feet")
            end_to_end.append(n / (done - start))
            wire.append(n / (received - sent))
        results.append(
            {
                "feet": n,
                "repeats": repeats,
                "end_to_end_per_s": statistics.median(end_to_end),
                "wire_per_s": statistics.median(wire),
                "aim_wire_per_s": AIM_BATCH_PER_S,
            }
        )
    return results


def batch_rows(batches: list[Figures]) -> list[tuple[str, str]]:
    """The batch part as printed."""
    rows = []
    for b in batches:
        n, repeats = b["feet"], b["repeats"]
        rows.append((f"batch {n:>7,} end to end (median of {repeats})", f"{b['end_to_end_per_s']:,.0f} /s"))
        rows.append((f"batch {n:>7,} request → reply bytes (median)", f"{b['wire_per_s']:,.0f} /s"))
    return rows


def _median_call_s(call: Callable[[int], object], n: int) -> float:
    times = []
    for i in range(n):
        start = time.perf_counter()
        call(i)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def bench_local_vs_pybullet(calls: int) -> Figures:
    """Per-call and batch local IK against pybullet's IK on the same URDF, with position errors."""
    from mulebot.sim.fk_check import PybulletKinematics  # pybullet only for this part

    feet = _reachable_feet(calls, seed=7)
    targets: list[tuple[float, float, float]] = [(x, y, z) for x, y, z in feet.tolist()]
    ours_s = _median_call_s(lambda i: leg_ik(LEG, targets[i]), calls)
    ours_err = 0.0
    for target in targets:
        hip_rad, knee_rad = leg_ik(LEG, target).angles_rad
        ours_err = max(ours_err, math.dist(foot_in_base_m(LEG, hip_rad, knee_rad), target))
    big = _reachable_feet(LOCAL_BATCH, seed=8)
    start = time.perf_counter()
    leg_ik_batch(LEG, big)
    batch_rate = big.shape[0] / (time.perf_counter() - start)
    frame = foot_frame(LEG)
    errors, times = [], []
    with PybulletKinematics() as pb:
        zeros = dict.fromkeys(pb.joint_index, 0.0)
        for target in targets:
            pb.set_joints(zeros)  # every solve starts from the zero pose
            start = time.perf_counter()
            solution = pb.inverse_kinematics(frame, target, damping=1e-3)
            times.append(time.perf_counter() - start)
            pb.set_joints(solution)
            errors.append(math.dist(pb.link_com(frame), target))
    pb_s = statistics.median(times)
    return {
        "calls": calls,
        "leg_ik_per_call_median_s": ours_s,
        "leg_ik_max_error_m": ours_err,
        "batch_feet": LOCAL_BATCH,
        "leg_ik_batch_per_s": batch_rate,
        "pybullet_per_call_median_s": pb_s,
        "pybullet_error_median_m": statistics.median(errors),
        "pybullet_error_max_m": max(errors),
        "ratio_pybullet_local": pb_s / ours_s,
    }


def local_rows(f: Figures) -> list[tuple[str, str]]:
    """The local part as printed."""
    return [
        ("local leg_ik per call (median)", f"{f['leg_ik_per_call_median_s'] * 1e6:.1f} µs"),
        ("local leg_ik max position error", f"{f['leg_ik_max_error_m']:.1e} m"),
        (f"local leg_ik_batch, {f['batch_feet']:,} feet", f"{f['leg_ik_batch_per_s']:,.0f} /s"),
        ("pybullet calculateInverseKinematics per call (median)", f"{f['pybullet_per_call_median_s'] * 1e6:.1f} µs"),
        (
            "pybullet IK position error median / max",
            f"{f['pybullet_error_median_m']:.1e} / {f['pybullet_error_max_m']:.1e} m",
        ),
        ("pybullet per call / local per call", f"{f['ratio_pybullet_local']:.1f}×"),
    ]


def _print_table(title: str, rows: list[tuple[str, str]]) -> None:
    width = max(len(name) for name, _ in rows)
    print(f"\n{title}\n" + "\n".join(f"  {name.ljust(width)}  {value}" for name, value in rows), flush=True)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bench ik_service", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="interleaved round-trip runs (default: 7)")
    parser.add_argument("--queries", type=int, default=300, help="queries per run (default: 300)")
    parser.add_argument("--batches", default="10000,100000", help="batch sizes, comma-separated")
    parser.add_argument("--repeats", type=int, default=3, help="repeats per batch size (default: 3)")
    parser.add_argument("--pybullet-calls", type=int, default=2000, help="IK calls for the pybullet part")
    parser.add_argument("--serve-echo", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--parse", action="store_true", help=argparse.SUPPRESS)
    add_service_flags(parser)
    add_results_flags(parser, "ik_service")
    return parser


def bench_over_zenoh(args: argparse.Namespace, endpoint: str) -> Figures:
    """Parts 1 and 2: the IK service and both echoes as children of a router in this process."""
    with (
        zenoh.open(router_config([endpoint])),
        zenoh.open(zenoh_config(_parser().parse_args(["--connect", endpoint]))) as s,
    ):
        ik_cmd = [sys.executable, "-m", "mulebot.services.ik", "--connect", endpoint, "--robot", ROBOT,
                  "--log-level", "error"]  # fmt: skip
        echo_cmd = [sys.executable, "-m", "bench.bench_ik_service", "--serve-echo", "--connect", endpoint]
        with (
            child(s, ik_cmd, f"mulebot/{ROBOT}/alive/ik"),
            child(s, echo_cmd, ECHO_TOKEN),
            child(s, [*echo_cmd, "--parse"], PARSE_TOKEN),
        ):
            for key in (IK_LEG, ECHO_KEY, PARSE_KEY):  # warm up every path
                _round_trips_s(s, key, REQUEST, 50)
            round_trip = bench_round_trip(s, args.runs, args.queries)
            _print_table("IK query vs echo, one router, both child processes", round_trip_rows(round_trip))
            sizes = [int(n) for n in args.batches.split(",") if n]
            batches = bench_batches(s, sizes, args.repeats)
            _print_table("Batch leg IK through Zenoh", batch_rows(batches))
    return {"round_trip": round_trip, "batches": batches}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the three parts, print their tables and write the results file."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    if args.serve_echo:
        return serve_echo(args)
    run = Run("ik_service", argv, args)
    figures = bench_over_zenoh(args, free_loopback_endpoint())
    figures["local"] = bench_local_vs_pybullet(args.pybullet_calls)
    _print_table("Local IK vs pybullet (same URDF, jointDamping 1e-3)", local_rows(figures["local"]))
    run.write(figures, pacing=NO_SIM)
    return 0


if __name__ == "__main__":
    sys.exit(main())
