"""The sim loop: one thread owns the world; it pulls joint commands and takes control requests from a queue.

Modes (``mulebot.schemas.sim.SimMode``): ``realtime`` steps to the next publish boundary (4 physics steps at the
defaults), publishes, and sleeps on a :class:`.rate.RateLimiter` to the wall clock; ``free`` does the
same without sleeping; ``lockstep`` advances only on ``step`` requests. ``pause`` stops the physics in
any mode; ``step`` requests run while paused or in lock-step and are refused (``ok=False``) otherwise.

State is published whenever the step count reaches a multiple of ``publish_every``, and at the end of
every ``step`` request, before its reply. Joint commands come from ``pull_targets`` (every pending
command, oldest first), called at each publish boundary while running and before each control request,
so a lock-step client that sends commands and then a ``step`` gets them applied before that step.
In real time with ``sync_wait_s`` > 0, while a controller is in the loop (the newest leg command answers a
state at most :data:`SYNC_ACTIVE_NS` old), the loop waits after each tick's pacing for the leg command that
answers the state it last published (its stamp is that state's stamp: the gait stamps foot targets with the
base state's, IK the command with the targets'). The sense → act latency is then one tick whenever the
services keep up, not one or two depending on how the tick fell. ``sync_wait_s`` bounds the wait for a
controller that has stopped answering, in total: it is spent over consecutive ticks and refilled when a new
leg command arrives. So a service that stalls for less than that (on a loaded machine, tens of ms now and
then) only slows the sim's clock for that moment, where holding the stale joint targets jolted the walking
body; and a controller that is gone costs that much wall time once, after which the loop runs on at the
wall clock's pace (the watchdog's window is sim time). A wait that runs out counts in ``sync_misses``, and
the loop goes on without the command; a stop ends a wait at once (at shutdown the services often exit
before the sim).
``spawn_parcel`` drops a box parcel into the world (:func:`.scene.add_parcel`); tracked parcels go out on
``state/objects`` with the state, until the next reset removes them.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Future
from typing import Any, Final, Protocol

from mulebot.errors import MulebotError, ServiceError
from mulebot.schemas.sim import SimControlReply, SimControlRequest, SimMode
from mulebot.sim.rate import RateLimiter, RealTimeFactor
from mulebot.sim.readouts import SimState
from mulebot.sim.scene import add_parcel
from mulebot.sim.world import SimWorld

MAX_STEPS_PER_REQUEST: Final = 10_000
"""The most physics steps one ``step`` request may ask for (10 s of sim time at 1 kHz)."""
CONTROL_TIMEOUT_S: Final = 60.0
IDLE_POLL_S: Final = 0.05
"""How often an idle (paused or lock-step) loop looks at the stop event."""

Publish = Callable[[SimState, float], None]
"""Called with the state and the real-time factor at each publish point."""
PullTargets = Callable[[], Iterable[Mapping[str, float]]]
"""Returns the joint-target commands that arrived since the last call, oldest first."""
LegStamp = Callable[[], "int | None"]
"""The stamp (ns) of the newest leg command pulled so far; None before the first."""
SYNC_ACTIVE_NS: Final = 250_000_000
"""Leg commands count as flowing while the newest answers a state at most this old (the watchdog's window)."""
SYNC_POLL_S: Final = 0.0002


class Logger(Protocol):
    """The part of a logger the runner uses (``mulebot.bus.log.ServiceLogger`` fits)."""

    def info(self, msg: str, **fields: Any) -> None: ...
    def warning(self, msg: str, **fields: Any) -> None: ...


class SimRunner:
    """Runs a :class:`SimWorld` in one of the three modes; :meth:`run` is the loop, the rest is thread-safe.

    ``clock_ns`` and ``sleep_s`` are the wall clock that paces real time and bounds the sync wait; a test
    passes a clock that moves only when slept on, so the loop's timing does not depend on the machine's load.
    """

    def __init__(
        self,
        world: SimWorld,
        publish: Publish,
        pull_targets: PullTargets,
        log: Logger,
        mode: SimMode = "realtime",
        publish_every: int = 4,
        leg_stamp_ns: LegStamp | None = None,
        sync_wait_s: float = 0.0,
        clock_ns: Callable[[], int] = time.monotonic_ns,
        sleep_s: Callable[[float], None] = time.sleep,
    ) -> None:
        if publish_every < 1:
            raise MulebotError(f"publish_every must be at least 1, got {publish_every}")
        self.world = world
        self.publish = publish
        self.pull_targets = pull_targets
        self.log = log
        self.mode: SimMode = mode
        self.paused = False
        self.publish_every = publish_every
        self.leg_stamp_ns = leg_stamp_ns
        self.sync_wait_s = sync_wait_s
        self.sync_misses = 0
        self._wait_left_s = sync_wait_s
        self._leg_seen_ns: int | None = None
        self._clock_ns = clock_ns
        self._sleep_s = sleep_s
        self.rate = RateLimiter(publish_every * world.dt_ns, clock_ns, sleep_s)
        self.rtf = RealTimeFactor()
        self._queue: queue.Queue[tuple[SimControlRequest, Future[SimControlReply]]] = queue.Queue()
        self._closed = threading.Event()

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

    # --- the loop's thread -----------------------------------------------------------------------------

    def run(self, stop: threading.Event) -> None:
        """Loop until ``stop`` is set; then hold the safe stand. Pending requests are failed on the way out."""
        try:
            while not stop.is_set():
                if not self._running():
                    self._handle_queue(block=True)
                    continue
                self._handle_queue(block=False)
                self._apply_targets()
                if self._running():  # the queue may have paused it or switched it to lock-step
                    self._advance(self.publish_every - self.world.step_count % self.publish_every)
                    if self.mode == "realtime":
                        self._pace()
                        self._await_leg_command(stop)
        finally:
            self._closed.set()
            self.world.hold_safe_stand()
            self._fail_pending()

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
        for targets in self.pull_targets():
            try:
                self.world.set_joint_targets(targets)
            except MulebotError as exc:
                self.log.warning("joint command rejected", **exc.to_dict())

    def _pace(self) -> None:
        late_before = self.rate.late_ticks
        self.rate.sleep()
        if self.rate.late_ticks > late_before and self.rate.late_ticks in (1, 10, 100, 1000, 10000):
            self.log.warning("real time: behind the wall clock", late_ticks=self.rate.late_ticks,
                             slack_ms=self.rate.slack_ns / 1e6)  # fmt: skip

    def _await_leg_command(self, stop: threading.Event) -> None:
        if self.leg_stamp_ns is None or self.sync_wait_s <= 0.0:
            return
        published_ns = self.world.time_ns
        newest = self.leg_stamp_ns()
        if newest is None or published_ns - newest > SYNC_ACTIVE_NS:
            return  # no controller in the loop: nothing to wait for
        if newest != self._leg_seen_ns:  # a new command since the last tick: the controller is answering
            self._wait_left_s = self.sync_wait_s
        started_ns = self._clock_ns()
        while newest < published_ns:
            if stop.is_set():  # shutting down: the controller may already be gone, and nothing is missed
                return
            if (self._clock_ns() - started_ns) * 1e-9 >= self._wait_left_s:
                self._wait_left_s = 0.0
                self._leg_seen_ns = newest
                self.sync_misses += 1
                if self.sync_misses in (1, 10, 100, 1000, 10000):
                    self.log.warning("real time: no leg command within --sync-wait-ms of waiting; running on",
                                     misses=self.sync_misses, behind_ms=(published_ns - newest) / 1e6)  # fmt: skip
                return
            self._sleep_s(SYNC_POLL_S)
            self._apply_targets()
            newest = max(newest, self.leg_stamp_ns() or 0)
        self._wait_left_s = self.sync_wait_s  # it answered: a later stall gets the whole wait again
        self._leg_seen_ns = newest

    def _advance(self, steps: int) -> None:
        every = self.publish_every
        remaining = steps
        while remaining > 0:
            chunk = min(remaining, every - self.world.step_count % every)
            self.world.step(chunk)
            remaining -= chunk
            if self.world.step_count % every == 0:
                self._publish()
        if self.world.step_count % every:
            self._publish()

    def _publish(self) -> None:
        factor = self.rtf.update(self._clock_ns(), self.world.time_ns)
        self.publish(self.world.state(), factor)

    def _execute(self, request: SimControlRequest) -> SimControlReply:
        ok, message = True, ""
        if request.op == "reset":
            self.world.reset(request.base_position_m, request.base_yaw_rad, request.seed)
            self.rtf.clear()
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
        return self._reply(ok, message or self.mode)

    def _spawn_parcel(self, request: SimControlRequest) -> str:
        assert request.parcel_size_m and request.parcel_mass_kg and request.parcel_position_m  # schema-required
        name = f"parcel_{len(self.world.tracked_objects)}"
        parcel = add_parcel(self.world, request.parcel_size_m, request.parcel_mass_kg, request.parcel_position_m)
        self.world.track_object(name, parcel.body_id, parcel.size_m)
        self._publish()
        return f"spawned {name}"

    def _step_request(self, steps: int) -> tuple[bool, str]:
        if self.mode != "lockstep" and not self.paused:
            return False, f"step runs only while paused or in lockstep mode (mode is {self.mode})"
        if steps > MAX_STEPS_PER_REQUEST:
            return False, f"at most {MAX_STEPS_PER_REQUEST} steps per request, asked {steps}"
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
        )

    def _fail_pending(self) -> None:
        while True:
            try:
                _request, done = self._queue.get_nowait()
            except queue.Empty:
                return
            done.set_exception(ServiceError("the sim is stopping"))
