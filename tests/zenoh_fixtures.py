"""Helpers for integration tests: a router in the test process, client sessions, services in-process or as
child processes, and readiness from liveliness tokens (never sleeps)."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Generic, TypeVar

import zenoh
from pydantic import BaseModel

from mulebot.bus import add_service_flags, free_loopback_endpoint, router_config, zenoh_config
from mulebot.services.supervisor.children import stop_process as stop_child

REPO = Path(__file__).resolve().parent.parent
READY_TIMEOUT_S = 30.0
STOP_GRACE_S = 10.0
POLL_S = 0.02


def poll_until(predicate: Callable[[], bool], timeout_s: float, interval_s: float = POLL_S) -> bool:
    """Check ``predicate`` every ``interval_s`` until it holds (True) or ``timeout_s`` passes (False).

    For state that arrives on a Zenoh thread (a callback, a recorder's count); readiness is from liveliness."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(interval_s)
    return True


def free_endpoint() -> str:
    """A ``tcp/127.0.0.1:<free port>`` endpoint."""
    return free_loopback_endpoint()


@contextmanager
def router_session(endpoint: str) -> Iterator[zenoh.Session]:
    """A Zenoh router session listening on ``endpoint``, multicast scouting off."""
    with zenoh.open(router_config([endpoint])) as session:
        yield session


def service_args(endpoint: str | None, *extra: str) -> argparse.Namespace:
    """Parsed service flags connecting to ``endpoint`` (none if None) plus ``extra``, as run() gets them."""
    parser = argparse.ArgumentParser()
    add_service_flags(parser)
    return parser.parse_args([*(["--connect", endpoint] if endpoint else []), *extra])


def client_session(endpoint: str, wait_s: float = 0.0) -> zenoh.Session:
    """A client session connected to the router at ``endpoint``; use it with ``with``.

    ``wait_s`` > 0 lets the open wait that long for a router that is still starting (Zenoh's connect timeout).
    """
    conf = zenoh_config(service_args(endpoint))
    if wait_s > 0:
        conf.insert_json5("connect/timeout_ms", str(int(wait_s * 1000)))
    return zenoh.open(conf)


class TokenWatch:
    """Tracks which liveliness tokens under ``selector`` are alive, from a subscriber with history."""

    def __init__(self, session: zenoh.Session, selector: str = "mulebot/**") -> None:
        self._appeared: dict[str, int] = {}  # key -> how many times it appeared
        self._alive: set[str] = set()
        self._changed = threading.Condition()
        self._subscriber = session.liveliness().declare_subscriber(selector, self._on_sample, history=True)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        with self._changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self._appeared[key] = self._appeared.get(key, 0) + 1
                self._alive.add(key)
            else:
                self._alive.discard(key)
            self._changed.notify_all()

    def wait(self, key: str, timeout_s: float = READY_TIMEOUT_S, *, appearances: int = 1) -> None:
        """Block until ``key`` is alive and has appeared at least ``appearances`` times."""
        with self._changed:
            ready = self._changed.wait_for(
                lambda: key in self._alive and self._appeared.get(key, 0) >= appearances, timeout_s
            )
            if not ready:
                raise TimeoutError(f"liveliness token {key!r} not seen {appearances}x within {timeout_s} s")

    def wait_gone(self, key: str, timeout_s: float = READY_TIMEOUT_S) -> None:
        """Block until ``key`` has disappeared."""
        with self._changed:
            if not self._changed.wait_for(lambda: key not in self._alive, timeout_s):
                raise TimeoutError(f"liveliness token {key!r} still alive after {timeout_s} s")

    def close(self) -> None:
        """Undeclare the subscriber."""
        self._subscriber.undeclare()  # type: ignore[no-untyped-call]


def python_env() -> dict[str, str]:
    """The environment for child processes: this repo on PYTHONPATH."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    return env


def stop_process(process: subprocess.Popen[bytes], grace_s: float = STOP_GRACE_S) -> int:
    """SIGTERM ``process`` (by its pid), SIGKILL it after ``grace_s`` (the tests' longer grace: a loaded
    machine); return its exit code."""
    return stop_child(process, grace_s)


@contextmanager
def service_process(
    service: str, endpoint: str, watch: TokenWatch, extra: Sequence[str] = (), robot: str = "mule1"
) -> Iterator[subprocess.Popen[bytes]]:
    """``python -m mulebot.services.<service> --connect endpoint``, yielded once its token
    ``mulebot/<robot>/alive/<service>`` is up."""
    command = [sys.executable, "-m", f"mulebot.services.{service}", "--connect", endpoint, "--robot", robot, *extra]
    with tempfile.TemporaryFile() as log:
        process = subprocess.Popen(command, cwd=REPO, env=python_env(), stderr=log)
        try:
            try:
                watch.wait(f"mulebot/{robot}/alive/{service}")
            except TimeoutError as exc:
                log.seek(0)
                raise TimeoutError(
                    f"{exc}; exit code {process.poll()}; stderr:\n{log.read()[-4000:].decode()}"
                ) from exc
            yield process
        finally:
            stop_process(process)


def has_match(publisher: zenoh.Publisher) -> bool:
    """True when the network knows a subscriber matching ``publisher`` (zenoh's stub types
    ``matching_status`` as a bool; it is a ``MatchingStatus``, whose truth is always True)."""
    status: Any = publisher.matching_status
    return bool(status.matching)


M = TypeVar("M", bound=BaseModel)


class Inbox(Generic[M]):
    """Every sample on one key, parsed as ``model``, with a bounded wait for a condition on them."""

    def __init__(self, session: zenoh.Session, key: str, model: type[M], wait_s: float = 60.0) -> None:
        self.items: list[M] = []
        self.wait_s = wait_s
        self._changed = threading.Condition()
        self._model: type[M] = model
        self._subscriber = session.declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        with self._changed:
            self.items.append(self._model.model_validate_json(sample.payload.to_bytes()))
            self._changed.notify_all()

    def wait(self, ready: Callable[[list[M]], bool]) -> list[M]:
        """Block (at most ``wait_s``) until ``ready(items)``; return a copy of the items."""
        with self._changed:
            assert self._changed.wait_for(lambda: ready(self.items), self.wait_s), f"have {len(self.items)} samples"
            return list(self.items)

    def close(self) -> None:
        """Undeclare the subscriber."""
        self._subscriber.undeclare()  # type: ignore[no-untyped-call]


IN_PLACE_DELIVERY: tuple[str, ...] = (
    sys.executable, "-m", "mulebot.cli", "deliver", "--in-process", "--seed", "0", "--gait", "none", "--json",
)  # fmt: skip
"""``mulebot deliver`` of seed 0 in place and in process (no walk, lock-step): the quick whole mission."""
