"""The sim loop's command sync in real time, on a real pybullet world: it waits for the leg command that
answers the state it last published, gives up after ``sync_wait_s``, and never waits without a controller."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest

from sim.pose import stand_leg_targets
from sim.readouts import SimState
from sim.runner import SimRunner
from sim.world import SimWorld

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
    newest_ns: int | None = None
    pulls: int = 0

    def on_publish(self, state: SimState, _factor: float) -> None:
        if self.published:
            self.answered_before_next.append(self.newest_ns == self.published[-1])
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


def _run(world: SimWorld, controller: _Controller, sync_wait_s: float, *, stamps: bool = True) -> SimRunner:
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
