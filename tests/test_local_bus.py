"""The in-memory bus (pure): a put reaches every matching subscriber before it returns, as Zenoh matches keys,
and a service context runs on it unchanged."""

from __future__ import annotations

from typing import cast

import pytest
import zenoh

from mulebot.bus.context import ServiceContext
from mulebot.bus.local import LocalBus, LocalSample
from mulebot.bus.log import ServiceLogger
from mulebot.errors import ServiceError
from mulebot.schemas.commands import VelocityCommand
from mulebot.schemas.registry import CMD_VELOCITY


def test_a_put_reaches_the_matching_subscribers_at_once_in_order() -> None:
    bus = LocalBus()
    got: list[tuple[str, str, bytes]] = []
    bus.declare_subscriber("mulebot/*/cmd/**", lambda s: got.append(("wild", s.key_expr, s.payload.to_bytes())))
    exact = bus.declare_subscriber("mulebot/a/cmd/velocity", lambda s: got.append(("exact", s.key_expr, b"")))
    bus.declare_subscriber("mulebot/a/state/base", lambda s: got.append(("other", s.key_expr, b"")))
    bus.put("mulebot/a/cmd/velocity", b"{}")
    assert got == [("wild", "mulebot/a/cmd/velocity", b"{}"), ("exact", "mulebot/a/cmd/velocity", b"")]
    exact.undeclare()
    got.clear()
    bus.put("mulebot/a/cmd/velocity", b"1")
    assert got == [("wild", "mulebot/a/cmd/velocity", b"1")]


def test_a_subscriber_without_a_callback_queues_and_matching_follows_the_subscribers() -> None:
    bus = LocalBus()
    publisher = bus.declare_publisher("mulebot/a/state/joints")
    assert not publisher.matching_status.matching
    fifo = bus.declare_subscriber("mulebot/a/state/**")
    assert publisher.matching_status.matching
    publisher.put(b"1")
    publisher.put(b"2")
    first, second = fifo.try_recv(), fifo.try_recv()
    assert isinstance(first, LocalSample) and isinstance(second, LocalSample)
    assert (first.payload.to_bytes(), second.payload.to_bytes(), fifo.try_recv()) == (b"1", b"2", None)
    fifo.undeclare()
    assert not publisher.matching_status.matching


def test_queries_are_refused_with_a_typed_error() -> None:
    with pytest.raises(ServiceError, match="no queries"):
        LocalBus().get("mulebot/a/ik/leg")


def test_a_service_context_publishes_and_subscribes_validated_models_on_it() -> None:
    session = cast(zenoh.Session, LocalBus())
    log = ServiceLogger("test", "a", "error")
    sender, receiver = ServiceContext(session, "sender", "a", log), ServiceContext(session, "receiver", "a", log)
    got: list[VelocityCommand] = []
    receiver.subscribe(CMD_VELOCITY, VelocityCommand, got.append)
    assert sender.matched(CMD_VELOCITY)
    sender.publish(CMD_VELOCITY, VelocityCommand(stamp_ns=7, vx_m_s=0.2, yaw_rate_rad_s=0.0))
    session.put("mulebot/a/cmd/velocity", b'{"stamp_ns": -1}')  # invalid: counted, not delivered
    assert got == [VelocityCommand(stamp_ns=7, vx_m_s=0.2, yaw_rate_rad_s=0.0)]
    assert receiver.counters["invalid:mulebot/a/cmd/velocity"] == 1
    receiver.close()
    sender.close()
    assert not LocalBus().matches("mulebot/a/cmd/velocity")


def test_queued_commands_wait_for_the_drain_in_order_and_the_invalid_are_counted() -> None:
    """``ServiceContext.queued``: nothing runs on arrival; a drain gives the valid messages oldest first."""
    session = cast(zenoh.Session, LocalBus())
    ctx = ServiceContext(session, "receiver", "a", ServiceLogger("test", "a", "error"))
    queued = ctx.queued(CMD_VELOCITY, VelocityCommand)
    for stamp_ns in (1, 2):
        session.put(
            "mulebot/a/cmd/velocity",
            VelocityCommand(stamp_ns=stamp_ns, vx_m_s=0.1, yaw_rate_rad_s=0.0).model_dump_json(),
        )
    session.put("mulebot/a/cmd/velocity", b'{"stamp_ns": -1}')
    assert [m.stamp_ns for m in queued.drain()] == [1, 2]
    assert queued.drain() == [] and ctx.counters["invalid:mulebot/a/cmd/velocity"] == 1
    ctx.close()
