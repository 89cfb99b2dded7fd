"""An in-memory bus for nodes in one process: the part of ``zenoh.Session`` that :class:`ServiceContext` uses.

The nodes' own setup code runs on it unchanged (``ServiceContext(LocalBus(), ...)``): publishers, subscribers
with callbacks or FIFO channels, queryables, liveliness tokens and matching status. A put delivers the payload
to every matching subscriber's callback at once, on the putting thread, in declaration order, so a chain of
callbacks (sim state → gait → IK → leg command) has run to its end when the put returns: the in-process chain
is lock-step and repeatable with no waits. Key expressions match as Zenoh matches them (``zenoh.KeyExpr``).
There are no queries across it (``get`` is refused): the in-process runs only stream.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import zenoh

from mulebot.bus.context import QUEUED_CAPACITY
from mulebot.errors import ServiceError


@dataclass(frozen=True)
class _Payload:
    data: bytes

    def to_bytes(self) -> bytes:
        return self.data


@dataclass(frozen=True)
class LocalSample:
    """What a subscriber's callback gets: the key it was put on and the payload (``payload.to_bytes()``); no
    source info, as a Zenoh sample from a publisher that sends none."""

    key_expr: str
    payload: _Payload
    kind: zenoh.SampleKind = field(default_factory=lambda: zenoh.SampleKind.PUT)
    source_info: None = None


@dataclass
class _Subscriber:
    bus: LocalBus
    key: zenoh.KeyExpr
    callback: Callable[[LocalSample], None] | None
    queue: deque[LocalSample] = field(default_factory=deque)

    def deliver(self, sample: LocalSample) -> None:
        if self.callback is None:
            self.queue.append(sample)
        else:
            self.callback(sample)

    def try_recv(self) -> LocalSample | None:
        """The oldest queued sample, or None (a subscriber declared without a callback)."""
        return self.queue.popleft() if self.queue else None

    def undeclare(self) -> None:
        self.bus.remove(self)


@dataclass(frozen=True)
class _Matching:
    matching: bool


@dataclass
class _Publisher:
    bus: LocalBus
    key: str
    congestion_control: zenoh.CongestionControl
    listeners: list[Callable[[Any], None]] = field(default_factory=list)

    def put(self, payload: bytes) -> None:
        self.bus.put(self.key, payload)

    @property
    def matching_status(self) -> _Matching:
        return _Matching(self.bus.matches(self.key))

    def declare_matching_listener(self, callback: Callable[[Any], None]) -> _Token:
        self.listeners.append(callback)
        callback(self.matching_status)
        return _Token(self.bus, "")

    def undeclare(self) -> None:
        self.bus.remove(self)


@dataclass
class _Token:
    bus: LocalBus
    key: str

    def undeclare(self) -> None:
        self.bus.remove(self)


class _Liveliness:
    def __init__(self, bus: LocalBus) -> None:
        self.bus = bus

    def declare_token(self, key: str) -> _Token:
        token = _Token(self.bus, key)
        self.bus.add(token)
        return token

    def declare_subscriber(self, key: str, callback: Callable[[LocalSample], None], history: bool = False) -> _Token:
        del key, callback, history  # no process comes or goes on an in-memory bus
        return _Token(self.bus, "")


class LocalBus:
    """Publishers, subscribers, queryables and tokens of the nodes in this process (thread-safe)."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._entities: list[Any] = []

    def add(self, entity: Any) -> None:
        with self._lock:
            self._entities.append(entity)

    def remove(self, entity: Any) -> None:
        with self._lock:
            if entity in self._entities:
                self._entities.remove(entity)

    def _subscribers(self, key: str) -> list[_Subscriber]:
        expr = zenoh.KeyExpr(key)
        with self._lock:
            return [e for e in self._entities if isinstance(e, _Subscriber) and e.key.intersects(expr)]

    def matches(self, key: str) -> bool:
        """True while some subscriber's key expression intersects ``key``."""
        return bool(self._subscribers(key))

    def put(self, key: str, payload: bytes | str, encoding: Any = None) -> None:
        """Deliver ``payload`` on ``key`` to every matching subscriber, now, on this thread (``encoding``: as
        ``zenoh.Session.put``'s; every payload here is JSON)."""
        del encoding
        data = payload.encode("utf-8") if isinstance(payload, str) else bytes(payload)
        sample = LocalSample(key, _Payload(data))
        for subscriber in self._subscribers(key):
            subscriber.deliver(sample)

    def declare_publisher(
        self,
        key: str,
        encoding: Any = None,
        congestion_control: zenoh.CongestionControl | None = None,
    ) -> _Publisher:
        del encoding  # every payload here is JSON bytes; nothing re-encodes it
        publisher = _Publisher(self, key, congestion_control or zenoh.CongestionControl.DROP)
        self.add(publisher)
        return publisher

    def declare_subscriber(
        self, key: str, callback: Callable[[LocalSample], None] | zenoh.handlers.RingChannel[Any] | None = None
    ) -> _Subscriber:
        """A subscriber with a callback, or without one a queue; with a ring channel, a queue of the newest
        :data:`~mulebot.bus.context.QUEUED_CAPACITY` (the largest ring a node declares: each put here is
        delivered before it returns, so a node that drains at each of its ticks finds what Zenoh's ring would
        have kept, and one that never drains holds no more than that)."""
        if isinstance(callback, zenoh.handlers.RingChannel):
            subscriber = _Subscriber(self, zenoh.KeyExpr(key), None, deque(maxlen=QUEUED_CAPACITY))
        else:
            subscriber = _Subscriber(self, zenoh.KeyExpr(key), callback)
        self.add(subscriber)
        return subscriber

    def declare_queryable(self, key: str, callback: Callable[[Any], None]) -> _Token:
        del callback
        token = _Token(self, key)
        self.add(token)
        return token

    def liveliness(self) -> _Liveliness:
        return _Liveliness(self)

    def get(self, key: str, *args: Any, **kwargs: Any) -> Any:
        """Refused: the in-memory bus carries streams only."""
        raise ServiceError(f"no queries on the in-memory bus (asked {key})", key=key)
