"""Real-time benchmark: the whole stack, exactly as ``mulebot up`` runs it (plus the recorder), in true real time
through a trot that an outside client commands, each figure beside its anchor from the same run.

1. Anchor, bare physics: a :class:`mulebot.sim.world.SimWorld` scene stepped by ``pybullet.stepSimulation`` at
   its 1 kHz, with the stand's joint-control call every 4 steps, in this process: CPU seconds per sim second,
   the mean of a measurement before the stack and one after it.
2. Anchor, bare Zenoh chain: three processes with the stack's hops, payload sizes and transport: this one
   publishes a base-sized and a contacts-sized message at 250 Hz, an echo standing in for the gait answers each
   pair with a foot-target-sized message, an echo standing in for IK answers that with a leg-command-sized one,
   back here; each a Zenoh peer as ``mulebot up`` starts its children (linked directly, having learned of each
   other from a router process's gossip), each put as the stack puts its state and commands (congestion control
   BLOCK, not express). Its round-trip percentiles, and each echo process's CPU per second: the floor that a
   Python process woken every tick costs, before any work of its own.
3. The stack: ``mulebot up --record`` (its router and every service the catalog starts with it, the sim without a
   sync wait, and the recorder as one more of its services), in a working directory of its own; this process sends
   ``cmd/gait`` trot and ``cmd/velocity`` every 0.1 s, and over ``--seconds`` of wall time measures the real-time
   factor (``clock`` stamps against the wall clock), each process's CPU (``/proc``), each key's messages and bytes
   per second (counted in the recording over the window, by the recorder's receive time: an observer of its own on
   ``mulebot/**`` would double the router's fan-out of every message), and the sim's own deadline record
   (``sim/control`` status: ticks without their leg command, and the sense → act latency of every leg command
   against the publication of the state it answers, on the sim's clock).

The bars (issue #15): stack CPU per sim second ≤ 2.0× the bare physics'; gait + IK ≤ 0.6× it; sense → act
p99 ≤ 1.5× the bare chain's and within one 4 ms tick; real-time factor ≥ 0.98 with < 1 % of ticks missed.

Results: ``bench/results/realtime.json`` (:mod:`bench.results`).

``python -m bench realtime [--seconds S] [--speed V] [--repeats N] [--results FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import psutil
import zenoh

from bench.results import Run, add_results_flags
from mulebot.bus import (
    SignalStop,
    add_service_flags,
    client_config,
    free_loopback_endpoint,
    query_json,
    router_config,
    wait_for_stop,
    wait_token,
    zenoh_config,
)
from mulebot.robot.pose import stand_leg_targets
from mulebot.schemas.catalog import SERVICE_CATALOG
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.registry import CLOCK, CMD_GAIT, CMD_VELOCITY, SIM_CONTROL, key_for
from mulebot.schemas.sim import SimControlReply, SimControlRequest, SimTiming
from mulebot.services.recorder.reader import iter_messages
from mulebot.services.supervisor.children import stop_process
from mulebot.services.supervisor.up import child_flags
from mulebot.sim.world import SimWorld

ROOT = Path(__file__).resolve().parent.parent
ROBOT = "mule1"
TICK_S = 0.004
PHYSICS_STEPS_PER_TICK = 4
READY_S = 180.0  # bounds a failing run only: a loaded machine starts the services slowly
WARMUP_S = 5.0
VELOCITY_EVERY_S = 0.1
STACK_SERVICES = (*(info.name for info in SERVICE_CATALOG if info.in_up), "recorder")
"""What ``mulebot up`` starts (the catalog says), and the recorder: the processes waited for and measured."""
PAYLOAD_BYTES = {"base": 580, "contacts": 305, "feet": 450, "legs": 365}
"""Payload sizes of the chain's messages, as the stack's JSON messages are on the wire (rounded)."""
BARS = {"cpu_over_bare": 2.0, "control_over_bare": 0.6, "latency_p99_over_chain": 1.5, "latency_p99_ms": 4.0,
        "real_time_factor": 0.98, "deadline_miss_fraction": 0.01}  # fmt: skip
REAL_TIME = {"lockstep": False, "mode": "realtime", "note": "true real time: the sim never waits for its controller"}
Figures = dict[str, Any]


def bare_physics_cpu_per_sim_s(sim_s: float) -> float:
    """CPU seconds per sim second of the bare scene: stepSimulation at 1 kHz, the stand's control call per tick."""
    with SimWorld() as world:
        p, client, stand = world.pybullet, world.client, stand_leg_targets()
        steps = round(sim_s / world.dt_ns * 1e9)
        start = time.process_time()
        for i in range(steps):
            if i % PHYSICS_STEPS_PER_TICK == 0:
                world.set_joint_targets(stand)
            p.stepSimulation(physicsClientId=client)
        return (time.process_time() - start) / sim_s


# --- the bare chain ---------------------------------------------------------------------------------------


def serve_router(endpoint: str) -> int:
    """Child mode: a router as ``mulebot up`` opens it, on ``endpoint``, until SIGTERM."""
    stop = threading.Event()
    SignalStop(lambda _signum: stop.set(), (signal.SIGTERM,))
    with zenoh.open(router_config([endpoint])):
        wait_for_stop(stop)
    return 0


def chain_peer_config(endpoint: str) -> zenoh.Config:
    """The Zenoh config of a process of the bare chain: the one ``mulebot up`` gives its children (a peer on a
    loopback port, connected to the router at ``endpoint``), from the supervisor's own flags."""
    parser = argparse.ArgumentParser()
    add_service_flags(parser)
    return zenoh_config(parser.parse_args(child_flags(endpoint, ROBOT, "warning")))


def serve_hop(args: argparse.Namespace) -> int:
    """Child mode: answer every message on ``--hop-in`` (every second one with ``--pairs``) with a message of
    ``--hop-bytes`` on ``--hop-out`` that carries the same leading sequence number, until SIGTERM."""
    stop = threading.Event()
    SignalStop(lambda _signum: stop.set(), (signal.SIGTERM,))
    with zenoh.open(chain_peer_config(args.connect)) as session:
        publisher = session.declare_publisher(args.hop_out, congestion_control=zenoh.CongestionControl.BLOCK)
        filler = b" " * args.hop_bytes

        def on(sample: zenoh.Sample) -> None:
            body = sample.payload.to_bytes()
            if args.pairs and not body.startswith(b"C"):
                return  # the gait answers once it has the contacts of the base it holds
            sequence = body[1:].split(b" ", 1)[0]
            publisher.put(b"F" + sequence + b" " + filler[: args.hop_bytes - len(sequence) - 2])

        subscriber = session.declare_subscriber(args.hop_in, on)
        token = session.liveliness().declare_token(f"{args.hop_out}/alive")
        wait_for_stop(stop)
        token.undeclare()  # type: ignore[no-untyped-call]
        subscriber.undeclare()  # type: ignore[no-untyped-call]
        publisher.undeclare()  # type: ignore[no-untyped-call]
    return 0


def chain_latencies_ms(session: zenoh.Session, endpoint: str, seconds: float) -> tuple[list[float], list[float]]:
    """Round trips (ms) of the three-process chain, at the stack's 250 Hz, for ``seconds``; and each echo
    process's CPU seconds per second meanwhile: what a Python process costs that Zenoh wakes every tick and
    that answers with one put, doing no work of its own (the floor under each of the stack's 250 Hz hops)."""
    hops = [("bench/chain/state", "bench/chain/feet", PAYLOAD_BYTES["feet"], True),
            ("bench/chain/feet", "bench/chain/legs", PAYLOAD_BYTES["legs"], False)]  # fmt: skip
    sent: dict[bytes, int] = {}
    rtt_ms: list[float] = []

    def on_legs(sample: zenoh.Sample) -> None:
        sequence = sample.payload.to_bytes()[1:].split(b" ", 1)[0]
        if sequence in sent:
            rtt_ms.append((time.monotonic_ns() - sent.pop(sequence)) / 1e6)

    subscriber = session.declare_subscriber("bench/chain/legs", on_legs)
    with _hops(session, endpoint, hops) as processes:
        publisher = session.declare_publisher("bench/chain/state", congestion_control=zenoh.CongestionControl.BLOCK)
        base, contacts = (b" " * PAYLOAD_BYTES[k] for k in ("base", "contacts"))
        hop_pids = {str(i): process.pid for i, process in enumerate(processes)}
        cpu_before = _cpu_s(hop_pids)
        start = time.monotonic()
        for i in range(round(seconds / TICK_S)):
            time.sleep(max(0.0, start + i * TICK_S - time.monotonic()))
            sequence = str(i).encode()
            sent[sequence] = time.monotonic_ns()
            publisher.put(b"B" + sequence + b" " + base)
            publisher.put(b"C" + sequence + b" " + contacts)
        hop_cpu = [(after - cpu_before[i]) / (time.monotonic() - start) for i, after in _cpu_s(hop_pids).items()]
        time.sleep(0.2)
        publisher.undeclare()  # type: ignore[no-untyped-call]
    subscriber.undeclare()  # type: ignore[no-untyped-call]
    return rtt_ms, hop_cpu


@contextmanager
def _hops(
    session: zenoh.Session, endpoint: str, hops: list[tuple[str, str, int, bool]]
) -> Iterator[list[subprocess.Popen[bytes]]]:
    processes = []
    try:
        for hop_in, hop_out, size, pairs in hops:
            command = [sys.executable, "-m", "bench", "realtime", "--connect", endpoint, "--hop-in", hop_in,
                       "--hop-out", hop_out, "--hop-bytes", str(size), *(["--pairs"] if pairs else [])]  # fmt: skip
            processes.append(subprocess.Popen(command, cwd=ROOT))
            wait_token(session, f"{hop_out}/alive", READY_S)
        yield processes
    finally:
        for process in processes:
            stop_process(process)


# --- the stack --------------------------------------------------------------------------------------------


class Traffic:
    """(wall, sim) samples of the clock, from a subscriber on ``clock``; each key's messages and bytes in a
    window, from the recording."""

    def __init__(self, session: zenoh.Session) -> None:
        self.clock: list[tuple[float, int]] = []
        self._subscriber = session.declare_subscriber(key_for(CLOCK, robot=ROBOT), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        self.clock.append((time.monotonic(), json.loads(sample.payload.to_bytes())["stamp_ns"]))

    def clear(self) -> None:
        self.clock.clear()

    def close(self) -> None:
        self._subscriber.undeclare()  # type: ignore[no-untyped-call]


def recorded_traffic(recordings: Path, start_ns: int, end_ns: int) -> tuple[Counter[str], Counter[str]]:
    """Messages and bytes per key that the recorder received between ``start_ns`` and ``end_ns`` (wall time),
    over every file in ``recordings``."""
    messages: Counter[str] = Counter()
    sizes: Counter[str] = Counter()
    for path in sorted(recordings.glob("*.mcap")):
        for message in iter_messages(path):
            if start_ns <= message.log_time_ns <= end_ns:
                messages[message.key] += 1
                sizes[message.key] += len(message.payload)
    return messages, sizes


def _cpu_s(pids: dict[str, int]) -> dict[str, float]:
    times = {}
    for name, pid in pids.items():
        cpu = psutil.Process(pid).cpu_times()
        times[name] = cpu.user + cpu.system
    return times


def _stack_pids(up: subprocess.Popen[bytes]) -> dict[str, int]:
    """Each service's pid (the children of ``mulebot up``, by their module), and the router's (``up``)."""
    pids = {"router (mulebot up)": up.pid}
    for child in psutil.Process(up.pid).children():
        module = next((w for w in child.cmdline() if w.startswith("mulebot.services.")), "")
        pids[module.rsplit(".", 1)[-1]] = child.pid
    return pids


def stack_run(endpoint: str, args: argparse.Namespace, workdir: Path) -> Figures:
    """The stack in real time through the commanded trot; its figures over ``args.seconds`` of wall time. The
    recorder writes into ``workdir``/recordings, read once ``mulebot up`` has stopped and the file is finished."""
    command = [sys.executable, "-m", "mulebot.cli", "up", "--listen", endpoint, "--record", "--log-level", "warning"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    up = subprocess.Popen(command, cwd=workdir, env=env, stdout=subprocess.DEVNULL)
    try:
        _wait_listening(endpoint, READY_S)
        with zenoh.open(client_config([endpoint], READY_S)) as session:
            traffic, window, end = _trot(session, args, up)
    finally:
        stop_process(up)
    return window.figures(traffic, end, recorded_traffic(workdir / "recordings", window.started_ns, end.ended_ns))


def _trot(
    session: zenoh.Session, args: argparse.Namespace, up: subprocess.Popen[bytes]
) -> tuple[Traffic, Window, WindowEnd]:
    traffic = Traffic(session)
    drive = threading.Event()
    driver = threading.Thread(target=_drive, args=(session, args.speed, drive), daemon=True)
    try:
        for service in STACK_SERVICES:
            wait_token(session, f"mulebot/{ROBOT}/alive/{service}", READY_S)
        session.put(key_for(CMD_GAIT, robot=ROBOT), GaitCommand(stamp_ns=0, gait="trot").model_dump_json())
        driver.start()
        time.sleep(WARMUP_S)
        pids = _stack_pids(up)
        window = Window(_timing(session), _cpu_s(pids), time.monotonic(), time.time_ns())
        traffic.clear()
        time.sleep(args.seconds)
        return traffic, window, WindowEnd(_cpu_s(pids), _timing(session), time.monotonic(), time.time_ns())
    finally:
        drive.set()
        if driver.is_alive():
            driver.join()  # before the session closes: a put racing the close broke zenoh-python's next open
        traffic.close()


@dataclass(frozen=True)
class WindowEnd:
    """The end of the measured window: each process's CPU, the sim's deadline record, the clocks."""

    cpu_s: dict[str, float]
    timing: SimTiming
    ended_s: float
    ended_ns: int  # wall time, as the recording's receive times


@dataclass(frozen=True)
class Window:
    """The start of the measured window: the sim's deadline record, each process's CPU, the wall clock."""

    timing: SimTiming
    cpu_s: dict[str, float]
    started_s: float
    started_ns: int  # wall time, as the recording's receive times

    def figures(self, traffic: Traffic, end: WindowEnd, recorded: tuple[Counter[str], Counter[str]]) -> Figures:
        """The window's figures, given what was seen and counted by its end, and recorded in it."""
        cpu_s, timing = end.cpu_s, end.timing
        wall_s = end.ended_s - self.started_s
        clock = list(traffic.clock)
        sim_s = (clock[-1][1] - clock[0][1]) / 1e9
        ticks = timing.ticks - self.timing.ticks
        misses = timing.deadline_misses - self.timing.deadline_misses
        late = timing.acted_next_tick - self.timing.acted_next_tick
        messages, sizes = recorded
        keys = {key: {"msg_per_s": round(count / wall_s, 1), "kB_per_s": round(sizes[key] / wall_s / 1e3, 1)}
                for key, count in sorted(messages.items())}  # fmt: skip
        return {
            "wall_s": round(wall_s, 2),
            "sim_s": round(sim_s, 3),
            "real_time_factor": round(sim_s / (clock[-1][0] - clock[0][0]), 4),
            "cpu_s_per_sim_s": {name: round((cpu_s[name] - self.cpu_s[name]) / sim_s, 4) for name in sorted(cpu_s)},
            "ticks": ticks,
            "deadline_misses": misses,
            "deadline_miss_fraction": round(misses / ticks, 5) if ticks else None,
            "acted_next_tick_fraction": round(late / ticks, 5) if ticks else None,
            "latency_ms": {q: getattr(timing, f"latency_{q}_ms") for q in ("p50", "p90", "p99", "max")},
            "latency_samples": timing.latency_samples,
            "keys": keys,
        }


def _drive(session: zenoh.Session, speed_m_s: float, stop: threading.Event) -> None:
    key = key_for(CMD_VELOCITY, robot=ROBOT)
    while not stop.wait(VELOCITY_EVERY_S):
        session.put(key, VelocityCommand(stamp_ns=0, vx_m_s=speed_m_s, yaw_rate_rad_s=0.0).model_dump_json())


def _timing(session: zenoh.Session) -> SimTiming:
    request = SimControlRequest(op="status")
    return query_json(session, key_for(SIM_CONTROL, robot=ROBOT), request, reply_model=SimControlReply).timing


# --- plumbing ---------------------------------------------------------------------------------------------


def _wait_listening(endpoint: str, timeout_s: float) -> None:
    """Block until something accepts TCP connections at ``endpoint`` (``tcp/host:port``): ``mulebot up``'s
    router, which a loaded machine starts slowly."""
    host, port = endpoint.removeprefix("tcp/").rsplit(":", 1)
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            socket.create_connection((host, int(port)), timeout=1.0).close()
            return
        except OSError:
            if time.monotonic() > deadline:
                raise TimeoutError(f"nothing listens at {endpoint} within {timeout_s} s") from None
            time.sleep(0.2)


def _percentiles(values: list[float]) -> dict[str, float]:
    ordered = sorted(values)
    cut = statistics.quantiles(ordered, n=100)
    return {"p50": round(cut[49], 3), "p90": round(cut[89], 3), "p99": round(cut[98], 3), "max": round(ordered[-1], 3)}


def verdict(figures: Figures) -> dict[str, bool]:
    """Each bar of the issue, met or not."""
    stack, ratios = figures["stack"], figures["ratios"]
    return {
        "cpu": ratios["cpu_over_bare"] <= BARS["cpu_over_bare"],
        "control": ratios["control_over_bare"] <= BARS["control_over_bare"],
        "latency": ratios["latency_p99_over_chain"] <= BARS["latency_p99_over_chain"]
        and stack["latency_ms"]["p99"] <= BARS["latency_p99_ms"],
        "real_time": stack["real_time_factor"] >= BARS["real_time_factor"]
        and (stack["deadline_miss_fraction"] or 0.0) < BARS["deadline_miss_fraction"],
    }


def measure(args: argparse.Namespace) -> Figures:
    """The anchors, then the stack, then the bare physics again: on this shared machine a short burst of the
    bare physics varies far more from minute to minute than the stack's 60 s do, so its anchor is the mean of
    a measurement before the stack and one after it (both are kept)."""
    bare_before = bare_physics_cpu_per_sim_s(args.bare_sim_s)
    endpoint = free_loopback_endpoint()
    router = subprocess.Popen([sys.executable, "-m", "bench", "realtime", "--serve-router", endpoint], cwd=ROOT)
    try:
        _wait_listening(endpoint, READY_S)  # a peer that finds no router at its start would stay alone
        with zenoh.open(chain_peer_config(endpoint)) as session:
            chain, hop_cpu = chain_latencies_ms(session, endpoint, args.chain_seconds)
    finally:
        stop_process(router)
    with tempfile.TemporaryDirectory() as tmp:
        stack = stack_run(free_loopback_endpoint(), args, Path(tmp))
    bare_after = bare_physics_cpu_per_sim_s(args.bare_sim_s)
    bare = (bare_before + bare_after) / 2
    chain_p = _percentiles(chain)
    cpu = stack["cpu_s_per_sim_s"]
    ratios = {
        "cpu_over_bare": round(sum(cpu.values()) / bare, 3),
        "control_over_bare": round((cpu.get("gait", 0.0) + cpu.get("ik", 0.0)) / bare, 3),
        "latency_p99_over_chain": round(stack["latency_ms"]["p99"] / chain_p["p99"], 3),
    }
    figures: Figures = {"bare_physics_cpu_s_per_sim_s": round(bare, 4),
                        "bare_physics_before_after": [round(bare_before, 4), round(bare_after, 4)],
                        "chain_rtt_ms": chain_p,
                        "chain_samples": len(chain), "chain_hop_cpu_s_per_s": round(statistics.median(hop_cpu), 4),
                        "stack": stack, "ratios": ratios, "bars": BARS}  # fmt: skip
    figures["met"] = verdict(figures)
    return figures


def _met(ok: bool) -> str:
    return "met" if ok else "NOT met"


def _quantiles(values: dict[str, float]) -> str:
    return "  ".join(f"{q} {values[q]:.2f}" for q in ("p50", "p90", "p99", "max"))


def report(figures: Figures) -> None:
    """One table on stdout."""
    stack, ratios, met = figures["stack"], figures["ratios"], figures["met"]
    misses = 100 * (stack["deadline_miss_fraction"] or 0.0)
    print(f"real-time factor {stack['real_time_factor']:.3f} over {stack['wall_s']:.0f} s of wall time")
    print(
        f"ticks {stack['ticks']}, without their leg command {stack['deadline_misses']} ({misses:.2f} %), "
        f"their command acting a tick late {100 * (stack['acted_next_tick_fraction'] or 0.0):.2f} %"
    )
    print(f"  real time: {_met(met['real_time'])}")
    print(f"{'process':24s} {'CPU s / sim s':>14s}")
    for name, value in stack["cpu_s_per_sim_s"].items():
        print(f"{name:24s} {value:14.3f}")
    before, after = figures["bare_physics_before_after"]
    print(f"{'bare physics (anchor)':24s} {figures['bare_physics_cpu_s_per_sim_s']:14.3f}"
          f"  (the mean of {before:.3f} before the stack and {after:.3f} after)")  # fmt: skip
    print(f"stack / bare {ratios['cpu_over_bare']:.2f} (bar {BARS['cpu_over_bare']}): {_met(met['cpu'])}")
    control = ratios["control_over_bare"]
    print(f"gait + ik / bare {control:.2f} (bar {BARS['control_over_bare']}): {_met(met['control'])}")
    print(f"sense → act ms  {_quantiles(stack['latency_ms'])}")
    print(f"bare chain ms   {_quantiles(figures['chain_rtt_ms'])}")
    print(f"bare chain: an echo process's CPU s / s {figures['chain_hop_cpu_s_per_s']:.3f} (woken every tick, no work)")
    bar = f"bar {BARS['latency_p99_over_chain']}, and p99 ≤ {BARS['latency_p99_ms']} ms"
    print(f"p99 / chain p99 {ratios['latency_p99_over_chain']:.2f} ({bar}): {_met(met['latency'])}")
    print(f"{'key':44s} {'msg/s':>8s} {'kB/s':>8s}")
    for key, rate in stack["keys"].items():
        print(f"{key:44s} {rate['msg_per_s']:8.1f} {rate['kB_per_s']:8.1f}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench realtime", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="wall seconds of the measured trot (default 60)")
    parser.add_argument("--speed", type=float, default=0.25, help="commanded trot speed, m/s (default 0.25)")
    parser.add_argument("--bare-sim-s", type=float, default=20.0, help="sim seconds of the bare physics anchor")
    parser.add_argument("--chain-seconds", type=float, default=20.0, help="wall seconds of the bare chain anchor")
    parser.add_argument(
        "--repeats", type=int, default=1, metavar="N",
        help="measure N times, anchors included, and keep the median run by the share of ticks missed (default 1)",
    )  # fmt: skip
    hop = parser.add_argument_group("child modes (the bare chain's router and hops)")
    hop.add_argument("--serve-router", metavar="ENDPOINT", help=argparse.SUPPRESS)
    hop.add_argument("--connect", help=argparse.SUPPRESS)
    hop.add_argument("--hop-in", help=argparse.SUPPRESS)
    hop.add_argument("--hop-out", help=argparse.SUPPRESS)
    hop.add_argument("--hop-bytes", type=int, default=0, help=argparse.SUPPRESS)
    hop.add_argument("--pairs", action="store_true", help=argparse.SUPPRESS)
    add_results_flags(parser, "realtime")
    args = parser.parse_args(argv)
    if args.serve_router:
        return serve_router(args.serve_router)
    if args.hop_in:
        return serve_hop(args)
    if args.repeats < 1:
        parser.error(f"--repeats must be at least 1, got {args.repeats}")
    run = Run("realtime", list(argv or []), args)
    figures = measure_repeated(args)
    run.write(figures, pacing=REAL_TIME, notes=[f"machine load: {os.getloadavg()}"])
    return 0 if all(figures["met"].values()) else 1


def measure_repeated(args: argparse.Namespace) -> Figures:
    """``--repeats`` measurements, each reported as it ends; the median run (:func:`median_run`)."""
    runs = []
    for i in range(args.repeats):
        if args.repeats > 1:
            print(f"-- run {i + 1} of {args.repeats} (load average {os.getloadavg()[0]:.2f})", flush=True)
        runs.append(measure(args))
        report(runs[-1])
    index, figures = median_run(runs)
    if len(runs) > 1:
        print(f"-- the median run, by the share of ticks missed: {index + 1} of {len(runs)}")
    return figures


def median_run(runs: list[Figures]) -> tuple[int, Figures]:
    """The index of the run whose share of ticks missed is the median of ``runs`` (the lower middle one of an
    even number), and its figures whole, with every run's headline figures beside them under ``runs``: one run's
    figures are consistent with each other, where medians taken figure by figure would mix runs."""
    ordered = sorted(range(len(runs)), key=lambda i: runs[i]["stack"]["deadline_miss_fraction"] or 0.0)
    index = ordered[(len(ordered) - 1) // 2]
    chosen = dict(runs[index])
    chosen["runs"] = [
        {"deadline_miss_fraction": f["stack"]["deadline_miss_fraction"],
         "real_time_factor": f["stack"]["real_time_factor"], "latency_p99_ms": f["stack"]["latency_ms"]["p99"],
         "ratios": f["ratios"], "met": f["met"]}
        for f in runs
    ]  # fmt: skip
    return index, chosen
