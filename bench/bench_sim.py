"""Sim benchmark: the sim service's free-running physics rate beside bare pybullet stepping the same scene.

1. Anchor, bare pybullet: the scene a :class:`mulebot.sim.world.SimWorld` builds (flat ground, the generated URDF,
   the stand under position control, 1 kHz), advanced by ``pybullet.stepSimulation`` alone, in this process.
2. The core, in this process, no Zenoh: ``SimWorld.step(4)`` then every readout and its four messages
   (what the node does per publish at 250 Hz).
3. The service: ``python -m mulebot.services.sim --sim-mode lockstep`` as a child process on a router in this
   process, with
   subscribers here on its four output keys; switched to ``free`` for ``--seconds``, its rate taken from
   the step counts of two ``status`` replies.

Runs are interleaved; each figure is the median over ``--runs``; the ratios are service / bare and
core / bare (aim: service ≥ 0.7× bare).

Results: ``bench/results/sim.json`` (:mod:`bench.results`); the service runs free (no controller waits).

``python -m bench sim [--runs N] [--steps N] [--seconds S] [--results FILE]``
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Sequence

import zenoh

from bench.bench_ik_service import child
from bench.results import FREE_RUNNING, Run, add_results_flags
from mulebot.bus import add_service_flags, free_loopback_endpoint, query_json, router_config, zenoh_config
from mulebot.schemas.registry import CLOCK, SIM_CONTROL, STATE_BASE, STATE_CONTACTS, STATE_JOINTS, key_for
from mulebot.schemas.sim import SimControlReply
from mulebot.sim.messages import base_state_message, clock_message, contacts_message, joint_state_message
from mulebot.sim.world import SimWorld

ROBOT = "bench"
PUBLISH_EVERY = 4
AIM_SERVICE_OVER_BARE = 0.7
PHYSICS_HZ = 1000


def bare_steps_per_s(steps: int) -> float:
    """``stepSimulation`` alone on a SimWorld's scene."""
    with SimWorld() as world:
        p, client = world.pybullet, world.client
        start = time.perf_counter()
        for _ in range(steps):
            p.stepSimulation(physicsClientId=client)
        return steps / (time.perf_counter() - start)


def core_steps_per_s(steps: int) -> float:
    """``SimWorld.step(4)`` plus every readout and its message, as the node publishes at 250 Hz."""
    with SimWorld() as world:
        start = time.perf_counter()
        for _ in range(steps // PUBLISH_EVERY):
            world.step(PUBLISH_EVERY)
            state = world.state()
            joint_state_message(state.joints).model_dump_json()
            base_state_message(state.base).model_dump_json()
            contacts_message(state.contacts).model_dump_json()
            clock_message(state.clock, 1.0).model_dump_json()
        return PUBLISH_EVERY * (steps // PUBLISH_EVERY) / (time.perf_counter() - start)


def service_steps_per_s(session: zenoh.Session, seconds: float) -> float:
    """Free-running steps per second of the sim service over ``seconds`` of wall time."""
    key = key_for(SIM_CONTROL, robot=ROBOT)
    first = query_json(session, key, {"op": "set_mode", "mode": "free"}, reply_model=SimControlReply)
    start = time.perf_counter()
    time.sleep(seconds)  # the measurement window: the service runs flat out meanwhile
    last = query_json(session, key, {"op": "set_mode", "mode": "lockstep"}, reply_model=SimControlReply)
    return (last.step - first.step) / (time.perf_counter() - start)


def interleaved_runs(args: argparse.Namespace) -> tuple[list[float], list[float], list[float], str]:
    """Bare, core and service step rates over ``args.runs`` interleaved runs, and the last clock sample seen."""
    flags = argparse.ArgumentParser()
    add_service_flags(flags)
    endpoint = free_loopback_endpoint()
    with (
        zenoh.open(router_config([endpoint])),
        zenoh.open(zenoh_config(flags.parse_args(["--connect", endpoint]))) as session,
    ):
        # Ring-channel subscribers: every sample crosses the network to this process, none costs a Python call.
        patterns = (STATE_JOINTS, STATE_BASE, STATE_CONTACTS, CLOCK)
        subscribers = [
            session.declare_subscriber(key_for(p, robot=ROBOT), zenoh.handlers.RingChannel(1)) for p in patterns
        ]
        command = [sys.executable, "-m", "mulebot.services.sim", "--connect", endpoint, "--robot", ROBOT]
        command += ["--sim-mode", "lockstep", "--log-level", "error"]
        bare, core, service = [], [], []
        with child(session, command, f"mulebot/{ROBOT}/alive/sim"):
            for _ in range(args.runs):
                bare.append(bare_steps_per_s(args.steps))
                core.append(core_steps_per_s(args.steps))
                service.append(service_steps_per_s(session, args.seconds))
        last_clock = subscribers[-1].try_recv()
        for subscriber in subscribers:
            subscriber.undeclare()  # type: ignore[no-untyped-call]
    return bare, core, service, "none" if last_clock is None else last_clock.payload.to_string()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the three measurements interleaved, print the medians and ratios, and write the results file."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="python -m bench sim", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="interleaved runs (default: 5)")
    parser.add_argument("--steps", type=int, default=5000, help="steps per in-process run (default: 5000)")
    parser.add_argument("--seconds", type=float, default=3.0, help="wall time per service run (default: 3)")
    add_results_flags(parser, "sim")
    args = parser.parse_args(argv)
    run = Run("sim", argv, args)
    bare, core, service, last_clock = interleaved_runs(args)
    b, c, s = statistics.median(bare), statistics.median(core), statistics.median(service)
    rows = [
        ("bare pybullet stepSimulation (anchor)", f"{b:,.0f} steps/s"),
        ("SimWorld core + readouts + messages, no Zenoh", f"{c:,.0f} steps/s  ({c / b:.2f}× bare)"),
        (
            "sim service, free-running, over Zenoh",
            f"{s:,.0f} steps/s  ({s / b:.2f}× bare; aim ≥ {AIM_SERVICE_OVER_BARE:.2f}×)",
        ),
        ("service real-time factor at 1 kHz", f"{s / PHYSICS_HZ:.1f}×"),
        ("per-run service / bare", ", ".join(f"{x / y:.2f}" for x, y in zip(service, bare, strict=True))),
        ("last clock sample received here", last_clock),
    ]
    width = max(len(name) for name, _ in rows)
    print(f"\nSim stepping rate, medians of {args.runs} interleaved runs")
    print("\n".join(f"  {name.ljust(width)}  {value}" for name, value in rows), flush=True)
    figures = {
        "runs": args.runs,
        "steps_per_in_process_run": args.steps,
        "seconds_per_service_run": args.seconds,
        "bare_steps_per_s": b,
        "core_steps_per_s": c,
        "service_steps_per_s": s,
        "ratio_core_bare": c / b,
        "ratio_service_bare": s / b,
        "aim_ratio_service_bare": AIM_SERVICE_OVER_BARE,
        "service_real_time_factor": s / PHYSICS_HZ,
        "per_run_bare_steps_per_s": bare,
        "per_run_core_steps_per_s": core,
        "per_run_service_steps_per_s": service,
        "per_run_ratio_service_bare": [x / y for x, y in zip(service, bare, strict=True)],
    }
    run.write(figures, pacing=FREE_RUNNING)
    return 0


if __name__ == "__main__":
    sys.exit(main())
