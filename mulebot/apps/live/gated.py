"""A state-stream subscription for live views: at most a given rate by arrival, and nothing parsed while unwatched.

The sim publishes its state at its tick rate, far above what a screen shows; a sample passed over is never
validated, which is most of what a live view would otherwise spend.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import zenoh
from pydantic import BaseModel, ValidationError

from mulebot.bus import ServiceContext
from mulebot.bus.context import should_log

M = TypeVar("M", bound=BaseModel)


@dataclass(frozen=True)
class Gate:
    """At most ``rate_hz`` samples a second, and none while ``wanted()`` is false (``None``: always wanted)."""

    rate_hz: float
    wanted: Callable[[], bool] | None = None


def subscribe_gated(ctx: ServiceContext, key: str, model: type[M], callback: Callable[[M], None], gate: Gate) -> None:
    """Call ``callback`` with the samples of ``key`` that ``gate`` lets through (the first to arrive in each
    period), validated as ``model``. Invalid samples and callback errors are counted and logged
    (``invalid:<key>``, ``callback_error:<key>``), never raised into Zenoh."""
    concrete = ctx.resolve(key)
    period_s = 1.0 / gate.rate_hz
    wanted = gate.wanted
    last_s = [-math.inf]

    def on_sample(sample: zenoh.Sample) -> None:
        now = time.monotonic()
        if now - last_s[0] < period_s or (wanted is not None and not wanted()):
            return
        last_s[0] = now
        try:
            message = model.model_validate_json(sample.payload.to_bytes())
        except ValidationError:
            if should_log(ctx.count(f"invalid:{concrete}")):
                ctx.log.warning("invalid sample", key=concrete, model=model.__name__)
            return
        try:
            callback(message)
        except Exception:  # a Zenoh callback must not raise; count and log it
            if should_log(ctx.count(f"callback_error:{concrete}")):
                ctx.log.exception("live view callback failed", key=concrete)

    ctx.declare_subscriber(concrete, on_sample)
