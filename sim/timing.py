"""The real-time loop's deadline bookkeeping: which ticks had their command in time, and how long each leg
command took from the state it answers to its arrival (pure; the caller supplies the wall-clock stamps).

A tick of the real-time loop meets its deadline when, by the end of the tick, a leg command that answers
the state published at the tick's start has arrived (its stamp is that state's stamp). An answer that came
before the tick's physics started acts in that tick; one that came after acts from the next tick on, and is
counted as acting a tick late (still on time). The sense → act latency of a leg command is its arrival's
wall time minus the wall time at which the state it answers left the sim (its messages built, just before
their first put), both on the sim's one monotonic clock.
"""

from __future__ import annotations

from collections import OrderedDict, deque
from dataclasses import dataclass
from typing import Final

PHYSICS_COST_GAIN: Final = 1 / 16
"""How much of each tick's physics cost its running estimate takes in (an exponential average over about 16
ticks): it follows the machine's load and the gait's contacts within a fraction of a second."""
LATENCY_WINDOW: Final = 15_000
"""Latency samples kept for the percentiles: a minute of leg commands at 250 Hz."""
PUBLISH_MEMORY: Final = 512
"""Published states whose wall time is kept, to match late answers: two seconds at 250 Hz."""


class PhysicsCost:
    """A running estimate of the wall time a tick's physics takes: its typical cost plus its typical deviation
    from that (exponential averages), so that the physics, started that long before the tick's end, ends in
    time on most ticks. A tick whose physics costs more ends late by the difference, and its state goes out that
    much after its tick's wall time; a rarer overrun is worth a wider window for the controller, since an answer
    that misses the physics' start acts a tick late. The first cost seeds the estimate."""

    def __init__(self) -> None:
        self.mean_ns = 0.0
        self.deviation_ns = 0.0
        self._seeded = False

    def update(self, cost_ns: int) -> None:
        """Take in one tick's physics cost (ns)."""
        if not self._seeded:
            self.mean_ns, self._seeded = float(cost_ns), True
            return
        error = cost_ns - self.mean_ns
        self.mean_ns += PHYSICS_COST_GAIN * error
        self.deviation_ns += PHYSICS_COST_GAIN * (abs(error) - self.deviation_ns)

    @property
    def expected_ns(self) -> int:
        """How long before the tick's end the physics should start (ns): the typical cost and deviation."""
        return round(self.mean_ns + self.deviation_ns)


@dataclass(frozen=True)
class TimingSnapshot:
    """The loop's deadline record so far: ticks counted, misses, answers that acted a tick late, and latency
    percentiles (ms; None before any)."""

    ticks: int
    deadline_misses: int
    acted_next_tick: int
    latency_samples: int
    latency_p50_ms: float | None
    latency_p90_ms: float | None
    latency_p99_ms: float | None
    latency_max_ms: float | None


def _percentile(ordered: list[float], q: float) -> float:
    """The ``q``-quantile (0..1) of sorted values, nearest rank."""
    return ordered[min(len(ordered) - 1, max(0, round(q * len(ordered)) - 1))]


class DeadlineLog:
    """Counts ticks and deadline misses, and keeps the latest leg-command latencies."""

    def __init__(self) -> None:
        self.ticks = 0
        self.deadline_misses = 0
        self.acted_next_tick = 0
        self._published_at_ns: OrderedDict[int, int] = OrderedDict()
        self._latencies_ms: deque[float] = deque(maxlen=LATENCY_WINDOW)

    def clear(self) -> None:
        """Forget everything (after a reset, when sim time starts again at zero)."""
        self.ticks = 0
        self.deadline_misses = 0
        self.acted_next_tick = 0
        self._published_at_ns.clear()
        self._latencies_ms.clear()

    def published(self, stamp_ns: int, wall_ns: int) -> None:
        """A state stamped ``stamp_ns`` went out at ``wall_ns``."""
        self._published_at_ns[stamp_ns] = wall_ns
        while len(self._published_at_ns) > PUBLISH_MEMORY:
            self._published_at_ns.popitem(last=False)

    def arrived(self, stamp_ns: int, wall_ns: int) -> None:
        """A leg command answering the state stamped ``stamp_ns`` arrived at ``wall_ns``."""
        sent_ns = self._published_at_ns.get(stamp_ns)
        if sent_ns is not None:
            self._latencies_ms.append((wall_ns - sent_ns) / 1e6)

    def tick(self, on_time: bool, acted_at_once: bool = True) -> None:
        """One real-time tick with a controller in the loop: it had its command in time, or not; an answer in time
        that came after the tick's physics had started did not act at once."""
        self.ticks += 1
        self.deadline_misses += 0 if on_time else 1
        self.acted_next_tick += 1 if on_time and not acted_at_once else 0

    def snapshot(self) -> TimingSnapshot:
        """The record so far."""
        ordered = sorted(self._latencies_ms)
        stats = [_percentile(ordered, q) for q in (0.5, 0.9, 0.99)] + [ordered[-1]] if ordered else [None] * 4
        return TimingSnapshot(self.ticks, self.deadline_misses, self.acted_next_tick, len(ordered), *stats)
