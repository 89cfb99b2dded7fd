"""The handle a service gets: its session, robot, logger, stop event, keys, publishers, subscribers and clock.

Every entity a service declares goes through the context (:meth:`ServiceContext.publisher`,
:meth:`~ServiceContext.subscribe`, :meth:`~ServiceContext.declare_subscriber`,
:meth:`~ServiceContext.declare_queryable`, :meth:`~ServiceContext.declare_token`), which undeclares it at close
and records it in :attr:`ServiceContext.declarations`: the record that :mod:`mulebot.bus.declarations` checks
against the topology.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any, Generic, TypeVar, overload

import zenoh
from pydantic import BaseModel, ValidationError

from mulebot.bus.clock import ServiceClock
from mulebot.bus.declarations import Declaration, Role
from mulebot.bus.log import ServiceLogger
from mulebot.errors import ServiceError
from mulebot.schemas.registry import CLOCK, key_for
from mulebot.schemas.state import SimClock

M = TypeVar("M", bound=BaseModel)

JSON = zenoh.Encoding.APPLICATION_JSON
BLOCKING_SEGMENTS = ("/cmd/", "/state/")
"""Keys with these segments are published with congestion control BLOCK: a lost command or state sample is
a wrong robot, and a fast burst with DROP loses samples. Other keys (clock, viz) DROP, so a slow subscriber
cannot stall the publisher."""

CALLBACK_DRAIN_S = 5.0
"""At close, how long to wait for subscriber callbacks still running before their publishers are undeclared
(one blocked longer is not waited for)."""

LOGGED_REPEATS = 10
"""Invalid samples of one key logged one by one before logging only every ``LOG_EVERY``-th."""
LOG_EVERY = 1000


STAMP_PREFIX = b'{"stamp_ns":'
"""How every stamped message's JSON starts as pydantic writes it (``stamp_ns`` is each model's first field)."""


def leading_stamp_ns(payload: bytes) -> int | None:
    """The stamp of a JSON message that starts with its ``stamp_ns`` field, read without decoding the rest;
    None for any other payload (it is then decoded, and judged, in full)."""
    if not payload.startswith(STAMP_PREFIX):
        return None
    end = payload.find(b",", len(STAMP_PREFIX))
    try:
        return int(payload[len(STAMP_PREFIX) : end if end > 0 else -1])
    except ValueError:
        return None


def should_log(count: int) -> bool:
    """True for the first ``LOGGED_REPEATS`` occurrences of a problem, then every ``LOG_EVERY``-th."""
    return count <= LOGGED_REPEATS or count % LOG_EVERY == 0


class Latest(Generic[M]):
    """The latest sample of a stream, kept by Zenoh in a ring of one on its receiving thread (no Python thread
    wakes for an arrival), decoded when read, at most once per sample (thread-safe)."""

    def __init__(self, subscriber: Any, decode: Callable[[zenoh.Sample], M | None]) -> None:
        self._subscriber = subscriber
        self._decode = decode
        self._lock = threading.Lock()
        self._value: M | None = None

    def get(self) -> M | None:
        """The latest valid message, or None before the first (an invalid latest sample keeps the one before)."""
        self.take()
        return self._value

    def take(self) -> M | None:
        """The valid message that came since the last read, if one did (else None)."""
        with self._lock:
            newest = None
            while (sample := self._subscriber.try_recv()) is not None:
                newest = sample
            decoded = None if newest is None else self._decode(newest)
            if decoded is not None:
                self._value = decoded
            return decoded


QUEUED_CAPACITY = 64
"""How many samples a :class:`Queued` keeps for its next drain; the oldest go first. A FIFO channel would stop
the link's receiving when full, and with it every other sample on that link."""


class Queued(Generic[M]):
    """The samples of a stream in arrival order, queued by Zenoh itself on its receiving thread (no Python thread
    wakes for one) and validated when drained, on the draining thread."""

    def __init__(self, subscriber: Any, decode: Callable[[zenoh.Sample], M | None]) -> None:
        self._subscriber = subscriber
        self._decode = decode

    def drain(self) -> list[M]:
        """The valid messages that came since the last drain, oldest first (invalid ones are logged and counted)."""
        out: list[M] = []
        while (sample := self._subscriber.try_recv()) is not None:
            message = self._decode(sample)
            if message is not None:
                out.append(message)
        return out


class ServiceContext:
    """Everything a service's setup and callbacks use; built by :func:`mulebot.bus.run_service`."""

    def __init__(self, session: zenoh.Session, service: str, robot: str, log: ServiceLogger) -> None:
        self.session = session
        self.service = service
        self.robot = robot
        self.log = log
        self.stop = threading.Event()
        self.exit_code = 0
        self.clock = ServiceClock()
        self.counters: Counter[str] = Counter()
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._running_callbacks = 0
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._by_key: dict[str, zenoh.Publisher] = {}  # the key as callers pass it (pattern or concrete)
        self._declared: list[Any] = []
        self._declarations: list[Declaration] = []
        self._closed = False
        self._sim_clock: Latest[SimClock] | None = None
        self._clock_lock = threading.Lock()

    def key(self, pattern: str, **params: str) -> str:
        """The concrete key of a registered ``pattern`` for this robot (``mulebot.schemas.registry.key_for``)."""
        return key_for(pattern, robot=self.robot, **params)

    def resolve(self, key: str) -> str:
        """A pattern with placeholders filled in for this robot; a concrete key unchanged."""
        return self.key(key) if "<" in key else key

    def count(self, name: str) -> int:
        """Add one to counter ``name`` and return its new value (thread-safe)."""
        with self._lock:
            self.counters[name] += 1
            return self.counters[name]

    def keep(self, declared: Any) -> Any:
        """Hold a subscriber, queryable or token until :meth:`close`, then undeclare it; returns it."""
        with self._lock:
            self._declared.append(declared)
        return declared

    @property
    def declarations(self) -> tuple[Declaration, ...]:
        """Every subscriber, publisher, queryable and liveliness token declared so far, in declaration order."""
        with self._lock:
            return tuple(self._declarations)

    def _record(self, role: Role, key_expr: str) -> None:
        with self._lock:
            self._declarations.append(Declaration(role, key_expr))

    def publisher(self, key: str, congestion_control: zenoh.CongestionControl | None = None) -> zenoh.Publisher:
        """The (cached) JSON publisher of ``key``: by default BLOCK for cmd/ and state/ keys, else DROP.

        ``congestion_control`` overrides that rule (the replay BLOCKs on every key); asking again for a cached
        key with another one raises :class:`ServiceError`. Also raises once :meth:`close` has begun: a callback
        still running then must not declare on a session that is being closed (zenoh-python refused that with
        "Already mutably borrowed").
        """
        concrete = self.resolve(key)
        with self._lock:
            if self._closed:
                raise ServiceError(f"{self.service}: closing, no publisher for {concrete}", key=concrete)
            cached = self._publishers.get(concrete)
            if cached is None:
                if congestion_control is None:
                    block = any(s in concrete for s in BLOCKING_SEGMENTS)
                    congestion_control = zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP
                cached = self.session.declare_publisher(concrete, encoding=JSON, congestion_control=congestion_control)
                self._publishers[concrete] = cached
                self._declarations.append(Declaration("publisher", concrete))
            elif congestion_control is not None and cached.congestion_control != congestion_control:
                raise ServiceError(
                    f"{self.service}: {concrete} is published with {cached.congestion_control}",
                    key=concrete,
                    asked=str(congestion_control),
                )
            self._by_key[key] = cached
            return cached

    def _cached(self, key: str) -> zenoh.Publisher:
        """The publisher of ``key`` as the caller spells it: a dict look-up once declared (no lock, no key
        formatting per message; a dict read is atomic), else :meth:`publisher`."""
        cached = self._by_key.get(key)
        return self.publisher(key) if cached is None else cached

    def publish(self, key: str, message: BaseModel) -> None:
        """Put ``message`` as JSON on ``key`` (a pattern or a concrete key).

        The JSON is pydantic's serializer's bytes, the same as ``model_dump_json()`` without its decode to
        ``str`` (and Zenoh's encode back). Once :meth:`close` has begun the message is dropped and counted
        (``dropped_closing``), not raised: subscriber callbacks still in flight during shutdown publish too.
        """
        try:
            self._cached(key).put(type(message).__pydantic_serializer__.to_json(message))
        except Exception:  # zenoh's own errors on an undeclared publisher or a closing session, and ours
            if not self._closed:
                raise
            self.count("dropped_closing")

    def publish_all(self, messages: Sequence[tuple[str, BaseModel]]) -> int:
        """Put each ``(key, message)`` as :meth:`publish` does, every one serialised before the first put, so the
        puts go out back to back: a subscriber of several of them wakes once for the lot, and a wake-up, not a
        message, is most of what a sample costs its receiver. Returns ``time.monotonic_ns()`` just before the
        first put: when the burst left."""
        payloads = [(key, type(message).__pydantic_serializer__.to_json(message)) for key, message in messages]
        left_ns = time.monotonic_ns()
        try:
            for key, payload in payloads:
                self._cached(key).put(payload)
        except Exception:  # as in publish
            if not self._closed:
                raise
            self.count("dropped_closing")
        return left_ns

    def matched(self, key: str) -> bool:
        """True while some subscriber matches the publisher of ``key`` (declared here on first use).

        A service that derives a stream nobody takes skips the work: ``matching_status`` is Zenoh's own view,
        kept current by the router, and reading it costs far less than a put.
        """
        try:
            status: Any = self._cached(key).matching_status  # typed bool by the stub; a MatchingStatus, always truthy
        except Exception:  # ours once closing, or zenoh's on an undeclared publisher: nobody is served then
            if not self._closed:
                raise
            return False
        return bool(status.matching)

    def on_matching(self, key: str, callback: Callable[[bool], None]) -> None:
        """Call ``callback(matching)`` each time the publisher of ``key`` gains its first matching subscriber or
        loses its last (e.g. to send a late subscriber the state it would otherwise wait for); kept until close."""
        listener = self._cached(key).declare_matching_listener(lambda status: callback(bool(status.matching)))
        self.keep(listener)

    def _decode(self, concrete: str, model: type[M], sample: zenoh.Sample) -> M | None:
        """``sample`` validated as ``model``, or None when invalid (logged and counted as ``invalid:<key>``)."""
        return self._decode_bytes(concrete, model, sample.payload.to_bytes(), sample)

    def _decode_bytes(self, concrete: str, model: type[M], payload: bytes, sample: zenoh.Sample) -> M | None:
        try:
            return model.model_validate_json(payload)
        except ValidationError as exc:
            n = self.count(f"invalid:{concrete}")
            if should_log(n):
                errors = exc.errors(include_url=False, include_input=False, include_context=False)
                self.log.warning(
                    "invalid sample", key=str(sample.key_expr), model=model.__name__, count=n, errors=errors[:3]
                )
            return None

    def subscribe(
        self,
        key: str,
        model: type[M],
        callback: Callable[[M], None],
        when: Callable[[], bool] | None = None,
        wants: Callable[[int], bool] | None = None,
    ) -> zenoh.Subscriber[None]:
        """Call ``callback`` with each sample on ``key`` validated as ``model``, on a Python thread that Zenoh
        keeps for this subscription (the callbacks of two subscriptions run in either order, whatever the order
        their samples came in; :meth:`subscribe_in_order` keeps it).

        Two filters drop a sample before it is validated, for a service that uses only some of a stream:
        ``when()`` false (e.g. ``lambda: ctx.matched(OUT)``: nobody takes what the callback would make of it),
        and ``wants(stamp_ns)`` false for the stamp read from the payload's head (:func:`leading_stamp_ns`;
        e.g. not yet due at the output's rate). ``wants`` must not change state: it is a pre-filter, and a
        payload whose stamp cannot be read that way reaches ``callback`` unfiltered, which still decides.
        An invalid sample, or an exception in ``callback``, is logged and counted (``invalid:<key>``,
        ``callback_error:<key>``), never raised into Zenoh.
        """
        concrete = self.resolve(key)
        return self.declare_subscriber(concrete, self._on_sample(concrete, model, callback, when, wants))

    def subscribe_in_order(self, key: str, model: type[M], callback: Callable[[M], None]) -> zenoh.Subscriber[None]:
        """As :meth:`subscribe` without its filters, the callback run on the Zenoh thread that received the
        sample: the samples of one link reach their callbacks in the order they came, whichever subscription
        of this kind they are for. It is for order, not speed: Python then takes the GIL from a thread of
        Zenoh's own, which costs no less than waking a thread of its own. Only for a callback that is short and
        never waits on the bus: that link's receiving waits while it runs."""
        concrete = self.resolve(key)
        on_sample = self._on_sample(concrete, model, callback, None, None)
        return self.declare_subscriber(concrete, zenoh.handlers.Callback(on_sample, indirect=False))

    def _on_sample(
        self,
        concrete: str,
        model: type[M],
        callback: Callable[[M], None],
        when: Callable[[], bool] | None,
        wants: Callable[[int], bool] | None,
    ) -> Callable[[zenoh.Sample], None]:
        """The sample handler of :meth:`subscribe`: filter, validate, call, count what failed."""

        def on_sample(sample: zenoh.Sample) -> None:
            if when is not None and not when():
                return
            payload = sample.payload.to_bytes()
            if wants is not None:
                stamp_ns = leading_stamp_ns(payload)
                if stamp_ns is not None and not wants(stamp_ns):
                    return
            message = self._decode_bytes(concrete, model, payload, sample)
            if message is None:
                return
            with self._idle:
                self._running_callbacks += 1
            try:
                callback(message)
            except Exception:
                n = self.count(f"callback_error:{concrete}")
                if should_log(n):
                    self.log.exception("subscriber callback failed", key=str(sample.key_expr), count=n)
            finally:
                with self._idle:
                    self._running_callbacks -= 1
                    self._idle.notify_all()

        return on_sample

    def latest(self, key: str, model: type[M]) -> Latest[M]:
        """The latest sample on ``key``, validated as ``model`` only when read (:class:`Latest`).

        For a stream a service only samples (the viz keeps the base state and contacts for the transforms it
        sends at a fraction of their rate; the arm controller the joint states for its ticks): an arrival
        wakes no Python thread, and the samples that nobody read are never decoded.
        """
        concrete = self.resolve(key)
        return Latest(self.declare_ring(concrete, 1), lambda sample: self._decode(concrete, model, sample))

    def queued(self, key: str, model: type[M]) -> Queued[M]:
        """The samples on ``key``, validated as ``model`` when drained (:class:`Queued`).

        For inputs that the callback of another stream takes: drained at the top of a callback subscribed
        in order (:meth:`subscribe_in_order`), they hold every sample that came before its sample on the same
        link, and none that came after.
        """
        concrete = self.resolve(key)
        return Queued(self.declare_ring(concrete), lambda sample: self._decode(concrete, model, sample))

    def declare_ring(self, key_expr: str, capacity: int = QUEUED_CAPACITY) -> zenoh.Subscriber[Any]:
        """A subscriber of raw samples on ``key_expr`` into a ring of the newest ``capacity`` (``try_recv``), kept
        until close. Unlike a FIFO channel, a ring nobody drains never stops the link's receiving: the oldest
        sample goes instead."""
        concrete = self.resolve(key_expr)
        self._record("subscriber", concrete)
        return self.keep(self.session.declare_subscriber(concrete, zenoh.handlers.RingChannel(capacity)))  # type: ignore[no-any-return]

    @overload
    def declare_subscriber(self, key_expr: str) -> zenoh.Subscriber[zenoh.Handler[zenoh.Sample]]: ...
    @overload
    def declare_subscriber(self, key_expr: str, callback: Callable[[zenoh.Sample], None]) -> zenoh.Subscriber[None]: ...
    def declare_subscriber(self, key_expr: str, callback: Callable[[zenoh.Sample], None] | None = None) -> Any:
        """A subscriber of raw samples on ``key_expr`` (a pattern, a concrete key or a wildcard), kept until close.

        With ``callback``, Zenoh calls it on its threads; without, samples queue in a FIFO channel (``try_recv``).
        """
        concrete = self.resolve(key_expr)
        self._record("subscriber", concrete)
        if callback is None:
            return self.keep(self.session.declare_subscriber(concrete))
        return self.keep(self.session.declare_subscriber(concrete, callback))

    def declare_queryable(self, key: str, callback: Callable[[zenoh.Query], None]) -> zenoh.Queryable[None]:
        """A queryable on ``key`` (a pattern or a concrete key) calling ``callback`` on each query; kept until close."""
        concrete = self.resolve(key)
        self._record("queryable", concrete)
        return self.keep(self.session.declare_queryable(concrete, callback))  # type: ignore[no-any-return]

    def declare_token(self, key: str) -> zenoh.LivelinessToken:
        """The liveliness token ``key`` (a pattern or a concrete key), kept until close."""
        concrete = self.resolve(key)
        self._record("liveliness", concrete)
        return self.keep(self.session.liveliness().declare_token(concrete))  # type: ignore[no-any-return]

    def follow_sim_clock(self) -> None:
        """Make :meth:`now_ns` follow ``mulebot/<robot>/clock`` (see :mod:`mulebot.bus.clock`).

        The clock is sampled, not followed sample by sample: Zenoh keeps its newest sample (:meth:`latest`, so
        the sim's clock wakes no thread here), and :meth:`now_ns` reads it. A sample counts as seen when it is
        read, so the clock goes stale :data:`~mulebot.bus.clock.CLOCK_STALE_NS` after the last read that found
        a new one."""
        self._sim_clock = self.latest(CLOCK, SimClock)

    def now_ns(self) -> int:
        """Sim time while the sim clock is being published (after :meth:`follow_sim_clock`), else wall time."""
        wall_ns = time.time_ns()
        if self._sim_clock is not None:
            with self._clock_lock:
                clock = self._sim_clock.take()
                if clock is not None:
                    self.clock.observe(clock.stamp_ns, wall_ns)
        return self.clock.now_ns(wall_ns)

    def shutdown(self, exit_code: int = 0) -> None:
        """Ask the service to stop with ``exit_code`` (callable from any thread)."""
        self.exit_code = exit_code
        self.stop.set()

    def close(self) -> None:
        """Undeclare everything declared through this context, newest first, then the publishers; no publisher is
        declared after.

        Between the two, it waits (at most :data:`CALLBACK_DRAIN_S`) for the subscriber callbacks still running: a
        subscriber's undeclare does not wait for them, and one that publishes while its publisher is undeclared
        makes the undeclare fail.
        """
        with self._lock:
            self._closed = True
            declared = self._declared[::-1]
            publishers = list(self._publishers.values())
            self._declared.clear()
            self._publishers.clear()
            self._by_key.clear()
        for entity in declared:
            entity.undeclare()
        with self._idle:
            self._idle.wait_for(lambda: self._running_callbacks == 0, CALLBACK_DRAIN_S)
        for publisher in publishers:
            publisher.undeclare()  # type: ignore[no-untyped-call]
