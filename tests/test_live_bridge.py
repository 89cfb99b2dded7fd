"""``mulebot live`` against a walking robot: a WebSocket client speaking ``foxglove.sdk.v1`` (a small one on
``websockets``) sees ``/tf`` move ``base_link``, drives with a client-published twist, sees the measured speed follow
and the dead man's stop, and gets a clear answer to malformed publishes and bad service calls."""

from __future__ import annotations

import json
import queue
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import IO, Any

import pytest
import zenoh
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms as FrameTransformsPb
from websockets.sync.client import connect
from websockets.sync.connection import Connection
from websockets.typing import Subprotocol

from mulebot.apps.live.bridge import SERVICE_NAMES, TOPICS
from mulebot.apps.live.teleop import measured_velocity
from mulebot.robot.model import build_model
from mulebot.schemas.commands import VelocityCommand
from mulebot.schemas.registry import CMD_VELOCITY, key_for
from mulebot.schemas.sim import SimControlReply
from mulebot.schemas.state import BaseState
from tests.zenoh_fixtures import REPO, TokenWatch, python_env, service_process, stop_process

pytestmark = [pytest.mark.integration, pytest.mark.sim]

ROBOT = "livetest"
WAIT_S = 60.0
"""Bounds a failing run only; the waits end on what they wait for."""
SUBPROTOCOL = Subprotocol("foxglove.sdk.v1")


@dataclass
class Data:
    """A server message-data frame: which subscription, its log time, its payload."""

    subscription: int
    log_time_ns: int
    payload: bytes


class FoxgloveClient:
    """Just enough of the Foxglove WebSocket protocol (v1) to subscribe, client-publish and call services."""

    def __init__(self, ws: Connection) -> None:
        self.ws = ws
        self.channels: dict[str, dict[str, Any]] = {}
        self.services: dict[str, int] = {}
        self.statuses: list[dict[str, Any]] = []
        self._next_sub = 1
        self._next_call = 1
        info = self._json()
        assert info["op"] == "serverInfo" and "clientPublish" in info["capabilities"], info
        while not (self.channels and self.services):
            self.next()

    def _json(self) -> dict[str, Any]:
        message = self.ws.recv(timeout=WAIT_S)
        assert isinstance(message, str), message[:20]
        decoded: dict[str, Any] = json.loads(message)
        return decoded

    def next(self) -> Data | dict[str, Any]:
        """The next server message: message data, or a JSON message (advertisements and statuses are kept)."""
        message = self.ws.recv(timeout=WAIT_S)
        if isinstance(message, bytes):
            if message[0] == 1:
                subscription, log_time = struct.unpack_from("<IQ", message, 1)
                return Data(subscription, log_time, message[13:])
            return {"op": f"binary{message[0]}", "data": message[1:]}
        decoded: dict[str, Any] = json.loads(message)
        if decoded["op"] == "advertise":
            self.channels.update({c["topic"]: c for c in decoded["channels"]})
        elif decoded["op"] == "advertiseServices":
            self.services.update({s["name"]: s["id"] for s in decoded["services"]})
        elif decoded["op"] == "status":
            self.statuses.append(decoded)
        return decoded

    def subscribe(self, topic: str) -> int:
        """Subscribe ``topic``; the subscription id."""
        sub = self._next_sub
        self._next_sub += 1
        channel_id = self.channels[topic]["id"]
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel_id}]}))
        return sub

    def advertise(self, channel_id: int, topic: str, schema_name: str = "geometry_msgs/Twist") -> None:
        """Advertise a client channel (JSON)."""
        channel = {"id": channel_id, "topic": topic, "encoding": "json", "schemaName": schema_name}
        self.ws.send(json.dumps({"op": "advertise", "channels": [channel]}))

    def publish(self, channel_id: int, payload: bytes) -> None:
        """Client message data on a channel this client advertised."""
        self.ws.send(struct.pack("<BI", 1, channel_id) + payload)

    def call(self, service: str | int, payload: bytes) -> tuple[bool, str]:
        """Call a service (by name, or by a raw id); (True, response) or (False, the failure's message)."""
        service_id = self.services[service] if isinstance(service, str) else service
        call_id = self._next_call
        self._next_call += 1
        encoding = b"json"
        self.ws.send(struct.pack("<BIII", 2, service_id, call_id, len(encoding)) + encoding + payload)
        for _ in range(100_000):  # bounded: data frames interleave until the answer
            message = self.next()
            if isinstance(message, Data):
                continue
            if message["op"] == "binary3":
                _sid, cid, length = struct.unpack_from("<III", message["data"])
                if cid == call_id:
                    return True, message["data"][12 + length :].decode()
            if message["op"] == "serviceCallFailure" and message["callId"] == call_id:
                return False, str(message["message"])
        raise AssertionError("no answer to the service call")

    def wait_status(self, fragment: str, level: int | None = None) -> dict[str, Any]:
        """The first status message (already seen or next) whose text holds ``fragment`` (at ``level``: 0 info,
        1 warning, 2 error)."""
        for _ in range(100_000):
            found = [s for s in self.statuses if fragment in s["message"] and level in (None, s["level"])]
            if found:
                return found[0]
            self.next()
        raise AssertionError(f"no status with {fragment!r}; statuses: {self.statuses}")


@contextmanager
def foxglove_client(url: str) -> Iterator[FoxgloveClient]:
    """A connected client that has seen the server's info, channels and services."""
    with connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        yield FoxgloveClient(ws)


def _read_url(out: IO[bytes], process: subprocess.Popen[bytes]) -> str:
    line = out.readline().decode()
    if not line.startswith("mulebot live: ws://"):
        raise AssertionError(f"mulebot live did not start (exit {process.poll()}): {line!r}")
    return line.split()[2]


@pytest.fixture(scope="module")
def live(router: str, tokens: TokenWatch) -> Iterator[str]:
    """sim, ik and gait as child processes, and ``mulebot live --port 0``; yields the bridge's ws:// URL."""
    with (
        service_process("sim", router, tokens, robot=ROBOT),
        service_process("ik", router, tokens, robot=ROBOT),
        service_process("gait", router, tokens, robot=ROBOT),
        tempfile.TemporaryFile() as log,
    ):
        command = [sys.executable, "-m", "mulebot.cli", "live", "--connect", router, "--robot", ROBOT, "--port", "0"]
        process = subprocess.Popen(command, cwd=REPO, env=python_env(), stdout=subprocess.PIPE, stderr=log)
        try:
            assert process.stdout is not None
            yield _read_url(process.stdout, process)  # printed once the server listens and the bus is declared
            assert process.poll() is None, "the bridge died"
        finally:
            assert stop_process(process) == 0
            log.seek(0)
            assert b"Traceback" not in log.read()


def _base_x(client: FoxgloveClient, tf_sub: int) -> float:
    """The world → base_link x of the next ``/tf`` message that has one (every one poses every URDF link)."""
    while True:
        message = client.next()
        if isinstance(message, Data) and message.subscription == tf_sub:
            tf = FrameTransformsPb()
            tf.ParseFromString(message.payload)
            children = {t.child_frame_id for t in tf.transforms}
            assert children - {"base_link"} == {j.child for j in build_model().joints}
            base = [t for t in tf.transforms if t.parent_frame_id == "world"]
            if base:  # none before the bridge has seen a base state
                return float(base[0].translation.x)


def test_tf_moves_with_a_twist_and_stops_after_the_dead_mans_timeout(live: str, zenoh_client: zenoh.Session) -> None:
    """A twist on ``/cmd_vel`` reaches ``cmd/velocity``; base_link moves forward on ``/tf`` and the measured speed
    follows; when the twists stop, the bridge sends a zero and the robot slows down."""
    commands: queue.Queue[VelocityCommand] = queue.Queue()
    subscriber = zenoh_client.declare_subscriber(
        key_for(CMD_VELOCITY, robot=ROBOT),
        lambda s: commands.put(VelocityCommand.model_validate_json(s.payload.to_bytes())),
    )
    try:
        with foxglove_client(live) as client:
            _walk_and_stop(client, commands)
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]


def _walk_and_stop(client: FoxgloveClient, commands: queue.Queue[VelocityCommand]) -> None:
    """Trot at 0.2 m/s by twists until base_link has moved and the speed shows; stop sending; see the stop."""
    tf_sub, base_sub = client.subscribe("/tf"), client.subscribe("/base")
    ok, reply = client.call("gait/set", b'{"gait": "trot"}')
    assert ok and json.loads(reply)["gait"] == "trot", reply
    start_x = _base_x(client, tf_sub)
    client.advertise(7, "/cmd_vel")
    twist = json.dumps({"linear": {"x": 0.2, "y": 0, "z": 0}, "angular": {"x": 0, "y": 0, "z": 0}}).encode()
    speeds: list[float] = []
    next_twist = 0.0
    deadline = time.monotonic() + 3 * WAIT_S
    while not (speeds and max(speeds) > 0.08 and _base_x(client, tf_sub) > start_x + 0.1):
        assert time.monotonic() < deadline, f"the robot did not walk: speeds {speeds[-10:]}"
        if time.monotonic() >= next_twist:  # the Teleop panel's publish rate, 10 Hz
            client.publish(7, twist)
            next_twist = time.monotonic() + 0.1
        message = client.next()
        if isinstance(message, Data) and message.subscription == base_sub:
            speeds.append(measured_velocity(BaseState.model_validate_json(message.payload)).vx_m_s)
    _see_the_stop(client, commands, base_sub)


def _see_the_stop(client: FoxgloveClient, commands: queue.Queue[VelocityCommand], base_sub: int) -> None:
    """The twists were on cmd/velocity; they stopped: the dead man's zero follows, and the robot slows down."""
    sent = commands.get(timeout=WAIT_S)
    assert sent.vx_m_s == pytest.approx(0.2) and sent.yaw_rate_rad_s == 0.0
    while not (sent.vx_m_s == 0.0 and sent.yaw_rate_rad_s == 0.0):  # the twists stopped: the dead man's zero
        sent = commands.get(timeout=WAIT_S)
    client.wait_status("dead man")
    slow: list[float] = []
    while not slow or abs(slow[-1]) > 0.03:  # and the measured speed falls
        assert len(slow) < 100_000, "the robot did not slow down"
        message = client.next()
        if isinstance(message, Data) and message.subscription == base_sub:
            slow.append(measured_velocity(BaseState.model_validate_json(message.payload)).vx_m_s)


def test_the_urdf_and_the_state_channels_carry_their_schemas(live: str) -> None:
    """``/robot_description`` carries the URDF; the JSON channels name their mulebot schema and carry it."""
    with foxglove_client(live) as client:
        assert set(client.channels) == set(TOPICS) and set(client.services) == set(SERVICE_NAMES)
        for topic, schema in (("/base", "mulebot.BaseState"), ("/joint_states", "mulebot.JointState"),
                              ("/contacts", "mulebot.FootContacts"), ("/mission/stage", "mulebot.MissionStage"),
                              ("/gait", "mulebot.GaitCommand"), ("/scene", "foxglove.SceneUpdate"),
                              ("/mission/result", "mulebot.MissionResult")):  # fmt: skip
            channel = client.channels[topic]
            assert channel["schemaName"] == schema and channel["encoding"] == "json"
            assert channel["schemaEncoding"] == "jsonschema" and json.loads(channel["schema"])["type"] == "object"
        sub = client.subscribe("/robot_description")
        while True:
            message = client.next()
            if isinstance(message, Data) and message.subscription == sub:
                assert json.loads(message.payload)["data"].startswith("<?xml")
                break


def test_malformed_publishes_get_an_error_status_and_the_bridge_goes_on(live: str) -> None:
    """Malformed twists (not JSON, a string, NaN), an unread topic and an unadvertised channel each get a status
    that names what was wrong."""
    with foxglove_client(live) as client:
        client.advertise(3, "/cmd_vel")
        client.publish(3, b"{not json")
        assert client.wait_status("not a geometry_msgs/Twist")["level"] == 2  # error
        client.publish(3, b'{"linear": {"x": "fast"}}')
        client.wait_status("linear.x")
        client.publish(3, b'{"linear": {"x": NaN}}')
        client.wait_status("finite number")
        client.publish(77, b'{"linear": {"x": 0.1}}')  # a channel this client never advertised: the SDK answers
        client.wait_status("Unknown channel ID: 77")
        client.advertise(4, "/elsewhere", "std_msgs/String")
        client.wait_status("'/elsewhere' is not read", level=1)  # the advertisement: a warning
        client.publish(4, b'{"data": "hi"}')
        client.wait_status("'/elsewhere' is not read", level=2)  # its message: an error


def test_unknown_services_and_bad_arguments_get_a_call_failure_and_good_calls_still_work(live: str) -> None:
    """An unknown service id, bad arguments to each service and a missing mission service each get a call
    failure that names what was wrong; good calls after them are answered."""
    with foxglove_client(live) as client:
        ok, message = client.call(999, b"{}")
        assert not ok and message, message
        ok, message = client.call("gait/set", b'{"gait": "moonwalk"}')
        assert not ok and "gait" in message, message
        ok, message = client.call("sim/spawn_parcel", b'{"mass_kg": -1}')
        assert not ok and "mass_kg" in message, message
        ok, message = client.call("sim/reset", b"[1, 2")
        assert not ok and "sim/reset" in message, message
        ok, message = client.call("mission/deliver", b'{"parcel_mass_kg": 5}')
        assert not ok and "parcel_mass_kg" in message, message
        ok, message = client.call("mission/status", b"{}")  # no mission service in this stack
        assert not ok and "mission/status: no reply" in message, message
        ok, reply = client.call("sim/spawn_parcel", b'{"position_m": [1.0, 0.5, 0.1]}')
        assert ok and SimControlReply.model_validate_json(reply).ok, reply
        ok, reply = client.call("sim/reset", b"")
        assert ok and SimControlReply.model_validate_json(reply).ok, reply
        ok, reply = client.call("gait/set", b'{"gait": "stand"}')
        assert ok, reply
