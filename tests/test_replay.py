"""Replay: the pure schedule and key filters, then record -> replay round trips over a real router."""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest
import zenoh

from mulebot.bus import query_json, started_service
from mulebot.errors import ConfigError
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.services.recorder.keyfilter import KeyFilter, check_keyexpr, includes
from mulebot.services.recorder.node import RecorderNode
from mulebot.services.recorder.node import configure as configure_recorder
from mulebot.services.recorder.reader import RecordedMessage, iter_messages
from mulebot.services.replay.schedule import ReplayOptions, loop_period_ns, parse_remap, schedule
from tests.zenoh_fixtures import REPO, TokenWatch, poll_until, python_env

MS = 1_000_000
WAIT_S = 30.0


def _message(log_ms: float, key: str = "mulebot/mule1/clock", payload: bytes = b"{}") -> RecordedMessage:
    return RecordedMessage(key, round(log_ms * MS), 0, 0, payload, "s")


@pytest.mark.parametrize(
    ("expr", "key"),
    [
        ("mulebot/**", "mulebot/mule1/state/joints"),
        ("mulebot/**", "mulebot"),
        ("mulebot/*/state/*", "mulebot/mule1/state/joints"),
        ("mulebot/*/state", "mulebot/mule1/state/joints"),
        ("**/joints", "mulebot/mule1/state/joints"),
        ("mulebot/**/joints", "mulebot/joints"),
        ("mulebot/mule$*/**", "mulebot/mule1/x"),
        ("mulebot/m$*1/**", "mulebot/mule1/x"),
        ("mulebot/m$*2/**", "mulebot/mule1/x"),
        ("a/**/b/**/c", "a/x/b/y/z/c"),
        ("a/*/**", "a"),
        ("a/b$*d", "a/bcd"),
        ("a/b$*d", "a/bd"),
    ],
)
def test_key_filter_agrees_with_zenoh(expr: str, key: str) -> None:
    """includes(expr, key) gives zenoh's KeyExpr.includes answer."""
    assert includes(expr, key) == zenoh.KeyExpr(expr).includes(zenoh.KeyExpr(key))


@pytest.mark.parametrize("expr", ["", "a//b", "/a", "a/", "a/b*", "a/**b", "a/#", "a/$x", "a/$*", "a/b$*$*"])
def test_bad_key_expressions_are_config_errors(expr: str) -> None:
    """A malformed key expression is a ConfigError (zenoh rejects it too)."""
    with pytest.raises(ConfigError, match="bad key expression"):
        check_keyexpr(expr)
    with pytest.raises(zenoh.ZError):
        zenoh.KeyExpr(expr)


def test_schedule_times_window_filters_and_remap() -> None:
    """Due times follow log times / rate from the window start; filters and remap apply; --fast is all zero."""
    recording = [_message(t, k) for t, k in [(0, "mulebot/mule1/clock"), (10, "mulebot/mule1/cmd/feet"),
                                             (25, "mulebot/mule1/clock"), (40, "mulebot/mule1/clock")]]  # fmt: skip
    assert [s.due_ns for s in schedule(recording, ReplayOptions())] == [0, 10 * MS, 25 * MS, 40 * MS]
    assert [s.due_ns for s in schedule(recording, ReplayOptions(rate=2.0))] == [0, 5 * MS, 12_500_000, 20 * MS]
    assert [s.due_ns for s in schedule(recording, ReplayOptions(fast=True))] == [0, 0, 0, 0]
    window = ReplayOptions(start_offset_s=0.005, duration_s=0.030)
    assert [(s.due_ns, s.log_time_ns) for s in schedule(recording, window)] == [(5 * MS, 10 * MS), (20 * MS, 25 * MS)]
    clocks = ReplayOptions(
        keys=KeyFilter.of(["mulebot/*/clock"], []), remap=(parse_remap("mulebot/mule1/=mulebot/m2/"),)
    )
    assert [s.key for s in schedule(recording, clocks)] == ["mulebot/m2/clock"] * 3
    no_feet = ReplayOptions(keys=KeyFilter.of([], ["**/feet"]))
    assert [s.log_time_ns for s in schedule(recording, no_feet)] == [0, 25 * MS, 40 * MS]


def test_loop_repeats_with_the_recordings_rhythm() -> None:
    """With --loop pass k is shifted by k periods (span + mean interval) and passes follow one another."""
    recording = [_message(t) for t in (0, 10, 30)]
    assert loop_period_ns(recording) == 45 * MS
    looped = schedule(recording, ReplayOptions(loop=True))
    first_seven = [next(looped) for _ in range(7)]
    assert [s.due_ns // MS for s in first_seven] == [0, 10, 30, 45, 55, 75, 90]
    assert [s.loop for s in first_seven] == [0, 0, 0, 1, 1, 1, 2]
    with pytest.raises(ConfigError, match="cannot loop"):
        next(schedule([_message(0)], ReplayOptions(loop=True)))


@pytest.mark.parametrize(
    "options",
    [{"rate": 0.0}, {"rate": float("nan")}, {"start_offset_s": -1.0}, {"duration_s": 0.0}],
)
def test_bad_options_are_config_errors(options: dict[str, float]) -> None:
    """A non-positive or non-finite rate, a negative offset or an empty duration is a ConfigError."""
    with pytest.raises(ConfigError):
        ReplayOptions(**options)  # type: ignore[arg-type]


@pytest.mark.parametrize("text", ["mulebot/a", "=x", "x=", "mulebot/*/=mulebot/b/"])
def test_bad_remaps_are_config_errors(text: str) -> None:
    """A remap without '=', with an empty side or with wildcards is a ConfigError."""
    with pytest.raises(ConfigError, match="bad remap"):
        parse_remap(text)


# ---- over Zenoh -------------------------------------------------------------------------------------------


class Collector:
    """Subscribes a key expression and keeps (monotonic receive ns, key, payload) of every sample."""

    def __init__(self, session: zenoh.Session, expr: str) -> None:
        self.samples: list[tuple[int, str, bytes]] = []
        self._lock = threading.Condition()
        self._subscriber = session.declare_subscriber(expr, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.samples.append((time.monotonic_ns(), str(sample.key_expr), sample.payload.to_bytes()))
            self._lock.notify_all()

    def wait(self, count: int) -> None:
        with self._lock:
            if not self._lock.wait_for(lambda: len(self.samples) >= count, WAIT_S):
                raise TimeoutError(f"received {len(self.samples)} of {count}")

    def close(self) -> None:
        self._subscriber.undeclare()  # type: ignore[no-untyped-call]


@contextmanager
def collecting(session: zenoh.Session, expr: str) -> Iterator[Collector]:
    collector = Collector(session, expr)
    try:
        yield collector
    finally:
        collector.close()


@dataclass(frozen=True)
class _Bus:
    """The test's bus: the router's endpoint, its liveliness watch and a client session on it."""

    router: str
    tokens: TokenWatch
    session: zenoh.Session


def _record(bus: _Bus, robot: str, path: Path, puts: list[tuple[float, str, str]]) -> None:
    """Record ``puts`` (seconds after start, key, payload), published on the bus's session with their timing."""
    tokens, session = bus.tokens, bus.session
    parser = argparse.ArgumentParser()
    configure_recorder(parser)
    args = parser.parse_args(["--connect", bus.router, "--robot", robot, "--out", str(path)])
    node = RecorderNode(args)
    control = f"mulebot/{robot}/recorder/control"
    with started_service("recorder", args, node.setup, follow_clock=False):
        tokens.wait(f"mulebot/{robot}/alive/recorder")
        publishers = {k: session.declare_publisher(k, congestion_control=zenoh.CongestionControl.BLOCK)
                      for k in {k for _, k, _ in puts}}  # fmt: skip
        start = time.monotonic()
        for at_s, key, payload in puts:
            time.sleep(max(0.0, start + at_s - time.monotonic()))
            publishers[key].put(payload)
        status = RecorderControlRequest(op="status")
        recorded = poll_until(
            lambda: query_json(session, control, status, reply_model=RecorderStatus).messages >= len(puts), WAIT_S
        )
        assert recorded, "recorder did not receive everything"
        for publisher in publishers.values():
            publisher.undeclare()  # type: ignore[no-untyped-call]


def _replay(router: str, path: Path, *flags: str) -> None:
    command = [sys.executable, "-m", "mulebot.services.replay", str(path), "--connect", router, *flags]
    done = subprocess.run(command, cwd=REPO, env=python_env(), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]


def _known_sequence(robot: str) -> list[tuple[float, str, str]]:
    """300 messages over ~1.2 s on three keys at uneven intervals, each payload unique."""
    keys = [f"mulebot/{robot}/clock", f"mulebot/{robot}/state/joints", f"mulebot/{robot}/cmd/velocity"]
    puts, at_s = [], 0.0
    for i in range(300):
        at_s += (1, 2, 7)[i % 3] * 0.00133
        puts.append((at_s, keys[i % 3], f'{{"stamp_ns": {i}, "i": {i}}}'))
    return puts


@pytest.mark.integration
def test_round_trip_reproduces_keys_payloads_and_order(
    tmp_path: Path, router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """Record a known sequence, replay at 1x: every key and payload arrives, in order. The offsets are printed,
    not asserted: on a loaded machine a stall delays some, and the schedule itself is tested above."""
    path = tmp_path / "rt.mcap"
    puts = _known_sequence("rt")
    _record(_Bus(router, tokens, zenoh_client), "rt", path, puts)
    recorded = list(iter_messages(path))
    assert [(m.key, m.payload.decode()) for m in recorded] == [(k, p) for _, k, p in puts]
    with collecting(zenoh_client, "mulebot/rt/**") as collector:
        _replay(router, path, "--robot", "rt")
        collector.wait(len(puts))
    assert [(k, p.decode()) for _, k, p in collector.samples] == [(k, p) for _, k, p in puts]
    received0, logged0 = collector.samples[0][0], recorded[0].log_time_ns
    lags_ms = [
        (r - received0 - (m.log_time_ns - logged0)) / MS
        for (r, _, _), m in zip(collector.samples, recorded, strict=True)
    ]
    deviations_ms = [abs(lag) for lag in lags_ms]
    p95_ms = statistics.quantiles(deviations_ms, n=20)[-1]
    jitter_ms = max(abs(lag - statistics.median(lags_ms)) for lag in lags_ms)
    print(
        f"\nreplay timing over {len(lags_ms)} messages: deviation of each offset from the first's: "
        f"max {max(deviations_ms):.2f} ms, p95 {p95_ms:.2f} ms, median {statistics.median(deviations_ms):.2f} ms; "
        f"max about the median lag {jitter_ms:.2f} ms"
    )


@pytest.mark.integration
def test_remap_and_zero_loss_burst(
    tmp_path: Path, router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """A 5000-message burst replayed --fast with a remap onto robot bt2 arrives whole, in order, only on bt2."""
    path = tmp_path / "burst.mcap"
    puts = [(0.0, f"mulebot/bt/{('clock', 'state/base')[i % 2]}", f'{{"stamp_ns": {i}}}') for i in range(5000)]
    _record(_Bus(router, tokens, zenoh_client), "bt", path, puts)
    with collecting(zenoh_client, "mulebot/bt2/**") as moved, collecting(zenoh_client, "mulebot/bt/**") as original:
        _replay(router, path, "--robot", "bt", "--fast", "--remap", "mulebot/bt/=mulebot/bt2/")
        moved.wait(len(puts))
    assert [(k, p.decode()) for _, k, p in moved.samples] == [(k.replace("/bt/", "/bt2/"), p) for _, k, p in puts]
    assert original.samples == []
