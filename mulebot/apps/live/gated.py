"""A state-stream subscription for live views: at most a given rate by arrival, and nothing parsed while unwatched.

The sim publishes its state at its tick rate, far above what a screen shows. The rate is kept by Zenoh, in the
session's ingress downsampling (:func:`mulebot.bus.config.limit_ingress`, set up from :func:`ingress_rates`
when the session opens): a sample passed over never reaches Python, where a callback per sample was most of a
live view's cost. A sample let through while nobody watches is dropped unparsed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TypeVar

import zenoh
from pydantic import BaseModel, ValidationError

from mulebot.bus import ServiceContext
from mulebot.bus.context import should_log
from mulebot.schemas.registry import key_for

M = TypeVar("M", bound=BaseModel)


def ingress_rates(robot: str, rates_hz: Mapping[str, float]) -> dict[str, float]:
    """The rates (Hz) of key patterns (``state/base``, ...) as the concrete keys of ``robot``, for
    :func:`mulebot.bus.open_session`."""
    return {key_for(pattern, robot=robot): rate_hz for pattern, rate_hz in rates_hz.items()}


def subscribe_gated(
    ctx: ServiceContext,
    key: str,
    model: type[M],
    callback: Callable[[M], None],
    wanted: Callable[[], bool] | None = None,
) -> None:
    """Call ``callback`` with the samples of ``key`` that arrive while ``wanted()`` (``None``: always), validated
    as ``model``. Invalid samples and callback errors are counted and logged (``invalid:<key>``,
    ``callback_error:<key>``), never raised into Zenoh."""
    concrete = ctx.resolve(key)

    def on_sample(sample: zenoh.Sample) -> None:
        if wanted is not None and not wanted():
            return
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
