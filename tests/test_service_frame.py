"""mulebot.bus: flags and config precedence, the clock, the logger, and a context on a real router."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import pytest
import zenoh

from mulebot.bus import ServiceContext, ServiceLogger, declare_json_queryable, query_json, started_service
from mulebot.bus.clock import ServiceClock
from mulebot.bus.config import DEFAULT_ROUTER, router_config, zenoh_config
from mulebot.bus.service import run_service
from mulebot.errors import ConfigError, MulebotError, ServiceError, UnknownNameError
from mulebot.schemas.health import ServiceHealth
from mulebot.schemas.kinematics import FkReply, FkRequest
from mulebot.schemas.registry import CLOCK, CMD_FEET, STATE_JOINTS, VIZ_TF
from mulebot.schemas.state import JointState, SimClock
from mulebot.services.fk.frames import solve_fk
from tests.zenoh_fixtures import REPO, TokenWatch, has_match, poll_until, python_env, service_args, stop_process

WAIT_S = 60.0


def _get(conf: zenoh.Config, key: str) -> object:
    return json.loads(conf.get_json(key))


def test_defaults_are_a_client_of_the_local_router_without_scouting() -> None:
    """No file, no flags: client mode, connect to tcp/127.0.0.1:7447, multicast scouting off."""
    args = service_args(None)
    conf = zenoh_config(args)
    assert _get(conf, "mode") == "client"
    assert _get(conf, "connect/endpoints") == [DEFAULT_ROUTER]
    assert _get(conf, "scouting/multicast/enabled") is False
    assert args.robot == "mule1"


def test_config_file_is_read_then_flags_override(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A config file (also via ZENOH_CONFIG) sets mode and endpoints; --mode and --connect override it."""
    path = tmp_path / "z.json5"
    path.write_text('{ mode: "peer", connect: { endpoints: ["tcp/127.0.0.1:9"] }, // comment\n }')
    from_file = zenoh_config(service_args(None, "--config", str(path)))
    assert _get(from_file, "mode") == "peer"
    assert _get(from_file, "connect/endpoints") == ["tcp/127.0.0.1:9"]
    monkeypatch.setenv("ZENOH_CONFIG", str(path))
    overridden = zenoh_config(service_args("tcp/127.0.0.1:2", "--mode", "client"))
    assert _get(overridden, "mode") == "client"
    assert _get(overridden, "connect/endpoints") == ["tcp/127.0.0.1:2"]


def test_bad_config_file_is_a_config_error(tmp_path: Path) -> None:
    """A missing or malformed config file raises ConfigError naming the path."""
    with pytest.raises(ConfigError, match="does not exist"):
        zenoh_config(service_args("tcp/127.0.0.1:1", "--config", str(tmp_path / "missing.json5")))
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: ")
    with pytest.raises(ConfigError, match="cannot read zenoh config"):
        zenoh_config(service_args("tcp/127.0.0.1:1", "--config", str(bad)))


def test_router_config_listens_where_asked() -> None:
    """router_config gives mode router on the given endpoints with scouting off, connecting where asked."""
    conf = router_config(["tcp/127.0.0.1:7999"])
    assert _get(conf, "mode") == "router"
    assert _get(conf, "listen/endpoints") == ["tcp/127.0.0.1:7999"]
    assert _get(conf, "connect/endpoints") == []
    assert _get(conf, "scouting/multicast/enabled") is False
    meshed = router_config(["tcp/127.0.0.1:7999"], connect=["tcp/robot.test:7447"])
    assert _get(meshed, "connect/endpoints") == ["tcp/robot.test:7447"]


def test_clock_follows_sim_then_falls_back_to_wall() -> None:
    """ServiceClock returns wall time before any sample, the sim stamp while fresh, wall time once stale."""
    clock = ServiceClock(stale_ns=100)
    assert clock.now_ns(5_000) == 5_000
    clock.observe(sim_stamp_ns=42, wall_ns=5_000)
    assert clock.now_ns(5_100) == 42 and clock.following_sim(5_100)
    assert clock.now_ns(5_101) == 5_101 and not clock.following_sim(5_101)


def test_logger_writes_one_json_object_per_line(capsys: pytest.CaptureFixture[str]) -> None:
    """Each log call is one JSON line with ts_ns, level, service, robot, msg and the extra fields."""
    log = ServiceLogger("ik", "mule3", "info")
    log.debug("hidden")
    log.warning("hello", leg="left_front", count=2)
    log.close()
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1
    line = json.loads(lines[0])
    assert isinstance(line.pop("ts_ns"), int)
    assert line == {
        "level": "warning",
        "service": "ik",
        "robot": "mule3",
        "msg": "hello",
        "leg": "left_front",
        "count": 2,
    }


@pytest.mark.integration
def test_publish_subscribe_validates_and_counts_invalid(
    router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """A subscriber gets valid samples as models; an invalid sample is counted and does not stop it."""
    received: list[JointState] = []
    got = threading.Event()

    def on_state(message: JointState) -> None:
        received.append(message)
        got.set()

    def setup(ctx: ServiceContext) -> None:
        ctx.subscribe(STATE_JOINTS, JointState, on_state)

    with started_service("fk", service_args(router, "--robot", "frame1"), setup, follow_clock=False) as ctx:
        tokens.wait("mulebot/frame1/alive/fk", WAIT_S)
        zenoh_client.put("mulebot/frame1/state/joints", b'{"stamp_ns": -1}')
        state = JointState(stamp_ns=7, position_rad={"left_front_hip": 0.25})
        zenoh_client.put("mulebot/frame1/state/joints", state.model_dump_json())
        assert got.wait(WAIT_S)
        assert received == [state]
        assert ctx.counters["invalid:mulebot/frame1/state/joints"] == 1


@pytest.mark.integration
def test_publishers_block_on_command_and_state_keys(router: str) -> None:
    """cmd/ and state/ publishers use congestion control BLOCK, other keys DROP, all application/json."""
    with started_service("gait", service_args(router, "--robot", "frame2"), lambda ctx: None) as ctx:
        assert ctx.publisher(CMD_FEET).congestion_control == zenoh.CongestionControl.BLOCK
        assert ctx.publisher(STATE_JOINTS).congestion_control == zenoh.CongestionControl.BLOCK
        assert ctx.publisher(VIZ_TF).congestion_control == zenoh.CongestionControl.DROP
        assert str(ctx.publisher(VIZ_TF).encoding) == "application/json"
        assert ctx.key(CMD_FEET) == "mulebot/frame2/cmd/feet"
        with pytest.raises(UnknownNameError):
            ctx.key("mulebot/<robot>/nope")


@pytest.mark.integration
def test_now_ns_follows_the_published_sim_clock(router: str, zenoh_client: zenoh.Session, tokens: TokenWatch) -> None:
    """ctx.now_ns() is wall time until the sim clock is published, then the sim stamp."""
    with started_service("gait", service_args(router, "--robot", "frame3"), lambda ctx: None) as ctx:
        tokens.wait("mulebot/frame3/alive/gait", WAIT_S)
        assert ctx.now_ns() > 10**18
        clock = SimClock(stamp_ns=123_000, step=123, real_time_factor=1.0)
        zenoh_client.put(ctx.key(CLOCK), clock.model_dump_json())
        poll_until(lambda: ctx.now_ns() == 123_000, WAIT_S)  # Zenoh keeps the newest sample; now_ns reads it
        assert ctx.now_ns() == 123_000


@pytest.mark.integration
def test_query_handler_errors_become_typed_error_replies(
    router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """A MulebotError gives its own code, any other exception 'internal', no payload 'invalid_json'."""

    def handler(request: FkRequest) -> FkReply:
        if "left_front_hip" in request.joints:
            raise MulebotError("deliberate", where="here")
        raise RuntimeError("boom")

    def setup(ctx: ServiceContext) -> None:
        declare_json_queryable(ctx, "mulebot/fk", FkRequest, handler)

    with started_service("fk", service_args(router, "--robot", "frame4"), setup) as ctx:
        tokens.wait("mulebot/frame4/alive/fk", WAIT_S)
        cases = [
            ({"joints": {"left_front_hip": 0.0}}, "mulebot_error"),
            ({"joints": {"left_arm_elbow": 0.0}}, "internal"),
        ]
        for payload, code in cases:
            with pytest.raises(ServiceError) as caught:
                query_json(zenoh_client, "mulebot/fk", payload)
            assert caught.value.details["reply"]["error"] == code
        assert caught.value.details["reply"]["message"] == "RuntimeError: boom"
        error = next(iter(zenoh_client.get("mulebot/fk", timeout=WAIT_S))).err
        assert error is not None and json.loads(error.payload.to_bytes())["error"] == "invalid_json"
        assert ctx.counters["query_error:mulebot/fk:internal"] == 1


@pytest.mark.integration
def test_query_json_without_a_service_raises_service_error(zenoh_client: zenoh.Session) -> None:
    """A query nobody answers raises ServiceError naming the key, after the timeout."""
    with pytest.raises(ServiceError, match="no reply"):
        query_json(zenoh_client, "mulebot/ik/arm", {"arm": "left", "tool": [0.3, 0.125, 0.0]}, timeout_s=0.2)


@pytest.mark.integration
def test_alive_key_answers_service_health(router: str, zenoh_client: zenoh.Session, tokens: TokenWatch) -> None:
    """A get on a service's liveliness key answers its ServiceHealth (name, robot, pid, version)."""
    with started_service("fk", service_args(router, "--robot", "frame5"), lambda ctx: None):
        tokens.wait("mulebot/frame5/alive/fk", WAIT_S)
        health = query_json(zenoh_client, "mulebot/frame5/alive/fk", b"", reply_model=ServiceHealth)
    assert (health.service, health.robot, health.pid) == ("fk", "frame5", os.getpid())


@pytest.mark.integration
def test_setup_failure_exits_non_zero(router: str, capsys: pytest.CaptureFixture[str]) -> None:
    """An exception in setup is logged and run_service returns 1 without declaring the token."""

    def setup(ctx: ServiceContext) -> None:
        raise RuntimeError("cannot start")

    assert run_service("fk", service_args(router, "--robot", "frame6"), setup) == 1
    logged = [json.loads(line) for line in capsys.readouterr().err.splitlines()]
    assert logged[-1]["msg"] == "service failed" and "cannot start" in logged[-1]["traceback"]


@pytest.mark.integration
def test_sigint_stops_a_service_process_cleanly(router: str, tokens: TokenWatch) -> None:
    """python -m mulebot.services.fk exits 0 on SIGINT and its liveliness token disappears."""
    command = [sys.executable, "-m", "mulebot.services.fk", "--connect", router, "--robot", "frame7"]
    process = subprocess.Popen(command, cwd=REPO, env=python_env(), stderr=subprocess.DEVNULL)
    try:
        tokens.wait("mulebot/frame7/alive/fk")
        os.kill(process.pid, signal.SIGINT)
        assert process.wait(WAIT_S) == 0
        tokens.wait_gone("mulebot/frame7/alive/fk")
    finally:
        stop_process(process)


@pytest.mark.integration
def test_a_closed_context_drops_publishes_and_declares_no_publisher(router: str) -> None:
    """After close (a callback still running at shutdown), publish drops and counts; publisher raises."""
    with started_service("gait", service_args(router, "--robot", "frame8"), lambda ctx: None) as ctx:
        ctx.publish(STATE_JOINTS, JointState(stamp_ns=1, position_rad={"left_front_hip": 0.1}))
    ctx.publish(STATE_JOINTS, JointState(stamp_ns=2, position_rad={"left_front_hip": 0.2}))
    ctx.publish(VIZ_TF, JointState(stamp_ns=3, position_rad={"left_front_hip": 0.3}))
    assert ctx.counters["dropped_closing"] == 2
    with pytest.raises(ServiceError, match="closing"):
        ctx.publisher(CMD_FEET)


class _HeldCallback:
    """A joint-state callback that takes its publisher, then holds until ``go`` before publishing on it."""

    def __init__(self) -> None:
        self.entered, self.go = threading.Event(), threading.Event()

    def setup(self, ctx: ServiceContext) -> None:
        publisher = ctx.publisher(VIZ_TF)

        def on_joints(state: JointState) -> None:
            self.entered.set()
            self.go.wait(WAIT_S)
            publisher.put(state.model_dump_json())

        ctx.subscribe(STATE_JOINTS, JointState, on_joints)


@pytest.mark.integration
def test_close_waits_for_a_callback_still_publishing(
    router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """A subscriber callback still running when the service closes keeps its publisher until it returns: what it
    publishes goes out, and the close is clean."""
    held, received = _HeldCallback(), threading.Event()
    failures: list[BaseException] = []
    out = zenoh_client.declare_subscriber("mulebot/frame9/viz/tf", lambda _sample: received.set())
    state = JointState(stamp_ns=1, position_rad={"left_front_hip": 0.1})
    try:
        with started_service("fk", service_args(router, "--robot", "frame9"), held.setup, follow_clock=False) as ctx:
            tokens.wait("mulebot/frame9/alive/fk", WAIT_S)
            assert poll_until(lambda: has_match(ctx.publisher(VIZ_TF)), WAIT_S)
            zenoh_client.put("mulebot/frame9/state/joints", state.model_dump_json())
            assert held.entered.wait(WAIT_S)
            closer = threading.Thread(target=lambda: _collect_failure(ctx.close, failures))
            closer.start()
            tokens.wait_gone("mulebot/frame9/alive/fk")  # the close has begun: the token goes first
            held.go.set()
            closer.join(WAIT_S)
            assert not closer.is_alive() and failures == []
            assert received.wait(WAIT_S)
            assert ctx.counters["callback_error:mulebot/frame9/state/joints"] == 0
    finally:
        held.go.set()
        out.undeclare()  # type: ignore[no-untyped-call]


def _collect_failure(call: Callable[[], None], failures: list[BaseException]) -> None:
    try:
        call()
    except BaseException as exc:
        failures.append(exc)


@pytest.mark.integration
def test_every_declaration_is_recorded_in_order(router: str) -> None:
    """The context records each subscriber, publisher, queryable and token with its concrete key, once; a cached
    publisher asked for with another congestion control is refused."""

    def setup(ctx: ServiceContext) -> None:
        ctx.subscribe(STATE_JOINTS, JointState, lambda _state: None)
        ctx.declare_subscriber("mulebot/**")
        ctx.publisher(CMD_FEET)
        ctx.publisher(CMD_FEET)
        declare_json_queryable(ctx, "mulebot/fk", FkRequest, solve_fk)

    with started_service("fk", service_args(router, "--robot", "frame10"), setup) as ctx:
        declared = [(d.role, d.key_expr) for d in ctx.declarations]
        with pytest.raises(ServiceError, match="is published with"):
            ctx.publisher(CMD_FEET, congestion_control=zenoh.CongestionControl.DROP)
    assert declared == [
        ("subscriber", "mulebot/frame10/clock"),
        ("subscriber", "mulebot/frame10/state/joints"),
        ("subscriber", "mulebot/**"),
        ("publisher", "mulebot/frame10/cmd/feet"),
        ("queryable", "mulebot/fk"),
        ("queryable", "mulebot/frame10/alive/fk"),
        ("liveliness", "mulebot/frame10/alive/fk"),
    ]


STOPPED_BY_A_THREADS_SIGNAL = """
import signal, threading
from mulebot.bus import SignalStop, wait_for_stop
class Stop(threading.Event):
    entered = threading.Event()
    def wait(self, timeout=None):
        self.entered.set()  # the main thread keeps the GIL from here until it blocks in the wait below
        return super().wait(timeout)
stop = Stop()
SignalStop(lambda _signum: stop.set(), (signal.SIGTERM,))
def other_thread():
    stop.entered.wait()  # readiness, not time: the main thread is in its wait
    signal.pthread_kill(threading.get_ident(), signal.SIGTERM)  # delivered to this thread, not the main one
threading.Thread(target=other_thread).start()
wait_for_stop(stop)
print("stopped")
"""
"""The subprocess's own bound (``timeout``) is met only by a wait that never runs the handler."""


def test_a_sigterm_delivered_to_another_thread_still_stops_the_wait() -> None:
    """The kernel may hand a process's SIGTERM to any of its threads (Zenoh's, mostly): the main thread, waiting in
    ``wait_for_stop``, still runs the handler and returns (blocked in a bare ``Event.wait()`` it would not)."""
    done = subprocess.run(
        [sys.executable, "-c", STOPPED_BY_A_THREADS_SIGNAL], env=python_env(), capture_output=True, timeout=30
    )
    assert done.returncode == 0 and done.stdout == b"stopped\n", done.stderr.decode()[-500:]


HANGING_CLEANUP = """
import argparse, sys, threading
from mulebot.bus import add_service_flags, run_service
class Hangs:
    def undeclare(self):
        threading.Event().wait()  # a close that never returns
def setup(ctx):
    ctx.keep(Hangs())
parser = argparse.ArgumentParser()
add_service_flags(parser)
sys.exit(run_service("fk", parser.parse_args(sys.argv[1:]), setup, follow_clock=False))
"""


@pytest.mark.integration
def test_a_stopped_service_whose_cleanup_hangs_still_exits(router: str, tokens: TokenWatch) -> None:
    """SIGTERM to a service whose cleanup never finishes: the bound ends the process with its exit code, and it
    says so (a killed supervisor's children close towards peers that are going away too)."""
    command = [sys.executable, "-c", HANGING_CLEANUP, "--connect", router, "--robot", "frame9"]
    process = subprocess.Popen(command, cwd=REPO, env=python_env(), stderr=subprocess.PIPE)
    try:
        tokens.wait("mulebot/frame9/alive/fk")
        os.kill(process.pid, signal.SIGTERM)
        _, stderr = process.communicate(timeout=WAIT_S)  # the bound only ends a failing run
        assert process.returncode == 0
        assert "cleanup did not finish" in stderr.decode()
    finally:
        stop_process(process)


SIGNALLED_INSIDE_THE_EVENTS_LOCK = """
import signal, threading
from mulebot.bus import SignalStop, wait_for_stop
stop = threading.Event()
SignalStop(lambda _signum: stop.set(), (signal.SIGTERM,))
with stop._cond:  # what Event.wait holds while it looks at the flag: the handler runs here, on this thread
    signal.raise_signal(signal.SIGTERM)
wait_for_stop(stop)
print("stopped")
"""
"""With a handler that sets the event itself, the script waits for a lock it holds; the bound only ends that."""


def test_a_signal_inside_the_stop_events_own_lock_still_stops() -> None:
    """A SIGTERM whose handler runs while the main thread is inside the stop event's lock (as in
    ``Event.wait``): the handler only queues the signal, so nothing waits for itself and the wait returns (a
    handler that called ``Event.set()`` there hung a killed supervisor's child)."""
    done = subprocess.run(
        [sys.executable, "-c", SIGNALLED_INSIDE_THE_EVENTS_LOCK], env=python_env(), capture_output=True, timeout=30
    )
    assert done.returncode == 0 and done.stdout == b"stopped\n", done.stderr.decode()[-500:]
