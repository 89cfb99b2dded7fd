"""The sim loop: one thread owns the world; it pulls joint commands and takes control requests from a queue.

Modes (``mulebot.schemas.sim.SimMode``): ``realtime`` steps to the next publish boundary (4 physics steps at the
defaults), publishes, and sleeps on a :class:`.rate.RateLimiter` to the wall clock; ``free`` does the
same without sleeping; ``lockstep`` advances only on ``step`` requests. ``pause`` stops the physics in
any mode; ``step`` requests run while paused or in lock-step and are refused (``ok=False``) otherwise.

State is published whenever the step count reaches a multiple of ``publish_every``, and at the end of
every ``step`` request, before its reply. Joint commands come from ``pull_targets`` (every pending
command, oldest first), called at each publish boundary while running and before each control request,
so a lock-step client that sends commands and then a ``step`` gets them applied before that step.
In real time the loop keeps the wall clock's pace and never slows it for a controller, and it runs as a
robot's control loop does: it publishes each state at its tick's wall time (a sensor reports the world at
the moment it reads it), then waits, blocked on the leg feed, for the command that answers it until the
tick's physics must start to end on time on most ticks (the tick's end less the physics' expected cost,
:class:`.timing.PhysicsCost`, and a margin), applies the joint commands that have arrived, steps the
tick's physics and paces to its end. An answer that comes before the physics starts acts at once, as in
lock-step, and while the loop waits the physics leaves the sim's core (and the GIL) to the controller; one
that comes later acts from the next tick on. A tick whose answer has not come by its end is a deadline miss
(:mod:`.timing`), counted while a controller is in the loop (its newest leg command answers a state at most
:data:`SYNC_ACTIVE_NS` old); the watchdog still guards longer gaps. Each leg command's arrival is matched to
its state's publication for the sense → act latency. ``sync_wait_s`` > 0 trades real time for
repeatability: the loop then publishes each state as soon as it is stepped and waits, blocked on the leg
feed, for the command that answers it however long that takes, within the bound below, so the command always
acts at once; in lock-step, each ``step`` request first waits so for the answer to the state the last one
published, so a client that steps the sim over the bus gets the same run as the nodes in one process. The sync wait is
bounded in total: spent over consecutive ticks and refilled when a new leg command arrives, so a stalled
service only slows the sim's clock for that moment, and a controller that is gone costs that much wall time
once. A wait that runs out counts as a deadline miss; a stop ends a wait at once (at shutdown the services
often exit before the sim).
``spawn_parcel`` drops a box parcel into the world (:func:`.scene.add_parcel`); tracked parcels go out on
``state/objects`` with the state, until the next reset removes them; ``add_doorstep`` lays a static step
(:func:`.scene.add_doorstep`), also until the next reset.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Future
from dataclasses import asdict, dataclass
from typing import Any, Final, Protocol

from mulebot.errors import MulebotError, ServiceError
from mulebot.schemas.sim import SimControlReply, SimControlRequest, SimMode, SimTiming
from mulebot.sim.rate import RateLimiter, RealTimeFactor
from mulebot.sim.readouts import SimState
from mulebot.sim.scene import add_doorstep, add_parcel
from mulebot.sim.timing import DeadlineLog, PhysicsCost
from mulebot.sim.world import SimWorld

MAX_STEPS_PER_REQUEST: Final = 10_000
"""The most physics steps one ``step`` request may ask for (10 s of sim time at 1 kHz)."""
CONTROL_TIMEOUT_S: Final = 60.0
IDLE_POLL_S: Final = 0.05
"""How often an idle (paused or lock-step) loop looks at the stop event."""

Publish = Callable[[SimState, float], int | None]
"""Called with the state and the real-time factor at each publish point; returns the time on the loop's clock
at which the state left (its messages built, before the first put), or None for the time of the call."""
Targets = tuple[Mapping[str, float], Mapping[str, float] | None]
"""One joint command's targets (rad; grippers m) and the velocities to carry some of them on with (or None)."""
PullTargets = Callable[[int], Iterable[Targets]]
"""The joint targets to apply at a sim time (ns): every command received since the last call, in order."""
"""Returns the joint-target commands that arrived since the last call, oldest first."""
SYNC_ACTIVE_NS: Final = 250_000_000
"""Leg commands count as flowing while the newest answers a state at most this old (the watchdog's window)."""
PHYSICS_MARGIN_NS: Final = 300_000
"""Real time: the physics starts this much earlier than its expected cost alone asks
(:class:`.timing.PhysicsCost`), for the wake-up that starts it and the pacing after it."""


class LegFeed(Protocol):
    """The leg-command stream as the loop sees it (the sim node's inbox; a test's controller)."""

    def newest_stamp_ns(self) -> int | None:
        """The stamp of the newest leg command that has arrived (pulled or not); None before the first."""
        ...

    def wait_for_stamp(self, stamp_ns: int, timeout_s: float, stop: threading.Event) -> bool:
        """Block until a leg command stamped at least ``stamp_ns`` has arrived (True), ``timeout_s`` has passed or
        ``stop`` is set (False)."""
        ...

    def arrivals(self) -> list[tuple[int, int]]:
        """(stamp ns, arrival wall ns on the loop's clock) of each leg command that arrived since the last call."""
        ...

    def restart(self) -> None:
        """Forget every leg command so far: the sim was reset, and they answer states of the time before."""
        ...


class WallClock(Protocol):
    """The wall clock that paces real time; a test passes one that moves only when slept on."""

    def monotonic_ns(self) -> int: ...
    def sleep(self, seconds: float) -> None: ...


class SystemClock:
    """The process's monotonic clock."""

    def monotonic_ns(self) -> int:
        return time.monotonic_ns()

    def sleep(self, seconds: float) -> None:
        time.sleep(seconds)


@dataclass(frozen=True)
class RunnerConfig:
    """How the loop runs: its mode, physics steps per published state, and the sync wait (s; 0: real time)."""

    mode: SimMode = "realtime"
    publish_every: int = 4
    sync_wait_s: float = 0.0

    def __post_init__(self) -> None:
        if self.publish_every < 1:
            raise MulebotError(f"publish_every must be at least 1, got {self.publish_every}")
        if not math.isfinite(self.sync_wait_s) or self.sync_wait_s < 0.0:
            raise MulebotError(f"sync_wait_s must be finite and non-negative, got {self.sync_wait_s}")


@dataclass(frozen=True)
class SimIO:
    """What the loop talks to: the state publisher, the joint-command source, the leg feed (None: no
    controller is known, so no deadline is kept), and what to tell, on the loop's thread, when the loop starts
    or stops pacing to the wall clock (the real-time mode against the others; the sim node runs the thread
    under the real-time policy only then, :func:`mulebot.bus.priority.pace_this_thread`)."""

    publish: Publish
    pull_targets: PullTargets
    legs: LegFeed | None = None
    on_pacing: Callable[[bool], None] | None = None


class Logger(Protocol):
    """The part of a logger the runner uses (``mulebot.bus.log.ServiceLogger`` fits)."""

    def info(self, msg: str, **fields: Any) -> None: ...
    def warning(self, msg: str, **fields: Any) -> None: ...


class SimRunner:
    """Runs a :class:`SimWorld` in one of the three modes; :meth:`run` is the loop, the rest is thread-safe.

    ``clock`` paces real time, bounds the sync wait and times the latencies; a test passes one that moves only
    when slept on, so the loop's outcome does not depend on the machine's load.
    """

    def __init__(
        self,
        world: SimWorld,
        io: SimIO,
        log: Logger,
        config: RunnerConfig = RunnerConfig(),
        clock: WallClock | None = None,
    ) -> None:
        self.world = world
        self.io = io
        self.log = log
        self.mode: SimMode = config.mode
        self.paused = False
        self.publish_every = config.publish_every
        self.sync_wait_s = config.sync_wait_s
        self.clock: WallClock = clock or SystemClock()
        self.deadlines = DeadlineLog()
        self._wait_left_s = config.sync_wait_s
        self._leg_seen_ns: int | None = None
        self._published_ns: int | None = None
        self._physics_cost = PhysicsCost()
        self.rate = RateLimiter(self.publish_every * world.dt_ns, self.clock.monotonic_ns, self.clock.sleep)
        self.rtf = RealTimeFactor()
        self._queue: queue.Queue[tuple[SimControlRequest, Future[SimControlReply]]] = queue.Queue()
        self._closed = threading.Event()
        self._stop = threading.Event()
        """The loop's stop event, which ends any wait at once."""

    # --- any thread ------------------------------------------------------------------------------------

    def control(self, request: SimControlRequest, timeout_s: float = CONTROL_TIMEOUT_S) -> SimControlReply:
        """Queue a control request and wait for the loop to carry it out; its typed errors are raised here."""
        if self._closed.is_set():
            raise ServiceError("the sim is stopping")
        done: Future[SimControlReply] = Future()
        self._queue.put((request, done))
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                return done.result(IDLE_POLL_S)
            except TimeoutError:
                if self._closed.is_set() and not done.done():  # queued after the loop's last look at the queue
                    raise ServiceError("the sim is stopping") from None
        raise ServiceError(f"the sim loop did not answer {request.op!r} within {timeout_s} s")

    # --- driven from one thread instead of run() (the in-process lock-step chain) ----------------------

    def execute(self, request: SimControlRequest) -> SimControlReply:
        """Carry out ``request`` now, on the calling thread, which must be the only one driving this runner."""
        self._apply_targets()
        return self._execute(request)

    def tick(self) -> None:
        """Apply the commands received, then step to the next publication and publish, on the calling thread."""
        self._apply_targets()
        self._advance(self.publish_every - self.world.step_count % self.publish_every)

    # --- the loop's thread -----------------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Loop until ``stop`` is set; then hold the safe stand. Pending requests are failed on the way out."""
        self._stop = stop
        pacing: bool | None = None
        try:
            while not stop.is_set():
                if self.io.on_pacing is not None and pacing != (self.mode == "realtime"):
                    pacing = self.mode == "realtime"
                    self.io.on_pacing(pacing)
                if not self._running():
                    self._handle_queue(block=True)
                    continue
                self._handle_queue(block=False)
                self._apply_targets()
                if not self._running():  # the queue paused it or switched it to lock-step
                    continue
                steps = self.publish_every - self.world.step_count % self.publish_every
                if self.mode == "realtime" and self.sync_wait_s <= 0.0:
                    self._real_time_tick(steps, stop)
                else:
                    self._advance(steps)
                    if self.mode == "realtime":  # with a sync wait: the state just published is answered now
                        self._pace()
                        self._keep_deadline(self._published_ns, stop)
        finally:
            self._closed.set()
            self.world.hold_safe_stand()
            self._fail_pending()

    def _real_time_tick(self, steps: int, stop: threading.Event) -> None:
        """Wait for the answer to the last state until the physics must start, apply the commands, step, pace to
        the tick's end, publish, and count the tick on time or late."""
        answered_ns = self._published_ns  # the state the controller has this tick to answer
        at_once = self._await_in_tick(answered_ns, stop)
        self._apply_targets()
        started_ns = self.clock.monotonic_ns()
        self._advance(steps, publish_last=False)
        self._physics_cost.update(self.clock.monotonic_ns() - started_ns)
        self._pace()
        self._publish()
        self._keep_deadline(answered_ns, stop, at_once)

    def _running(self) -> bool:
        return self.mode != "lockstep" and not self.paused

    def _handle_queue(self, block: bool) -> None:
        try:
            request, done = self._queue.get(timeout=IDLE_POLL_S) if block else self._queue.get_nowait()
        except queue.Empty:
            return
        while True:
            self._apply_targets()
            try:
                done.set_result(self._execute(request))
            except MulebotError as exc:
                done.set_exception(exc)
            except BaseException as exc:
                done.set_exception(ServiceError(f"the sim loop failed: {type(exc).__name__}: {exc}"))
                raise
            try:
                request, done = self._queue.get_nowait()
            except queue.Empty:
                return

    def _apply_targets(self) -> None:
        for targets, velocities in self.io.pull_targets(self.world.time_ns):
            try:
                self.world.set_joint_targets(targets, velocities)
            except MulebotError as exc:
                self.log.warning("joint command rejected", **exc.to_dict())

    def _pace(self) -> None:
        late_before = self.rate.late_ticks
        self.rate.sleep()
        if self.rate.late_ticks > late_before and self.rate.late_ticks in (1, 10, 100, 1000, 10000):
            self.log.warning("real time: behind the wall clock", late_ticks=self.rate.late_ticks,
                             slack_ms=self.rate.slack_ns / 1e6)  # fmt: skip

    def _await_in_tick(self, published_ns: int | None, stop: threading.Event) -> bool:
        """Real time: wait for the answer to the state stamped ``published_ns`` until the tick's physics must
        start; True when it has come, so that it acts in this tick."""
        legs = self.io.legs
        if legs is None or published_ns is None:
            return False
        newest = legs.newest_stamp_ns()
        if newest is None or published_ns - newest > SYNC_ACTIVE_NS:
            return False  # no controller in the loop: nothing to wait for
        if newest >= published_ns:
            return True
        start_by_ns = self.rate.next_tick_ns - self._physics_cost.expected_ns - PHYSICS_MARGIN_NS
        left_ns = start_by_ns - self.clock.monotonic_ns()
        return left_ns > 0 and legs.wait_for_stamp(published_ns, left_ns * 1e-9, stop)

    def _keep_deadline(self, published_ns: int | None, stop: threading.Event, at_once: bool = True) -> None:
        """Count this tick on time or late: has the answer to the state stamped ``published_ns`` come? An answer on
        time that was not there ``at_once`` (when the tick's physics started) acted a tick late."""
        legs = self.io.legs
        if legs is None or published_ns is None:
            return
        newest = legs.newest_stamp_ns()
        self._log_arrivals(legs)
        if newest is None or published_ns - newest > SYNC_ACTIVE_NS:
            return  # no controller in the loop: no deadline to keep
        if newest != self._leg_seen_ns:  # a new command since the last tick: the controller is answering
            self._wait_left_s = self.sync_wait_s
        self._leg_seen_ns = newest
        on_time = newest >= published_ns or self._wait(legs, published_ns, stop)
        if stop.is_set():
            return  # shutting down: the controller may already be gone, and nothing is missed
        self._log_arrivals(legs)
        self.deadlines.tick(on_time, at_once)
        if not on_time and self.deadlines.deadline_misses in (1, 10, 100, 1000, 10000):
            self.log.warning("real time: a tick without its leg command", misses=self.deadlines.deadline_misses,
                             ticks=self.deadlines.ticks, behind_ms=(published_ns - newest) / 1e6)  # fmt: skip

    def _wait(self, legs: LegFeed, published_ns: int, stop: threading.Event) -> bool:
        """Wait (within what is left of the sync wait) for the command that answers the last state."""
        if self._wait_left_s <= 0.0:
            return False
        started_ns = self.clock.monotonic_ns()
        arrived = legs.wait_for_stamp(published_ns, self._wait_left_s, stop)
        if arrived:
            self._wait_left_s = self.sync_wait_s  # it answered: a later stall gets the whole wait again
            self._leg_seen_ns = legs.newest_stamp_ns()
        else:
            self._wait_left_s = max(0.0, self._wait_left_s - (self.clock.monotonic_ns() - started_ns) * 1e-9)
        return arrived

    def _await_answer(self) -> None:
        """Lock-step with a sync wait: wait for the leg command that answers the last published state, then
        apply the commands; a deadline miss if it does not come within what is left of the wait."""
        legs = self.io.legs
        published_ns = self._published_ns
        if legs is None or self.sync_wait_s <= 0.0 or published_ns is None:
            return
        newest = legs.newest_stamp_ns()
        on_time = (newest is not None and newest >= published_ns) or self._wait(legs, published_ns, self._stop)
        self._log_arrivals(legs)
        self.deadlines.tick(on_time)
        self._apply_targets()

    def _log_arrivals(self, legs: LegFeed) -> None:
        for stamp_ns, wall_ns in legs.arrivals():
            self.deadlines.arrived(stamp_ns, wall_ns)

    def _advance(self, steps: int, publish_last: bool = True) -> None:
        """Step ``steps`` physics steps, publishing at each publish boundary and at the end; the end's
        publication is the caller's when not ``publish_last``."""
        every = self.publish_every
        remaining = steps
        while remaining > 0:
            chunk = min(remaining, every - self.world.step_count % every)
            self.world.step(chunk)
            remaining -= chunk
            if self.world.step_count % every == 0 and (remaining > 0 or publish_last):
                self._publish()
        if self.world.step_count % every and publish_last:
            self._publish()

    def _publish(self) -> None:
        self._published_ns = self.world.time_ns
        now_ns = self.clock.monotonic_ns()
        factor = self.rtf.update(now_ns, self.world.time_ns)
        left_ns = self.io.publish(self.world.state(), factor)
        self.deadlines.published(self.world.time_ns, now_ns if left_ns is None else left_ns)

    def _execute(self, request: SimControlRequest) -> SimControlReply:
        ok, message = True, ""
        if request.op == "reset":
            self.world.reset(request.base_position_m, request.base_yaw_rad, request.seed)
            if self.io.legs is not None:
                self.io.legs.restart()
            self.rtf.clear()
            self.deadlines.clear()
            self._publish()
            message = "reset"
        elif request.op in ("pause", "resume"):
            self.paused = request.op == "pause"
            self.rate.reset()
            message = "paused" if self.paused else "running"
        elif request.op == "set_mode":
            assert request.mode is not None  # the schema requires it for set_mode
            self.mode = request.mode
            self.rate.reset()
            message = f"mode {self.mode}"
        elif request.op == "step":
            ok, message = self._step_request(request.steps or 1)
        elif request.op == "spawn_parcel":
            message = self._spawn_parcel(request)
        elif request.op == "add_doorstep":
            assert request.step_height_m is not None and request.step_edge_x_m is not None  # schema-required
            add_doorstep(self.world, request.step_height_m, request.step_edge_x_m)
            message = f"doorstep {request.step_height_m:.3f} m high from x = {request.step_edge_x_m:.3f} m"
        return self._reply(ok, message or self.mode)

    def _spawn_parcel(self, request: SimControlRequest) -> str:
        assert request.parcel_size_m and request.parcel_mass_kg and request.parcel_position_m  # schema-required
        name = f"parcel_{len(self.world.tracked_objects)}"
        parcel = add_parcel(
            self.world,
            request.parcel_size_m,
            request.parcel_mass_kg,
            request.parcel_position_m,
            request.parcel_yaw_rad or 0.0,
        )
        self.world.track_object(name, parcel.body_id, parcel.size_m)
        self._publish()
        return f"spawned {name}"

    def _step_request(self, steps: int) -> tuple[bool, str]:
        if self.mode != "lockstep" and not self.paused:
            return False, f"step runs only while paused or in lockstep mode (mode is {self.mode})"
        if steps > MAX_STEPS_PER_REQUEST:
            return False, f"at most {MAX_STEPS_PER_REQUEST} steps per request, asked {steps}"
        if self.mode == "lockstep":
            self._await_answer()
        self._advance(steps)
        return True, f"stepped {steps}"

    def _reply(self, ok: bool, message: str) -> SimControlReply:
        return SimControlReply(
            ok=ok,
            mode=self.mode,
            paused=self.paused,
            step=self.world.step_count,
            stamp_ns=self.world.time_ns,
            holding_stand=self.world.holding_stand,
            message=message,
            timing=SimTiming(sync_wait=self.sync_wait_s > 0.0, **asdict(self.deadlines.snapshot())),
        )

    def _fail_pending(self) -> None:
        while True:
            try:
                _request, done = self._queue.get_nowait()
            except queue.Empty:
                return
            done.set_exception(ServiceError("the sim is stopping"))
