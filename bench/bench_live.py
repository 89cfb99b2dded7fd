"""What watching costs: the same real-time walk through ``mulebot up``, with and without ``mulebot live`` and
``mulebot console`` each serving a connected client, in alternating windows of one run.

One ``mulebot up`` (its router and every service the catalog starts with it) trots at ``--speed`` commanded by
this process (``cmd/gait`` trot, ``cmd/velocity`` every 0.1 s) for the whole run. The windows alternate, their
order flipped each repeat (anchor, live, live, anchor, ...) so that a slow drift of the machine's load falls on
both cases alike:

- **anchor**: the stack alone;
- **live**: the stack, ``mulebot live`` with a WebSocket client subscribed to every channel it advertises, and
  ``mulebot console`` with a viser WebSocket client connected; both clients read everything they are sent (an
  unwatched bridge or console parses nothing, so costs less). The two are started for the window and stopped
  after it; their start-up is outside it.

Each window measures every process's CPU time (psutil, user + system) per second of sim time (the ``clock``
stamps), so a sim slowed by a busy machine does not count as a cheaper walk. The figure: the medians over the
repeats of the live windows' total CPU over the anchor windows' (all processes, the stack's own share of the
extra traffic included), less one. The bar (issue #18): at most 0.15.

The clients read and drop: no browser renders the console's scene (software WebGL would take a core of its own
and slow the sim under test), so what is measured is the two servers' side of being watched.

Results: ``bench/results/live.json`` (:mod:`bench.results`).

``python -m bench live [--repeats N] [--seconds S] [--speed V] [--results FILE]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import psutil
import viser
import websockets.sync.client
import zenoh
from websockets.exceptions import ConnectionClosed
from websockets.typing import Subprotocol

from bench.bench_realtime import (
    READY_S,
    STACK_SERVICES,
    Traffic,
    _cpu_s,
    _drive,
    _wait_listening,
)
from bench.results import REALTIME, Run, add_results_flags
from mulebot.bus import client_config, free_loopback_endpoint, wait_token
from mulebot.schemas.commands import GaitCommand
from mulebot.schemas.registry import CMD_GAIT, STATE_BASE, key_for
from mulebot.schemas.state import BaseState
from mulebot.services.supervisor.children import stop_process

ROOT = Path(__file__).resolve().parent.parent
ROBOT = "mule1"
WARMUP_S = 3.0
"""Wall seconds between a window's set-up (the clients subscribed) and its measurement."""
BAR = 0.15
"""Issue #18: the bridge and the console together add at most 15 % CPU to a running walk."""
FOXGLOVE_SUBPROTOCOL = Subprotocol("foxglove.sdk.v1")
VISER_SUBPROTOCOL = Subprotocol(f"viser-v{viser.__version__}")
"""viser accepts only a client of its own version."""
CASES = ("anchor", "live")
UP_SERVICES = tuple(s for s in STACK_SERVICES if s != "recorder")
Figures = dict[str, Any]


# --- the watching clients -----------------------------------------------------------------------------------


class Drain:
    """A WebSocket client that reads every frame it is sent, on a thread, until closed; counts frames and bytes."""

    def __init__(self, ws: websockets.sync.client.ClientConnection) -> None:
        self.ws = ws
        self.frames = 0
        self.bytes = 0
        self._thread = threading.Thread(target=self._read, daemon=True)

    def start(self) -> Drain:
        self._thread.start()
        return self

    def _read(self) -> None:
        try:
            for message in self.ws:
                self.frames += 1
                self.bytes += len(message)
        except ConnectionClosed:
            pass

    def close(self) -> None:
        self.ws.close()
        self._thread.join(10.0)


def foxglove_watcher(url: str) -> Drain:
    """Connected to ``mulebot live`` and subscribed to every channel of its first advertisement."""
    ws = websockets.sync.client.connect(url, subprotocols=[FOXGLOVE_SUBPROTOCOL], max_size=None)
    deadline = time.monotonic() + READY_S
    while time.monotonic() < deadline:
        message = ws.recv(timeout=READY_S)
        if isinstance(message, str) and json.loads(message).get("op") == "advertise":
            channels = json.loads(message)["channels"]
            subscriptions = [{"id": i, "channelId": c["id"]} for i, c in enumerate(channels)]
            ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            return Drain(ws).start()
    raise TimeoutError(f"{url} advertised no channels within {READY_S} s")


def viser_watcher(url: str) -> Drain:
    """Connected to ``mulebot console`` as a viser client of the server's version."""
    ws_url = url.replace("http://", "ws://", 1)
    return Drain(websockets.sync.client.connect(ws_url, subprotocols=[VISER_SUBPROTOCOL], max_size=None)).start()


def _first_line(out: IO[bytes], prefix: str, process: subprocess.Popen[bytes]) -> str:
    """The URL on the first stdout line that starts with ``prefix`` (viser prints its own banner first)."""
    for _ in range(100):
        line = out.readline().decode()
        if line.startswith(prefix):
            return line.split()[2]
        if not line:
            break
    raise RuntimeError(f"{prefix.strip()} did not start (exit {process.poll()})")


@contextmanager
def watched(endpoint: str) -> Iterator[dict[str, int]]:
    """``mulebot live`` and ``mulebot console`` on free ports, each with its watching client; their pids."""
    base = [sys.executable, "-m", "mulebot.cli"]
    flags = ["--connect", endpoint, "--robot", ROBOT, "--log-level", "warning"]
    console_port = free_loopback_endpoint().rsplit(":", 1)[1]
    with ExitStack() as stack:
        bridge = subprocess.Popen([*base, "live", *flags, "--port", "0"], cwd=ROOT, stdout=subprocess.PIPE)
        stack.callback(stop_process, bridge)
        console = subprocess.Popen([*base, "console", *flags, "--port", console_port], cwd=ROOT, stdout=subprocess.PIPE)
        stack.callback(stop_process, console)
        assert bridge.stdout is not None and console.stdout is not None
        fox = foxglove_watcher(_first_line(bridge.stdout, "mulebot live: ", bridge))
        stack.callback(fox.close)
        vis = viser_watcher(_first_line(console.stdout, "mulebot console: ", console))
        stack.callback(vis.close)
        yield {"live": bridge.pid, "console": console.pid}
        if not fox.frames or not vis.frames:
            raise RuntimeError(f"a watching client read nothing (foxglove {fox.frames}, viser {vis.frames} frames)")


# --- the windows ------------------------------------------------------------------------------------------


def _base(session: zenoh.Session) -> BaseState:
    """The next ``state/base`` sample."""
    got: list[BaseState] = []
    seen = threading.Event()

    def on(sample: zenoh.Sample) -> None:
        if not got:
            got.append(BaseState.model_validate_json(sample.payload.to_bytes()))
            seen.set()

    subscriber = session.declare_subscriber(key_for(STATE_BASE, robot=ROBOT), on)
    try:
        if not seen.wait(READY_S):
            raise TimeoutError("no state/base")
        return got[0]
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]


def window(session: zenoh.Session, traffic: Traffic, pids: dict[str, int], seconds: float) -> Figures:
    """Each process's CPU seconds per sim second over ``seconds`` of wall time, with the walk's progress."""
    before_base = _base(session)
    traffic.clear()
    cpu_before, started = _cpu_s(pids), time.monotonic()
    time.sleep(seconds)
    cpu_after, wall_s = _cpu_s(pids), time.monotonic() - started
    clock = list(traffic.clock)
    after_base = _base(session)
    sim_s = (clock[-1][1] - clock[0][1]) / 1e9
    cpu = {name: (cpu_after[name] - cpu_before[name]) / sim_s for name in sorted(pids)}
    dx, dy = (after_base.position_m[i] - before_base.position_m[i] for i in (0, 1))
    return {
        "wall_s": round(wall_s, 2),
        "sim_s": round(sim_s, 3),
        "real_time_factor": round(sim_s / (clock[-1][0] - clock[0][0]), 4),
        "walked_m": round((dx * dx + dy * dy) ** 0.5, 3),
        "base_height_m": round(after_base.position_m[2], 3),
        "cpu_s_per_sim_s": {name: round(value, 4) for name, value in cpu.items()},
        "total_cpu_s_per_sim_s": round(sum(cpu.values()), 4),
        "load_avg_1m": round(os.getloadavg()[0], 2),
    }


def stack_pids(up: subprocess.Popen[bytes]) -> dict[str, int]:
    """The router's pid (``mulebot up``) and each service's (its children, by their module)."""
    pids = {"router (mulebot up)": up.pid}
    for child in psutil.Process(up.pid).children():
        module = next((w for w in child.cmdline() if w.startswith("mulebot.services.")), "")
        pids[module.rsplit(".", 1)[-1]] = child.pid
    return pids


def measure(args: argparse.Namespace) -> Figures:
    """The walk, then ``--repeats`` pairs of windows in flipped alternating order; every window's figures."""
    endpoint = free_loopback_endpoint()
    command = [sys.executable, "-m", "mulebot.cli", "up", "--listen", endpoint, "--log-level", "warning"]
    up = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL)
    windows: dict[str, list[Figures]] = {case: [] for case in CASES}
    drive = threading.Event()
    try:
        _wait_listening(endpoint, READY_S)
        with zenoh.open(client_config([endpoint], READY_S)) as session:
            for service in UP_SERVICES:
                wait_token(session, f"mulebot/{ROBOT}/alive/{service}", READY_S)
            session.put(key_for(CMD_GAIT, robot=ROBOT), GaitCommand(stamp_ns=0, gait="trot").model_dump_json())
            threading.Thread(target=_drive, args=(session, args.speed, drive), daemon=True).start()
            traffic = Traffic(session)
            try:
                walk = Walk(endpoint, session, traffic, stack_pids(up))
                time.sleep(WARMUP_S)
                for repeat in range(args.repeats):
                    for case in CASES if repeat % 2 == 0 else CASES[::-1]:
                        windows[case].append(walk.window(case, args.seconds))
                        print(f"{repeat + 1}/{args.repeats} {case:6s} {_line(windows[case][-1])}", flush=True)
            finally:
                traffic.close()
    finally:
        drive.set()
        stop_process(up)
    return summarise(windows)


@dataclass(frozen=True)
class Walk:
    """The running walk: this process's session on its router, the clock samples, the stack's pids."""

    endpoint: str
    session: zenoh.Session
    traffic: Traffic
    pids: dict[str, int]

    def window(self, case: str, seconds: float) -> Figures:
        """One window of ``case``: for ``live``, the two servers and their clients started before it, stopped
        after it."""
        with ExitStack() as stack:
            extra = stack.enter_context(watched(self.endpoint)) if case == "live" else {}
            time.sleep(WARMUP_S)
            return window(self.session, self.traffic, {**self.pids, **extra}, seconds)


def _line(figures: Figures) -> str:
    cpu = figures["cpu_s_per_sim_s"]
    extra = "".join(f"  {name} {cpu[name]:.3f}" for name in ("live", "console") if name in cpu)
    return (
        f"total {figures['total_cpu_s_per_sim_s']:.3f} CPU s / sim s{extra}  real-time factor "
        f"{figures['real_time_factor']:.3f}  walked {figures['walked_m']:.2f} m  load {figures['load_avg_1m']:.1f}"
    )


def summarise(windows: dict[str, list[Figures]]) -> Figures:
    """Medians of each case, the added fraction of the medians and of each repeat's pair, and the verdict."""
    median = {
        case: {
            "total_cpu_s_per_sim_s": round(statistics.median(w["total_cpu_s_per_sim_s"] for w in ws), 4),
            "real_time_factor": round(statistics.median(w["real_time_factor"] for w in ws), 4),
            "cpu_s_per_sim_s": {
                name: round(statistics.median(w["cpu_s_per_sim_s"][name] for w in ws), 4)
                for name in ws[0]["cpu_s_per_sim_s"]
            },
        }
        for case, ws in windows.items()
    }
    anchor = median["anchor"]["total_cpu_s_per_sim_s"]
    live = median["live"]
    added = live["total_cpu_s_per_sim_s"] / anchor - 1.0
    paired = [
        b["total_cpu_s_per_sim_s"] / a["total_cpu_s_per_sim_s"] - 1.0
        for a, b in zip(windows["anchor"], windows["live"], strict=True)
    ]
    servers = live["cpu_s_per_sim_s"]["live"] + live["cpu_s_per_sim_s"]["console"]
    return {
        "repeats": len(windows["anchor"]),
        "median": median,
        "added_fraction": round(added, 4),
        "added_fraction_paired": [round(x, 4) for x in paired],
        "servers_over_anchor": round(servers / anchor, 4),
        "bar_added_fraction": BAR,
        "met": added <= BAR,
        "windows": windows,
    }


def report(figures: Figures) -> None:
    """The medians and the verdict on stdout."""
    median = figures["median"]
    print(f"medians over {figures['repeats']} repeats, CPU s per sim s:")
    anchor, live = median["anchor"], median["live"]
    print(f"{'process':24s} {'anchor':>8s} {'live':>8s}")
    for name, value in live["cpu_s_per_sim_s"].items():
        base = anchor["cpu_s_per_sim_s"].get(name)
        print(f"{name:24s} {'-' if base is None else f'{base:.3f}':>8s} {value:8.3f}")
    print(f"{'total':24s} {anchor['total_cpu_s_per_sim_s']:8.3f} {live['total_cpu_s_per_sim_s']:8.3f}")
    verdict = "met" if figures["met"] else "NOT met"
    added = 100 * figures["added_fraction"]
    print(f"added by the bridge and the console: {added:.1f} % (bar {100 * BAR:.0f} %): {verdict}")
    print(f"the two servers' own CPU / anchor: {100 * figures['servers_over_anchor']:.1f} %")


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench live", description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="pairs of windows (default 5)")
    parser.add_argument("--seconds", type=float, default=20.0, help="wall seconds of each window (default 20)")
    parser.add_argument("--speed", type=float, default=0.2, help="commanded trot speed, m/s (default 0.2)")
    add_results_flags(parser, "live")
    args = parser.parse_args(argv)
    run = Run("live", list(argv or []), args)
    figures = measure(args)
    report(figures)
    run.write(figures, pacing=REALTIME)
    return 0 if figures["met"] else 1
