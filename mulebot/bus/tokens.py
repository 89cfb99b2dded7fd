"""Waiting on liveliness tokens: a service is up once its token is (``mulebot/<robot>/alive/<service>``)."""

from __future__ import annotations

import threading

import zenoh


def wait_token(session: zenoh.Session, key: str, timeout_s: float) -> None:
    """Block until the liveliness token ``key`` is up (TimeoutError after ``timeout_s``)."""
    seen = threading.Event()
    subscriber = session.liveliness().declare_subscriber(
        key, lambda s: seen.set() if s.kind == zenoh.SampleKind.PUT else None, history=True
    )
    try:
        if not seen.wait(timeout_s):
            raise TimeoutError(f"no liveliness token {key!r} within {timeout_s} s")
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]
