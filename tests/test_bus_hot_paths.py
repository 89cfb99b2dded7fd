"""The context's per-message paths on a real router: what is published is pydantic's JSON, byte for byte;
matching status, its listener, samples dropped unread while unwanted, and the latest-sample holder."""

from __future__ import annotations

import queue
import threading

import pytest
import zenoh

from mulebot.bus import ServiceContext, started_service
from mulebot.bus.context import QUEUED_CAPACITY, Latest, Queued, leading_stamp_ns
from mulebot.schemas.registry import CMD_FEET, CMD_JOINTS, STATE_JOINTS, key_for
from mulebot.schemas.state import JointState
from tests.zenoh_fixtures import TokenWatch, poll_until, service_args

pytestmark = pytest.mark.integration

WAIT_S = 60.0
INVALID = b'{"stamp_ns": -1}'
ORDERED_SAMPLES = 200


def _joints(stamp_ns: int, hip_rad: float = 0.25) -> JointState:
    return JointState(stamp_ns=stamp_ns, position_rad={"left_front_hip": hip_rad})


def test_published_bytes_are_model_dump_json(router: str, zenoh_client: zenoh.Session) -> None:
    """publish by pattern, again and again, puts exactly model_dump_json() on the robot's concrete key."""
    got: queue.Queue[tuple[str, bytes]] = queue.Queue()
    key = key_for(STATE_JOINTS, robot="hot1")
    subscriber = zenoh_client.declare_subscriber(key, lambda s: got.put((str(s.key_expr), s.payload.to_bytes())))
    try:
        with started_service("fk", service_args(router, "--robot", "hot1"), lambda ctx: None) as ctx:
            assert poll_until(lambda: ctx.matched(STATE_JOINTS), WAIT_S)
            messages = [_joints(i, 0.1 * i) for i in range(3)]
            for message in messages:
                ctx.publish(STATE_JOINTS, message)
            for message in messages:
                assert got.get(timeout=WAIT_S) == (key, message.model_dump_json().encode())
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]


def test_matching_follows_subscribers_and_its_listener_says_so(router: str, zenoh_client: zenoh.Session) -> None:
    """matched() is false with no subscriber, true with one, false again after it goes; the listener sees both."""
    changes: list[bool] = []
    with started_service("gait", service_args(router, "--robot", "hot2"), lambda ctx: None) as ctx:
        ctx.on_matching(CMD_FEET, changes.append)
        assert not ctx.matched(CMD_FEET)
        subscriber = zenoh_client.declare_subscriber(key_for(CMD_FEET, robot="hot2"), lambda _s: None)
        assert poll_until(lambda: ctx.matched(CMD_FEET), WAIT_S)
        subscriber.undeclare()  # type: ignore[no-untyped-call]
        assert poll_until(lambda: not ctx.matched(CMD_FEET), WAIT_S)
        assert poll_until(lambda: changes == [True, False], WAIT_S), changes
    assert not ctx.matched(CMD_FEET)  # closed: nobody is served


def test_samples_arriving_while_unwanted_are_dropped_unread(
    router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """With when() false a sample is neither validated (an invalid one is not counted) nor passed on."""
    wanted = threading.Event()
    asked: list[bool] = []
    received: queue.Queue[JointState] = queue.Queue()
    key = key_for(STATE_JOINTS, robot="hot3")

    def when() -> bool:
        asked.append(wanted.is_set())
        return asked[-1]

    def setup(ctx: ServiceContext) -> None:
        ctx.subscribe(STATE_JOINTS, JointState, received.put, when=when)

    with started_service("fk", service_args(router, "--robot", "hot3"), setup, follow_clock=False) as ctx:
        tokens.wait("mulebot/hot3/alive/fk", WAIT_S)
        zenoh_client.put(key, INVALID)
        zenoh_client.put(key, _joints(1).model_dump_json())
        assert poll_until(lambda: len(asked) == 2, WAIT_S)  # both arrived, unwanted
        wanted.set()
        zenoh_client.put(key, INVALID)
        zenoh_client.put(key, _joints(2).model_dump_json())
        assert received.get(timeout=WAIT_S).stamp_ns == 2  # the first valid one was dropped
        assert ctx.counters[f"invalid:{key}"] == 1  # only the invalid one sent while wanted was read


def test_latest_decodes_the_newest_sample_once_read(
    router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """latest().get() is None before a sample, then the newest valid one; an invalid newest is counted when read
    and keeps the one before."""
    holder: list[Latest[JointState]] = []
    key = key_for(STATE_JOINTS, robot="hot4")

    def setup(ctx: ServiceContext) -> None:
        holder.append(ctx.latest(STATE_JOINTS, JointState))

    with started_service("fk", service_args(router, "--robot", "hot4"), setup, follow_clock=False) as ctx:
        tokens.wait("mulebot/hot4/alive/fk", WAIT_S)
        (latest,) = holder
        assert latest.get() is None
        for stamp in (1, 2, 3):
            zenoh_client.put(key, _joints(stamp).model_dump_json())
        assert poll_until(lambda: _stamp(latest) == 3, WAIT_S)
        assert ctx.counters[f"invalid:{key}"] == 0
        zenoh_client.put(key, INVALID)
        assert poll_until(lambda: _stamp(latest) == 3 and ctx.counters[f"invalid:{key}"] == 1, WAIT_S)


def _stamp(latest: Latest[JointState]) -> int | None:
    message = latest.get()
    return None if message is None else message.stamp_ns


def test_leading_stamp_is_read_from_pydantic_json_only() -> None:
    """The stamp at the head of a stamped model's JSON is read; any other payload gives None (decoded in full)."""
    assert leading_stamp_ns(_joints(123_456_789).model_dump_json().encode()) == 123_456_789
    assert leading_stamp_ns(b'{"stamp_ns": 7}') == 7
    assert leading_stamp_ns(b'{"position_rad": {}, "stamp_ns": 7}') is None
    assert leading_stamp_ns(b'{"stamp_ns": 1e3, "x": 1}') is None
    assert leading_stamp_ns(b"not json") is None


def test_unwanted_stamps_are_dropped_before_decoding(
    router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """wants(stamp) false drops a sample undecoded (an invalid one is not counted); a payload without a leading
    stamp is decoded and judged as usual."""
    received: queue.Queue[JointState] = queue.Queue()
    key = key_for(STATE_JOINTS, robot="hot5")

    def setup(ctx: ServiceContext) -> None:
        ctx.subscribe(STATE_JOINTS, JointState, received.put, wants=lambda stamp_ns: stamp_ns % 2 == 0)

    with started_service("fk", service_args(router, "--robot", "hot5"), setup, follow_clock=False) as ctx:
        tokens.wait("mulebot/hot5/alive/fk", WAIT_S)
        zenoh_client.put(key, b'{"stamp_ns": 3, "position_rad": "not a dict"}')  # odd: dropped, never decoded
        for stamp in (1, 2, 3, 4):
            zenoh_client.put(key, _joints(stamp).model_dump_json())
        zenoh_client.put(key, b'{"position_rad": {"left_front_hip": 0.1}, "stamp_ns": 5}')  # no leading stamp
        assert [received.get(timeout=WAIT_S).stamp_ns for _ in range(3)] == [2, 4, 5]
        assert ctx.counters[f"invalid:{key}"] == 0


def test_callbacks_subscribed_in_order_run_in_the_order_their_samples_came(
    router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """Samples put on two keys, alternately, over one link: the two subscriptions' callbacks see them in the
    order they were put (with :meth:`ServiceContext.subscribe`'s thread for each, they interleave freely)."""
    seen: list[tuple[str, int]] = []
    keys = {"joints": key_for(STATE_JOINTS, robot="hot6"), "legs": key_for(CMD_JOINTS["legs"], robot="hot6")}

    def setup(ctx: ServiceContext) -> None:
        ctx.subscribe_in_order(STATE_JOINTS, JointState, lambda m: seen.append(("joints", m.stamp_ns)))
        ctx.subscribe_in_order(CMD_JOINTS["legs"], JointState, lambda m: seen.append(("legs", m.stamp_ns)))

    with started_service("gait", service_args(router, "--robot", "hot6"), setup, follow_clock=False):
        tokens.wait("mulebot/hot6/alive/gait", WAIT_S)
        sent = [("joints" if i % 2 == 0 else "legs", i) for i in range(ORDERED_SAMPLES)]
        for name, stamp in sent:
            zenoh_client.put(keys[name], _joints(stamp).model_dump_json())
        assert poll_until(lambda: len(seen) == len(sent), WAIT_S)
        assert seen == sent


def test_a_queued_stream_nobody_drains_keeps_its_newest_and_never_stops_the_link(
    router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """More samples than a queue holds, undrained: the link goes on delivering (a sample on another key, after
    them, still reaches its callback), and a drain gives the newest ``QUEUED_CAPACITY``, oldest first."""
    holder: list[Queued[JointState]] = []
    after: queue.Queue[JointState] = queue.Queue()

    def setup(ctx: ServiceContext) -> None:
        holder.append(ctx.queued(STATE_JOINTS, JointState))
        ctx.subscribe(CMD_JOINTS["legs"], JointState, after.put)

    with started_service("gait", service_args(router, "--robot", "hot7"), setup, follow_clock=False):
        tokens.wait("mulebot/hot7/alive/gait", WAIT_S)
        sent = 8 * QUEUED_CAPACITY  # more than a default FIFO channel holds
        for stamp in range(sent):
            zenoh_client.put(key_for(STATE_JOINTS, robot="hot7"), _joints(stamp).model_dump_json())
        zenoh_client.put(key_for(CMD_JOINTS["legs"], robot="hot7"), _joints(sent).model_dump_json())
        assert after.get(timeout=WAIT_S).stamp_ns == sent
        (queued,) = holder
        assert [m.stamp_ns for m in queued.drain()] == list(range(sent - QUEUED_CAPACITY, sent))
        assert queued.drain() == []
