"""The sim loop's deadlines in real time, on a real pybullet world: it never waits for a controller unless
asked, counts each tick whose leg command is late, times each command against the state it answers, and
with a sync wait waits for the late ones, within a bound that is spent over consecutive ticks.

The loop runs on a :class:`FakeClock` that moves only when the loop sleeps or waits, and the controllers
answer by that clock, so every outcome here is the same on an idle machine and on a loaded one."""

from __future__ import annotations

import itertools
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest

from mulebot.robot.pose import stand_leg_targets
from mulebot.sim.readouts import SimState
from mulebot.sim.runner import RunnerConfig, SimIO, SimRunner, Targets
from mulebot.sim.timing import PhysicsCost
from mulebot.sim.world import SimWorld
from tests.fake_clock import FakeClock

pytestmark = pytest.mark.sim

TICKS = 25
JOIN_S = 30.0
TICK_NS = 4_000_000


class _QuietLog:
    def info(self, msg: str, **fields: object) -> None:
        """Drop it."""

    def warning(self, msg: str, **fields: object) -> None:
        """Drop it."""


@dataclass
class _Controller:
    """A controller on the fake clock: it answers each state ``delay_ns`` after it was published, except the
    states whose index is in ``silent`` (None: it answers only the first state, then never again)."""

    clock: FakeClock
    delay_ns: int | None
    silent: range = range(0)
    published: list[tuple[int, int]] = field(default_factory=list)  # (stamp, wall ns)
    answered_before_next: list[bool] = field(default_factory=list)
    applied: list[tuple[int, int]] = field(default_factory=list)  # (answered stamp, sim ns it was applied at)
    _answered: list[tuple[int, int]] = field(default_factory=list)  # (stamp, arrival ns), arrived or due
    _reported: int = 0
    _applied: int = 0

    def on_publish(self, state: SimState, _factor: float) -> None:
        if self.published:
            self.answered_before_next.append(self._newest_arrived() == self.published[-1][0])
        index = len(self.published)
        self.published.append((state.clock.stamp_ns, self.clock.now_ns))
        if index == 0:
            self._answered.append((state.clock.stamp_ns, self.clock.now_ns))
        elif self.delay_ns is not None and index not in self.silent:
            self._answered.append((state.clock.stamp_ns, self.clock.now_ns + self.delay_ns))

    def _arrived(self) -> list[tuple[int, int]]:
        return [a for a in self._answered if a[1] <= self.clock.now_ns]

    def _newest_arrived(self) -> int | None:
        arrived = self._arrived()
        return arrived[-1][0] if arrived else None

    def pull(self, now_ns: int) -> list[Targets]:
        arrived = self._arrived()
        fresh, self._applied = arrived[self._applied :], len(arrived)
        self.applied += [(stamp, now_ns) for stamp, _wall in fresh]
        return [(stand_leg_targets(), None)] * len(fresh)

    # the LegFeed
    def newest_stamp_ns(self) -> int | None:
        return self._newest_arrived()

    def wait_for_stamp(self, stamp_ns: int, timeout_s: float, stop: threading.Event) -> bool:
        due = [t for s, t in self._answered if s >= stamp_ns]
        limit_ns = self.clock.now_ns + round(timeout_s * 1e9)
        if due and due[0] <= limit_ns:
            self.clock.now_ns = max(self.clock.now_ns, due[0])
            return True
        self.clock.now_ns = limit_ns
        return False

    def arrivals(self) -> list[tuple[int, int]]:
        arrived = self._arrived()
        fresh, self._reported = arrived[self._reported :], len(arrived)
        return fresh

    def restart(self) -> None:
        self._answered, self._applied, self._reported = [], 0, 0


def _nothing(_now_ns: int) -> list[Targets]:
    """No joint commands."""
    return []


@pytest.fixture
def world() -> Iterator[SimWorld]:
    with SimWorld() as w:
        yield w


def _run(world: SimWorld, controller: _Controller | None, clock: FakeClock, sync_wait_s: float = 0.0) -> SimRunner:
    stop = threading.Event()
    published = [0]

    def publish(state: SimState, factor: float) -> None:
        published[0] += 1
        if controller is not None:
            controller.on_publish(state, factor)
        if published[0] >= TICKS:
            stop.set()

    io = SimIO(publish, controller.pull if controller else _nothing, controller)
    runner = SimRunner(world, io, _QuietLog(), RunnerConfig(sync_wait_s=sync_wait_s), clock)
    thread = threading.Thread(target=runner.run, args=(stop,))
    thread.start()
    thread.join(JOIN_S)
    stop.set()
    assert not thread.is_alive()
    return runner


def test_in_real_time_the_loop_never_waits_and_counts_late_commands(world: SimWorld) -> None:
    """A controller that answers 6 ms after each state (later than the 4 ms tick): without a sync wait the loop
    keeps the wall clock's pace, and every tick after the first misses its deadline, each latency 6 ms."""
    clock = FakeClock()
    controller = _Controller(clock, delay_ns=6_000_000)
    runner = _run(world, controller, clock)
    assert clock.now_ns == pytest.approx((TICKS - 1) * TICK_NS, abs=TICK_NS)  # paced, never held back
    timing = runner.deadlines.snapshot()
    assert timing.ticks >= TICKS - 2 and timing.deadline_misses == timing.ticks - 1
    assert timing.latency_p50_ms == pytest.approx(6.0) and timing.latency_max_ms == pytest.approx(6.0)


def test_a_controller_within_the_tick_meets_every_deadline_and_acts_at_once(world: SimWorld) -> None:
    """Answers 2 ms after each state arrive before the tick's physics starts: no miss, latency 2 ms, and each
    answer is applied at the sim time of the state it answers (it acts in that tick, as in lock-step), not a
    tick later."""
    clock = FakeClock()
    controller = _Controller(clock, delay_ns=2_000_000)
    runner = _run(world, controller, clock)
    timing = runner.deadlines.snapshot()
    assert timing.ticks >= TICKS - 2 and timing.deadline_misses == 0 and timing.acted_next_tick == 0
    assert timing.latency_p99_ms == pytest.approx(2.0)
    assert all(controller.answered_before_next[1:])
    assert len(controller.applied) >= TICKS - 2
    assert all(applied_ns == stamp for stamp, applied_ns in controller.applied)


def test_a_controller_has_the_whole_tick_whatever_the_physics_costs(
    world: SimWorld, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The physics takes 3 ms of each 4 ms tick on the wall clock and the controller answers 2 ms after each
    state: each state goes out at its tick's wall time, and the loop stops waiting for the answer in time for
    the physics to end by the tick's end, so every state goes out on time and every answer comes within its
    tick (it would not if the state went out when stepped, with only the 1 ms of the tick's rest to go); each
    answer came after its tick's physics had started, so it acts a tick late."""
    clock = FakeClock()
    step = world.step

    def slow_step(n: int = 1) -> None:
        step(n)
        clock.now_ns += n * 750_000

    monkeypatch.setattr(world, "step", slow_step)
    controller = _Controller(clock, delay_ns=2_000_000)
    runner = _run(world, controller, clock)
    published_ns = [wall for _stamp, wall in controller.published]
    assert [b - a for a, b in itertools.pairwise(published_ns[1:])] == [TICK_NS] * (TICKS - 2)
    timing = runner.deadlines.snapshot()
    assert timing.ticks >= TICKS - 2 and timing.deadline_misses == 0
    assert timing.acted_next_tick == timing.ticks - 1  # all but the first state's, which the controller answers at once
    assert timing.latency_p99_ms == pytest.approx(2.0)
    assert all(applied_ns == stamp + TICK_NS for stamp, applied_ns in controller.applied[1:])


def test_with_a_sync_wait_the_loop_waits_for_the_late_command(world: SimWorld) -> None:
    """The same 6 ms controller with a 5 s sync wait: every state is answered before the next step, no miss,
    and the clock runs slower than the ticks (2 ms of wait each)."""
    clock = FakeClock()
    controller = _Controller(clock, delay_ns=6_000_000)
    runner = _run(world, controller, clock, sync_wait_s=5.0)
    assert runner.deadlines.snapshot().deadline_misses == 0
    assert all(controller.answered_before_next)
    assert clock.now_ns >= (TICKS - 2) * 6_000_000


def test_no_leg_feed_means_no_deadline(world: SimWorld) -> None:
    """Without a leg feed (no controller known) the loop keeps no deadline and counts no tick."""
    clock = FakeClock()
    runner = _run(world, None, clock, sync_wait_s=5.0)
    assert runner.deadlines.snapshot().ticks == 0


def test_a_stopped_controller_costs_the_wait_once_then_the_loop_runs_on(world: SimWorld) -> None:
    """A controller that answers only the first state: the first late tick spends the whole 50 ms wait, every
    later tick misses at once, so a controller that is gone does not slow the sim down for good."""
    clock = FakeClock()
    controller = _Controller(clock, delay_ns=None)
    runner = _run(world, controller, clock, sync_wait_s=0.05)
    assert clock.now_ns == pytest.approx((TICKS - 1) * TICK_NS + 50_000_000, abs=TICK_NS)
    timing = runner.deadlines.snapshot()
    assert timing.deadline_misses == timing.ticks - 1 >= TICKS - 3  # all but the first state's


def test_after_a_stall_that_outlasts_the_wait_the_sync_comes_back(world: SimWorld) -> None:
    """A service that answers 6 ms after each state is silent for states 5-9, longer than the 0.2 s wait: those
    miss, and so does state 10 (the wait is refilled only once the service has answered again); from then on
    every state is answered before the next step."""
    clock = FakeClock()
    controller = _Controller(clock, delay_ns=6_000_000, silent=range(5, 10))
    runner = _run(world, controller, clock, sync_wait_s=0.2)
    answered = controller.answered_before_next
    assert len(answered) >= TICKS - 1
    assert all(answered[:5]) and not any(answered[5:11])
    assert all(answered[11:])
    assert runner.deadlines.snapshot().deadline_misses == 6


class _StuckFeed:
    """A leg feed on the real clock whose command never comes: its wait blocks on the stop event."""

    def __init__(self) -> None:
        self.waiting = threading.Event()

    def newest_stamp_ns(self) -> int | None:
        return 0

    def wait_for_stamp(self, stamp_ns: int, timeout_s: float, stop: threading.Event) -> bool:
        self.waiting.set()
        stop.wait(timeout_s)
        return False

    def arrivals(self) -> list[tuple[int, int]]:
        return []

    def restart(self) -> None:
        pass


def test_a_stop_ends_a_wait_at_once_and_counts_no_miss(world: SimWorld) -> None:
    """A controller that stopped answering while the wait is long (60 s): a stop during that wait ends the loop
    at once (it does not sit out the wait), with no miss counted. This one
    runs on the real clock: the stop comes from this thread while the loop waits."""
    feed = _StuckFeed()
    stop = threading.Event()
    runner = SimRunner(world, SimIO(lambda _s, _f: None, _nothing, feed), _QuietLog(), RunnerConfig(sync_wait_s=60.0))
    thread = threading.Thread(target=runner.run, args=(stop,))
    thread.start()
    assert feed.waiting.wait(JOIN_S)
    stop.set()
    thread.join(JOIN_S)
    assert not thread.is_alive()
    assert runner.deadlines.snapshot().deadline_misses == 0


def test_the_physics_cost_estimate_follows_the_typical_cost_and_its_spread() -> None:
    """Seeded by the first cost; a steady cost is expected exactly; a cost that alternates between 1 and 2 ms is
    expected at its mean plus its spread (1.5 + 0.5 ms); after a step up it follows within a second."""
    steady = PhysicsCost()
    for _ in range(50):
        steady.update(1_000_000)
    assert steady.expected_ns == 1_000_000
    spread = PhysicsCost()
    for k in range(400):
        spread.update(1_000_000 if k % 2 else 2_000_000)
    assert spread.expected_ns == pytest.approx(2_000_000, rel=0.05)
    for _ in range(250):  # a second of ticks
        spread.update(3_000_000)
    assert spread.expected_ns == pytest.approx(3_000_000, rel=0.01)
