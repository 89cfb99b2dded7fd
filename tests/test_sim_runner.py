"""The sim loop's command sync in real time, on a real pybullet world: it waits for the leg command that
answers the state it last published, gives up once ``sync_wait_s`` is spent without a new command (and
then waits no more until one comes), and never waits without a controller.

The loop runs on a :class:`FakeClock` that moves only when the loop sleeps, and the controllers answer by
that clock, so every outcome here is the same on an idle machine and on a loaded one."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import pytest

from mulebot.robot.pose import stand_leg_targets
from mulebot.sim.readouts import SimState
from mulebot.sim.runner import SimRunner
from mulebot.sim.world import SimWorld
from tests.fake_clock import FakeClock

pytestmark = pytest.mark.sim

TICKS = 25
JOIN_S = 30.0


class _QuietLog:
    def info(self, msg: str, **fields: object) -> None:
        """Drop it."""

    def warning(self, msg: str, **fields: object) -> None:
        """Drop it."""


@dataclass
class _Controller:
    """Answers the first state on the first pull after it (so the loop knows a controller is there), then each
    later state only on the ``answer_on``-th pull after it (``None``: never again)."""

    answer_on: int | None
    published: list[int] = field(default_factory=list)
    answered_before_next: list[bool] = field(default_factory=list)
    pulls_per_tick: list[int] = field(default_factory=list)
    newest_ns: int | None = None
    pulls: int = 0

    def on_publish(self, state: SimState, _factor: float) -> None:
        if self.published:
            self.answered_before_next.append(self.newest_ns == self.published[-1])
            self.pulls_per_tick.append(self.pulls)
        self.published.append(state.clock.stamp_ns)
        self.pulls = 0

    def pull(self) -> list[dict[str, float]]:
        if not self.published:
            return []
        self.pulls += 1
        first = self.newest_ns is None
        if first or (self.answer_on is not None and self.pulls == self.answer_on):
            self.newest_ns = self.published[-1]
            return [stand_leg_targets()]
        return []


@pytest.fixture
def world() -> Iterator[SimWorld]:
    with SimWorld() as w:
        yield w


class _Answerer(Protocol):
    published: list[Any]
    newest_ns: int | None

    def on_publish(self, state: SimState, _factor: float) -> None: ...
    def pull(self) -> list[dict[str, float]]: ...


def _run(
    world: SimWorld, controller: _Answerer, sync_wait_s: float, *, stamps: bool = True, clock: FakeClock | None = None
) -> SimRunner:
    clock = clock or FakeClock()
    stop = threading.Event()

    def publish(state: SimState, factor: float) -> None:
        controller.on_publish(state, factor)
        if len(controller.published) >= TICKS:
            stop.set()

    runner = SimRunner(
        world,
        publish,
        controller.pull,
        _QuietLog(),
        mode="realtime",
        leg_stamp_ns=(lambda: controller.newest_ns) if stamps else None,
        sync_wait_s=sync_wait_s,
        clock_ns=clock.clock_ns,
        sleep_s=clock.sleep,
    )
    thread = threading.Thread(target=runner.run, args=(stop,))
    thread.start()
    thread.join(JOIN_S)
    stop.set()
    assert not thread.is_alive()
    return runner


def test_waits_for_the_command_that_answers_the_last_state(world: SimWorld) -> None:
    """With sync, every state is answered before the next step although the answer comes on the 3rd pull."""
    controller = _Controller(answer_on=3)
    runner = _run(world, controller, sync_wait_s=5.0)
    assert runner.sync_misses == 0
    assert len(controller.answered_before_next) >= TICKS - 1 and all(controller.answered_before_next)


def test_without_sync_the_late_answers_miss_their_tick(world: SimWorld) -> None:
    """The same controller without sync: the loop pulls once a tick, so after the first every answer misses."""
    controller = _Controller(answer_on=3)
    _run(world, controller, sync_wait_s=0.0)
    assert controller.answered_before_next[0] and not any(controller.answered_before_next[1:])


def test_a_controller_that_stops_answering_counts_misses_and_the_loop_goes_on(world: SimWorld) -> None:
    """A leg stream stuck at an old (but recent) stamp: each tick's wait runs out, counted, and it keeps going."""
    controller = _Controller(answer_on=None)
    runner = _run(world, controller, sync_wait_s=0.001)
    assert len(controller.published) >= TICKS
    assert runner.sync_misses >= TICKS - 2


def test_no_leg_stamps_means_no_wait(world: SimWorld) -> None:
    """Without a leg-stamp source (no controller known) the loop never waits or counts a miss."""
    controller = _Controller(answer_on=3)
    runner = _run(world, controller, sync_wait_s=5.0, stamps=False)
    assert runner.sync_misses == 0 and len(controller.published) >= TICKS


def test_a_stopped_controller_costs_the_wait_once_then_the_loop_runs_on(world: SimWorld) -> None:
    """A leg stream that stops: the first tick spends the whole wait (many polls), every later tick misses at
    once (the one pull of its loop turn), so a controller that is gone does not slow the sim down for good."""
    controller = _Controller(answer_on=None)
    runner = _run(world, controller, sync_wait_s=0.05)
    waited = [n for n in controller.pulls_per_tick if n > 2]
    assert len(waited) == 1 and waited[0] > 20  # 50 ms of 0.2 ms polls
    assert controller.pulls_per_tick.index(waited[0]) <= 1
    assert runner.sync_misses >= TICKS - 2


@dataclass
class _SlowController:
    """Answers each state ``delay_s`` of (fake) wall time after it was published, as a service would (the newest
    state that old, if it is newer than the last answer), except the states whose index is in ``silent``."""

    clock: FakeClock
    delay_s: float
    silent: range
    published: list[tuple[int, float]] = field(default_factory=list)
    answered_before_next: list[bool] = field(default_factory=list)
    newest_ns: int | None = None

    def on_publish(self, state: SimState, _factor: float) -> None:
        if self.published:
            self.answered_before_next.append(self.newest_ns == self.published[-1][0])
        self.published.append((state.clock.stamp_ns, self.clock.now_ns * 1e-9))

    def pull(self) -> list[dict[str, float]]:
        now = self.clock.now_ns * 1e-9
        due = [i for i, (_, t) in enumerate(self.published) if now - t >= self.delay_s and i not in self.silent]
        if not due or (self.newest_ns is not None and self.published[due[-1]][0] <= self.newest_ns):
            return []
        self.newest_ns = self.published[due[-1]][0]
        return [stand_leg_targets()]


def test_after_a_stall_that_outlasts_the_wait_the_sync_comes_back(world: SimWorld) -> None:
    """A service that answers 6 ms after each state (later than a 4 ms tick) is silent for states 5-9, longer
    than the 0.2 s wait: those miss, and once it answers again every state is answered before the next step."""
    clock = FakeClock()
    controller = _SlowController(clock, 0.006, range(5, 10))
    runner = _run(world, controller, sync_wait_s=0.2, clock=clock)
    answered = controller.answered_before_next
    assert len(answered) >= TICKS - 1
    assert all(answered[2:5]) and not any(answered[5:10])  # the first two: before the loop knew a controller
    assert all(answered[13:])
    assert 5 <= runner.sync_misses <= 8


def test_a_stop_ends_a_wait_at_once_and_counts_no_miss(world: SimWorld) -> None:
    """A controller that stops answering while the wait is long (60 s): a stop during that wait ends the loop
    at once (it does not sit out the wait), with no miss counted; the loop then holds the safe stand. This one
    runs on the real clock: the stop comes from this thread while the loop waits."""
    controller = _Controller(answer_on=None)
    stop = threading.Event()
    runner = SimRunner(
        world, controller.on_publish, controller.pull, _QuietLog(), mode="realtime",
        leg_stamp_ns=lambda: controller.newest_ns, sync_wait_s=60.0,
    )  # fmt: skip
    thread = threading.Thread(target=runner.run, args=(stop,))
    thread.start()
    for _ in range(500):  # bounded: until the loop is in its wait (two states out: it answered the first only)
        if len(controller.published) >= 2:
            break
        thread.join(0.01)
    stop.set()
    thread.join(JOIN_S)
    assert not thread.is_alive()
    assert len(controller.published) == 2 and runner.sync_misses == 0
