"""The sim node over real Zenoh: `python -m mulebot.services.sim` as a child process behind a router started by
the test."""

from __future__ import annotations

import itertools
import math
import subprocess
import threading
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import zenoh

from mulebot.bus import query_json
from mulebot.errors import ServiceError
from mulebot.robot.names import ARM_JOINTS, LEGS
from mulebot.robot.pose import stand_leg_targets
from mulebot.schemas.commands import JointCommand
from mulebot.schemas.registry import (
    CLOCK,
    CMD_JOINTS,
    SIM_CONTROL,
    STATE_BASE,
    STATE_CONTACTS,
    STATE_JOINTS,
    STATE_OBJECTS,
    key_for,
)
from mulebot.schemas.sim import SimControlReply
from mulebot.schemas.state import BaseState, FootContacts, JointState, ObjectStates, SimClock
from mulebot.sim.world import SimWorld
from tests.zenoh_fixtures import TokenWatch, service_process, stop_process

pytestmark = [pytest.mark.integration, pytest.mark.sim]

ROBOT = "simtest"
WAIT_S = 20.0
ARM_COMMANDS = 600
"""More arm commands than a default FIFO channel (256) holds."""
STREAMS: dict[str, type[Any]] = {STATE_JOINTS: JointState, STATE_BASE: BaseState, STATE_CONTACTS: FootContacts}
STREAMS[CLOCK] = SimClock


class Streams:
    """Every sample of the sim's four output keys, parsed, in arrival order."""

    def __init__(self, session: zenoh.Session) -> None:
        self.samples: dict[str, list[Any]] = {p: [] for p in STREAMS}
        self._changed = threading.Condition()
        self._subscribers = [
            session.declare_subscriber(key_for(p, robot=ROBOT), self._collector(p, model))
            for p, model in STREAMS.items()
        ]

    def _collector(self, pattern: str, model: type[Any]) -> Callable[[zenoh.Sample], None]:
        def on_sample(sample: zenoh.Sample) -> None:
            message = model.model_validate_json(sample.payload.to_bytes())
            with self._changed:
                self.samples[pattern].append(message)
                self._changed.notify_all()

        return on_sample

    def clear(self) -> None:
        with self._changed:
            for samples in self.samples.values():
                samples.clear()

    def reset_sim(self, session: zenoh.Session, **pose: Any) -> SimControlReply:
        """Reset the sim, wait for its stamp-0 state on every key (so nothing older is in flight), then clear."""
        reply = control(session, op="reset", **pose)
        for pattern in STREAMS:
            self.wait(pattern, lambda s: any(m.stamp_ns == 0 for m in s))
        self.clear()
        return reply

    def wait(self, pattern: str, ready: Callable[[list[Any]], bool]) -> list[Any]:
        """Block (at most WAIT_S) until ``ready(samples of pattern)``; return a copy of them."""
        with self._changed:
            if not self._changed.wait_for(lambda: ready(self.samples[pattern]), WAIT_S):
                raise TimeoutError(f"{pattern}: condition not met; have {len(self.samples[pattern])} samples")
            return list(self.samples[pattern])

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()  # type: ignore[no-untyped-call]


@pytest.fixture(scope="module")
def sim(router: str, tokens: TokenWatch) -> Iterator[subprocess.Popen[bytes]]:
    """`python -m mulebot.services.sim` in lock-step on the module's router, ready (its liveliness token is up)."""
    extra = ["--sim-mode", "lockstep", "--log-level", "warning"]
    with service_process("sim", router, tokens, extra, robot=ROBOT) as process:
        yield process


@pytest.fixture
def streams(sim: subprocess.Popen[bytes], zenoh_client: zenoh.Session) -> Iterator[Streams]:
    """Subscribers on the sim's outputs, routed (one step seen), then the sim reset to lock-step at zero."""
    collected = Streams(zenoh_client)
    control(zenoh_client, op="set_mode", mode="lockstep")
    control(zenoh_client, op="step", steps=4)
    collected.wait(CLOCK, bool)
    collected.reset_sim(zenoh_client)
    yield collected
    collected.close()


def control(session: zenoh.Session, **request: Any) -> SimControlReply:
    """One sim/control query."""
    return query_json(session, key_for(SIM_CONTROL, robot=ROBOT), request, reply_model=SimControlReply)


def command_legs(session: zenoh.Session, targets: dict[str, float], stamp_ns: int) -> None:
    """Publish leg targets on cmd/joints/legs."""
    message = JointCommand(stamp_ns=stamp_ns, group="legs", position_rad=targets, source="test")
    session.put(key_for(CMD_JOINTS["legs"], robot=ROBOT), message.model_dump_json())


def test_publishes_every_stream_at_250_hz_of_sim_time(streams: Streams, zenoh_client: zenoh.Session) -> None:
    """1000 lock-step steps (1 s of sim time) publish 250 samples on each key, 4 ms apart, before the reply."""
    reply = control(zenoh_client, op="step", steps=1000)
    assert reply.ok and reply.step == 1000 and reply.stamp_ns == 1_000_000_000
    for pattern in STREAMS:
        samples = streams.wait(pattern, lambda s: len(s) >= 250)
        stamps = [s.stamp_ns for s in samples]
        assert stamps == [4_000_000 * (k + 1) for k in range(250)]
    clocks = streams.wait(CLOCK, bool)
    assert [c.step for c in clocks] == [4 * (k + 1) for k in range(250)]
    contacts = streams.wait(STATE_CONTACTS, bool)[-1]
    assert all(contacts.feet[leg].in_contact for leg in LEGS)


def test_free_running_mode_advances_and_keeps_the_sim_time_rate(streams: Streams, zenoh_client: zenoh.Session) -> None:
    """In free mode the sim advances on its own, still publishing every 4 ms of sim time; lock-step stops it."""
    control(zenoh_client, op="set_mode", mode="free")
    samples = streams.wait(CLOCK, lambda s: len(s) >= 100)
    stopped = control(zenoh_client, op="set_mode", mode="lockstep")
    stamps = [c.stamp_ns for c in samples[:100]]
    assert all(b - a == 4_000_000 for a, b in itertools.pairwise(stamps))
    assert stopped.step >= 400
    assert control(zenoh_client, op="status").step == stopped.step


def test_control_step_pause_resume_reset(streams: Streams, zenoh_client: zenoh.Session) -> None:
    """step, pause, resume, reset (to a pose) and set_mode do what they say; a step while running is refused."""
    assert control(zenoh_client, op="status").step == 0
    assert control(zenoh_client, op="step", steps=10).step == 10
    running = control(zenoh_client, op="set_mode", mode="realtime")
    assert running.mode == "realtime" and not running.paused
    refused = control(zenoh_client, op="step", steps=3)
    assert not refused.ok and "paused or in lockstep" in refused.message
    paused = control(zenoh_client, op="pause")
    assert paused.paused
    assert control(zenoh_client, op="step", steps=5).step == paused.step + 5  # nothing moved in between
    assert control(zenoh_client, op="resume").paused is False
    streams.wait(CLOCK, lambda s: bool(s) and s[-1].step > paused.step + 5)
    control(zenoh_client, op="set_mode", mode="lockstep")
    reset = control(zenoh_client, op="reset", base_position_m=[1.0, 2.0, 0.172], base_yaw_rad=0.5)
    assert reset.ok and reset.step == 0 and reset.stamp_ns == 0
    base = next(m for m in streams.wait(STATE_BASE, lambda s: any(m.stamp_ns == 0 for m in s)) if m.stamp_ns == 0)
    assert base.position_m == pytest.approx((1.0, 2.0, 0.172), abs=1e-9)
    assert base.yaw_rad == pytest.approx(0.5, abs=1e-9)


def test_bad_control_requests_get_typed_errors(streams: Streams, zenoh_client: zenoh.Session) -> None:
    """A field that does not belong to the op, or an unknown op, gets an invalid_request error reply."""
    for request in ({"op": "step", "mode": "free"}, {"op": "fly"}, {"op": "set_mode"}):
        with pytest.raises(ServiceError) as caught:
            control(zenoh_client, **request)
        assert caught.value.details["reply"]["error"] == "invalid_request"


def bounce(k: int) -> dict[str, float]:
    """Leg targets of tick ``k`` of a crouch-and-rise: feet 0.16 ± 0.02 m below the hips, period 30 ticks."""
    return stand_leg_targets(foot_z_in_base_m=-0.16 + 0.02 * math.sin(2.0 * math.pi * k / 30.0))


def _lockstep_run(streams: Streams, session: zenoh.Session) -> list[JointState]:
    """Reset, then 60 times: command a crouch-and-rise of the legs, step 4; return the joint states."""
    streams.reset_sim(session)
    for k in range(60):
        command_legs(session, bounce(k), stamp_ns=4_000_000 * k)
        control(session, op="step", steps=4)
    return streams.wait(STATE_JOINTS, lambda s: len(s) >= 60)


def test_lockstep_over_zenoh_is_deterministic_and_equals_the_world(
    streams: Streams, zenoh_client: zenoh.Session
) -> None:
    """Two lock-step runs over Zenoh give identical joint states, equal to a SimWorld run in this process."""
    first = _lockstep_run(streams, zenoh_client)
    second = _lockstep_run(streams, zenoh_client)
    assert first == second
    with SimWorld() as world:
        for k in range(60):
            world.set_joint_targets(
                stand_leg_targets(foot_z_in_base_m=-0.16 + 0.02 * math.sin(2.0 * math.pi * k / 30.0))
            )
            world.step(4)
            assert first[k].stamp_ns == world.time_ns
            assert first[k].position_rad == world.joint_state().position_rad
    assert first[0].position_rad != first[29].position_rad


def test_watchdog_holds_the_stand_when_commands_stop(streams: Streams, zenoh_client: zenoh.Session) -> None:
    """A commanded crouch is followed; 0.25 s of sim time after the last command the legs go back to the stand."""
    crouch = stand_leg_targets(foot_z_in_base_m=-0.13)
    command_legs(zenoh_client, crouch, stamp_ns=0)
    control(zenoh_client, op="step", steps=200)
    crouched = streams.wait(STATE_JOINTS, lambda s: bool(s) and s[-1].stamp_ns == 200_000_000)[-1]
    assert all(crouched.position_rad[n] == pytest.approx(v, abs=0.02) for n, v in crouch.items())
    control(zenoh_client, op="step", steps=600)
    held = streams.wait(STATE_JOINTS, lambda s: bool(s) and s[-1].stamp_ns == 800_000_000)[-1]
    assert all(held.position_rad[n] == pytest.approx(v, abs=0.02) for n, v in stand_leg_targets().items())


def test_a_leg_command_from_before_a_reset_is_dropped(streams: Streams, zenoh_client: zenoh.Session) -> None:
    """A crouch stamped 0.4 s, sent just after a reset to sim time 0 (an answer to a state of the time before
    the reset), is never applied: the legs keep the stand. The same crouch stamped at the new time is followed."""
    control(zenoh_client, op="step", steps=400)
    streams.reset_sim(zenoh_client)
    crouch = stand_leg_targets(foot_z_in_base_m=-0.13)
    command_legs(zenoh_client, crouch, stamp_ns=400_000_000)
    control(zenoh_client, op="step", steps=100)
    kept = streams.wait(STATE_JOINTS, lambda s: bool(s) and s[-1].stamp_ns == 100_000_000)[-1]
    assert all(kept.position_rad[n] == pytest.approx(v, abs=0.02) for n, v in stand_leg_targets().items())
    command_legs(zenoh_client, crouch, stamp_ns=kept.stamp_ns)
    control(zenoh_client, op="step", steps=200)
    crouched = streams.wait(STATE_JOINTS, lambda s: bool(s) and s[-1].stamp_ns == 300_000_000)[-1]
    assert all(crouched.position_rad[n] == pytest.approx(v, abs=0.02) for n, v in crouch.items())


def test_sigterm_stops_the_sim_cleanly(router: str, tokens: TokenWatch) -> None:
    """A second sim (own robot id) started in real-time mode exits with code 0 on SIGTERM and drops its token."""
    with service_process("sim", router, tokens, ["--log-level", "warning"], robot="simterm") as process:
        assert stop_process(process) == 0
    tokens.wait_gone("mulebot/simterm/alive/sim")


def test_spawned_parcel_is_published_on_state_objects_until_reset(
    streams: Streams, zenoh_client: zenoh.Session
) -> None:
    """spawn_parcel drops a box that falls onto the ground and is reported on state/objects; reset removes it."""
    received: list[ObjectStates] = []
    subscriber = zenoh_client.declare_subscriber(
        key_for(STATE_OBJECTS, robot=ROBOT),
        lambda s: received.append(ObjectStates.model_validate_json(s.payload.to_bytes())),
    )
    try:
        reply = control(
            zenoh_client,
            op="spawn_parcel",
            parcel_size_m=[0.1, 0.2, 0.12],
            parcel_mass_kg=0.5,
            parcel_position_m=[0.5, 0.0, 0.1],
        )
        assert reply.ok and reply.message == "spawned parcel_0"
        control(zenoh_client, op="step", steps=1000)
        streams.wait(CLOCK, lambda s: bool(s) and s[-1].step >= 1000)
        for _ in range(100):  # bounded: the last sample arrives just after the step reply
            if received and received[-1].stamp_ns >= 1_000_000_000:
                break
            threading.Event().wait(0.05)
        parcel = received[-1].objects["parcel_0"]
        assert parcel.size_m == (0.1, 0.2, 0.12)
        assert parcel.position_m[2] == pytest.approx(0.06, abs=0.005)  # resting on the ground
        control(zenoh_client, op="reset")
        count = len(received)
        control(zenoh_client, op="step", steps=8)
        streams.wait(CLOCK, lambda s: bool(s) and s[-1].step >= 8)
        assert len(received) == count  # nothing tracked after the reset
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]
    with pytest.raises(ServiceError):
        control(zenoh_client, op="spawn_parcel", parcel_size_m=[0.1, 0.2, 0.12])  # mass and position missing


def test_arm_commands_a_stopped_sim_does_not_drain_never_stop_its_control(
    streams: Streams, zenoh_client: zenoh.Session
) -> None:
    """More arm commands than a FIFO channel holds, sent to the lock-step sim between steps (it drains them only
    when it steps): its control queries, on the same link after them, still answer, and at the next steps the
    newest command is the one followed (a ring keeps the newest)."""
    control(zenoh_client, op="step", steps=4)
    first = streams.wait(STATE_JOINTS, bool)[-1].position_rad
    hold = {name: first[name] for name in ARM_JOINTS}
    wrists_out = {**hold, **{name: hold[name] + 0.1 for name in ARM_JOINTS if name.endswith("_wrist")}}
    key = key_for(CMD_JOINTS["arms"], robot=ROBOT)
    for k in range(ARM_COMMANDS):
        targets = wrists_out if k == ARM_COMMANDS - 1 else hold
        message = JointCommand(stamp_ns=0, group="arms", position_rad=targets, source="test")
        zenoh_client.put(key, message.model_dump_json())
    assert control(zenoh_client, op="status").ok
    control(zenoh_client, op="step", steps=196)  # within the watchdog's 0.25 s of the commands' stamp
    moved = streams.wait(STATE_JOINTS, lambda s: bool(s) and s[-1].stamp_ns == 200_000_000)[-1]
    assert all(moved.position_rad[n] == pytest.approx(v, abs=0.03) for n, v in wrists_out.items())
