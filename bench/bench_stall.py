"""Stalls: the trot on the in-process chain with its leg commands held back on their way to the sim.

The in-process chain (the sim, gait and IK nodes on the in-memory bus, as ``python -m bench walk``) stands for
1 s, then trots at ``--speed`` for ``--duration`` s of sim time, on a bus that holds every ``cmd/joints/legs``
command back (:class:`HeldLegsBus`): ``late`` ticks always (a steady latency), and in the stall cases, every
``every`` s of sim time, for ``stall`` ms more (a controller the machine stopped), after which the held
commands go out at once, in order, as a stalled process's do. The anchor is the same trot with nothing held
back, in the same run. Printed: for each case whether the robot fell and when, its largest tilt, and the
distance it made against the anchor's.

The chain is lock-step and deterministic: one run is the measurement. Results: ``bench/results/stall.json``.

``python -m bench stall [--speed M_S] [--duration S] [--results FILE]``
"""

from __future__ import annotations

import argparse
import sys
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from bench.results import LOCKSTEP_IN_PROCESS, Run, add_results_flags
from mulebot.apps.simloop import chain_stack, run_chain
from mulebot.bus.local import LocalBus
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.registry import CMD_JOINTS, STATE_BASE, key_for
from mulebot.services.analysis.summary import WalkAnalyzer
from mulebot.services.gait.planner import Command

STAND_S = 1.0
TICK_S = 0.004
"""One state of the sim (250 Hz): the unit of the hold."""
LEGS_KEY = key_for(CMD_JOINTS["legs"], robot=DEFAULT_ROBOT)
BASE_KEY = key_for(STATE_BASE, robot=DEFAULT_ROBOT)
"""The keys of the chain's robot (:func:`mulebot.apps.simloop.chain_stack`)."""


@dataclass(frozen=True)
class Case:
    """How the leg commands are held back: ``late_ticks`` always, and every ``stall_every_s`` of sim time (0:
    never) for ``stall_ms`` more."""

    late_ticks: int
    stall_ms: float = 0.0
    stall_every_s: float = 0.0

    @property
    def name(self) -> str:
        late = f"{self.late_ticks} tick{'s' if self.late_ticks != 1 else ''} late"
        return late if not self.stall_ms else f"{late}, {self.stall_ms:g} ms stall every {self.stall_every_s:g} s"


CASES = (
    Case(1),
    Case(2),
    Case(3),
    Case(6),
    Case(10),
    *(Case(2, ms, every) for ms in (100.0, 200.0, 300.0, 400.0) for every in (1.7, 2.3)),
)
"""The anchor is ``Case(0)``. A steady latency of one to ten ticks (an answer that misses its tick's physics
acts one tick after the state; compose's containers were about two late at the median), then stalls as long
as the slowest leg commands seen in compose, at two periods so that they fall on different phases of the
stride."""


class HeldLegsBus(LocalBus):
    """The in-memory bus with the leg commands held back. A ``state/base`` put starts a tick; a leg command put
    in tick ``n`` goes out at the start of tick ``n + late_ticks`` or later, never during a stall (the
    ``stall_ticks`` ticks from each multiple of ``stall_every_ticks``), and the held ones go in the order they
    came. Everything else is delivered as on a :class:`LocalBus`."""

    def __init__(self, late_ticks: int, stall_ticks: int = 0, stall_every_ticks: int = 0) -> None:
        super().__init__()
        self.late_ticks, self.stall_ticks, self.stall_every_ticks = late_ticks, stall_ticks, stall_every_ticks
        self.ticks = 0
        self._held: deque[tuple[int, str, bytes | str]] = deque()

    def stalled(self) -> bool:
        """Whether this tick is in a stall."""
        every = self.stall_every_ticks
        return every > 0 and self.ticks >= every and self.ticks % every < self.stall_ticks

    def put(self, key: str, payload: bytes | str, encoding: Any = None) -> None:
        if key == LEGS_KEY:
            self._held.append((self.ticks + self.late_ticks, key, payload))
            return
        if key == BASE_KEY:
            self.ticks += 1
            while self._held and self._held[0][0] <= self.ticks and not self.stalled():
                _, held_key, held = self._held.popleft()
                super().put(held_key, held)
        super().put(key, payload, encoding)


def trot(case: Case, speed_m_s: float, duration_s: float) -> dict[str, Any]:
    """One trot with the leg commands held as ``case`` says: fell or not, when, tilt and distance."""
    stall_ticks = round(case.stall_ms / 1000.0 / TICK_S)
    bus = HeldLegsBus(case.late_ticks, stall_ticks, round(case.stall_every_s / TICK_S))
    analyzer = WalkAnalyzer(start_s=STAND_S)
    walk = Command(gait="trot", vx_m_s=speed_m_s)
    with chain_stack(bus=bus) as stack:
        for key, message, stamp in run_chain(
            stack, lambda t: walk if t >= STAND_S else Command(), STAND_S + duration_s
        ):
            analyzer.feed(key, message, stamp)
    summary = analyzer.summary()
    return {
        "name": case.name,
        "late_ticks": case.late_ticks,
        "stall_ms": case.stall_ms,
        "stall_every_s": case.stall_every_s,
        "fell": summary.fell,
        "fall_time_s": summary.fall_time_s,
        "distance_m": summary.distance_m,
        "max_tilt_rad": max(summary.max_roll_rad, summary.max_pitch_rad),
    }


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bench stall", description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=0.2, help="trot speed, m/s (default 0.2, compose-test's)")
    parser.add_argument("--duration", type=float, default=20.0, help="sim seconds of trot per case (default 20)")
    add_results_flags(parser, "stall")
    return parser


def _line(r: dict[str, Any], anchor_m: float) -> str:
    fell = f"FELL at {r['fall_time_s']:.1f} s" if r["fell"] else "stood"
    ratio = r["distance_m"] / anchor_m if anchor_m > 0 else 0.0
    return f"  {r['name']:<40} {fell:<16} tilt {r['max_tilt_rad']:.2f} rad  {r['distance_m']:.2f} m ({ratio:.2f}×)"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the anchor and every case, print them and write the results file; exit 0 (a measurement)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    run = Run("stall", argv, args)
    anchor = trot(Case(0), args.speed, args.duration)
    print(f"stall: trot {args.speed:g} m/s for {args.duration:g} s of sim time, the in-process chain (lock-step)")
    print(_line(anchor, anchor["distance_m"]) + "   <- the anchor")
    cases = []
    for case in CASES:
        result = trot(case, args.speed, args.duration)
        result["distance_over_anchor"] = result["distance_m"] / anchor["distance_m"] if anchor["distance_m"] else 0.0
        cases.append(result)
        print(_line(result, anchor["distance_m"]), flush=True)
    figures = {"speed_m_s": args.speed, "duration_s": args.duration, "tick_s": TICK_S, "anchor": anchor, "cases": cases}
    run.write(figures, pacing=LOCKSTEP_IN_PROCESS)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
