"""``mulebot live``: a live Foxglove bridge, the ``foxglove-sdk`` WebSocket server fed from the bus.

A client of the bus like any operator tool: it subscribes ``state/*``, ``cmd/gait``, ``cmd/velocity`` and
``mission/stage``, publishes ``cmd/velocity`` and ``cmd/gait``, and asks ``sim/control``. Open
``ws://127.0.0.1:8765`` in the Foxglove app or Lichtblick (docs/live.md). Channels:

- ``/robot_description``: the URDF (``{"data": <xml>}``, schema ``std_msgs/String``), again every 2 s;
- ``/tf``: ``foxglove.FrameTransforms`` (protobuf), world → base_link → every URDF link, from the measured base and
  joints by the viz core (:func:`mulebot.services.viz.transforms.frame_transforms`);
- ``/scene``: ``foxglove.SceneUpdate`` (JSON): terrain, parcels, support polygon and CoM (the viz core's scene);
- ``/joint_states``, ``/base``, ``/contacts``, ``/gait``, ``/cmd_velocity``, ``/mission/stage``,
  ``/mission/result``: the bus's
  messages as JSON, each with its pydantic JSON Schema.

The state streams come at the sim's tick rate; the bridge takes at most ``--state-rate-hz`` (``/tf`` and
``/joint_states``: ``--tf-rate-hz``) of each by arrival and parses none while no client subscribes what they feed.
What goes out is stamped with this process's wall clock (the messages keep their sim stamps inside), so a sim
reset, which sends sim time back to zero, does not leave the 3D panel on transforms from before it.

Client publish: a ``geometry_msgs/Twist`` in JSON on ``/cmd_vel`` (the Teleop panel) becomes ``cmd/velocity``
(bounded); when the twists stop for ``--deadman-s`` a zero is sent once. Services (JSON): ``sim/reset``,
``sim/spawn_parcel``, ``gait/set``, and ``mission/deliver``, ``mission/cancel``, ``mission/status`` (forwarded to
the mission service). A malformed publish gets a status message back, a bad service call an error
reply; neither stops the bridge.
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Final, TypeVar

import foxglove
import foxglove.messages as fm
from foxglove.channels import FrameTransformsChannel
from foxglove.websocket import (
    Capability,
    ChannelView,
    Client,
    ClientChannel,
    MessageSchema,
    ServerListener,
    Service,
    ServiceRequest,
    ServiceSchema,
    StatusLevel,
    WebSocketServer,
)
from pydantic import BaseModel

from mulebot.apps.live.bridge_core import (
    TWIST_TOPIC,
    BridgeInputError,
    ResetArgs,
    SetGaitArgs,
    SpawnParcelArgs,
    TwistDeadMan,
    TwistLimits,
    gait_command,
    parse_args,
    reset_request,
    service_schema_text,
    spawn_request,
    velocity_from_twist,
)
from mulebot.apps.live.gated import ingress_rates, subscribe_gated
from mulebot.apps.live.json_schema import foxglove_readable
from mulebot.apps.live.teleop import Velocity
from mulebot.bus import (
    ServiceContext,
    ServiceLogger,
    SignalStop,
    add_service_flags,
    bound_cleanup,
    open_session,
    query_json,
)
from mulebot.errors import MulebotError
from mulebot.robot.urdf import urdf_text
from mulebot.schemas.base import StrictModel
from mulebot.schemas.commands import GaitCommand, VelocityCommand
from mulebot.schemas.export import schema_for
from mulebot.schemas.foxglove import FrameTransforms, SceneUpdate
from mulebot.schemas.mission import (
    DeliverReply,
    DeliverRequest,
    MissionCancel,
    MissionResult,
    MissionStage,
    MissionStatus,
    MissionStatusRequest,
)
from mulebot.schemas.registry import (
    ALIVE,
    CLOCK,
    CMD_GAIT,
    CMD_VELOCITY,
    MISSION_CANCEL,
    MISSION_DELIVER,
    MISSION_RESULT,
    MISSION_STAGE,
    MISSION_STATUS,
    SIM_CONTROL,
    STATE_BASE,
    STATE_CONTACTS,
    STATE_JOINTS,
    STATE_OBJECTS,
)
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import BaseState, FootContacts, JointState, ObjectStates, SimClock
from mulebot.services.viz.core import VizCore
from mulebot.services.viz.scene import terrain_scene
from mulebot.terrain import Terrain, parse_terrain

NS_PER_S: Final = 1_000_000_000
DEFAULT_HOST: Final = "127.0.0.1"
DEFAULT_PORT: Final = 8765
REPEAT_S: Final = 2.0
"""The URDF and the terrain are sent again this often, for a client that subscribes late."""
DEADMAN_TICK_S: Final = 0.05
QUERY_TIMEOUT_S: Final = 10.0
URDF_SCHEMA: Final = {"type": "object", "properties": {"data": {"type": "string"}}, "required": ["data"]}
TOPICS: Final = (
    "/robot_description",
    "/tf",
    "/scene",
    "/joint_states",
    "/base",
    "/contacts",
    "/gait",
    "/cmd_velocity",
    "/mission/stage",
    "/mission/result",
)
"""Every channel the bridge serves."""
SERVICE_NAMES: Final = (
    "sim/reset",
    "sim/spawn_parcel",
    "gait/set",
    "mission/deliver",
    "mission/cancel",
    "mission/status",
)
ALIVE_TIMEOUT_S: Final = 2.0
SCENE_RATE_HZ: Final = 10.0
CLOCK_RATE_HZ: Final = 20.0
"""The sim clock is read this often (it stamps the commands the bridge sends; at the sim's rate it cost more than
the rest of the bridge)."""
UNGATED_HZ: Final = 1000.0
M = TypeVar("M", bound=BaseModel)


def configure(parser: argparse.ArgumentParser) -> None:
    """The bus flags, where to listen, the terrain to draw, rates and the dead man's timeout."""
    add_service_flags(parser)
    parser.add_argument("--host", default=DEFAULT_HOST, help=f"address to listen on (default {DEFAULT_HOST})")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0: any free)")
    parser.add_argument("--terrain", default="flat", help="the sim's terrain, to draw it (default flat)")
    parser.add_argument("--tf-rate-hz", type=float, default=30.0, help="/tf and /joint_states rate, Hz (default 30)")
    parser.add_argument("--state-rate-hz", type=float, default=50.0, help="state channels' rate, Hz (default 50)")
    parser.add_argument(
        "--deadman-s", type=float, default=0.5, help="stop when no twist came for this long, s (default 0.5)"
    )


@dataclass(frozen=True)
class BridgeConfig:
    """Where the server listens, what it draws, its rates and the dead man's timeout."""

    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    terrain: Terrain | None = None
    tf_rate_hz: float = 30.0
    state_rate_hz: float = 50.0
    deadman_s: float = 0.5
    limits: TwistLimits = field(default_factory=TwistLimits)

    def stream_rates_hz(self) -> dict[str, float]:
        """How many samples a second of each state stream the bridge takes (by arrival; the rest Zenoh drops)."""
        return {
            CLOCK: CLOCK_RATE_HZ,
            STATE_BASE: self.state_rate_hz,
            STATE_CONTACTS: self.state_rate_hz,
            STATE_JOINTS: self.tf_rate_hz,
            STATE_OBJECTS: SCENE_RATE_HZ,
        }


def _wall_time(stamp_ns: int) -> fm.Timestamp:
    return fm.Timestamp(sec=stamp_ns // NS_PER_S, nsec=stamp_ns % NS_PER_S)


def foxglove_transforms(tf: FrameTransforms, stamp_ns: int) -> fm.FrameTransforms:
    """The SDK's protobuf ``FrameTransforms`` of ``tf``, every transform stamped ``stamp_ns``."""
    stamp = _wall_time(stamp_ns)
    return fm.FrameTransforms(
        transforms=[
            fm.FrameTransform(
                timestamp=stamp,
                parent_frame_id=t.parent_frame_id,
                child_frame_id=t.child_frame_id,
                translation=fm.Vector3(x=t.translation.x, y=t.translation.y, z=t.translation.z),
                rotation=fm.Quaternion(x=t.rotation.x, y=t.rotation.y, z=t.rotation.z, w=t.rotation.w),
            )
            for t in tf.transforms
        ]
    )


def scene_json(scene: SceneUpdate, stamp_ns: int) -> dict[str, Any]:
    """``scene`` as Foxglove JSON, its entities and deletions stamped ``stamp_ns``."""
    out: dict[str, Any] = scene.model_dump(mode="json")
    stamp = {"sec": stamp_ns // NS_PER_S, "nsec": stamp_ns % NS_PER_S}
    for item in (*out["entities"], *out["deletions"]):
        item["timestamp"] = stamp
    return out


def _json_channel(topic: str, model: type[StrictModel], context: foxglove.Context) -> foxglove.Channel:
    """A JSON channel of ``model``'s messages, its schema in the subset Foxglove's and Lichtblick's reader takes
    (:mod:`.json_schema`: they refuse a channel whose schema has more)."""
    name, text = schema_for(model)
    readable = json.dumps(foxglove_readable(json.loads(text)))
    schema = foxglove.Schema(name=name, encoding="jsonschema", data=readable.encode())
    return foxglove.Channel(topic, schema=schema, message_encoding="json", context=context)


class LiveBridge(ServerListener):
    """The channels, the services and the client listener between one Foxglove server and the bus."""

    def __init__(self, ctx: ServiceContext, config: BridgeConfig) -> None:
        self.ctx = ctx
        self.config = config
        self.fox = foxglove.Context()
        self.viz = VizCore(tf_rate_hz=UNGATED_HZ, scene_rate_hz=SCENE_RATE_HZ)  # the ingress rate rules /tf
        self.deadman = TwistDeadMan(config.deadman_s)
        self.lock = threading.Lock()
        self.server: WebSocketServer | None = None
        self.urdf = urdf_text()
        self.robot_description = foxglove.Channel(
            "/robot_description",
            schema=foxglove.Schema(
                name="std_msgs/String", encoding="jsonschema", data=json.dumps(URDF_SCHEMA).encode()
            ),
            message_encoding="json",
            context=self.fox,
        )
        self.tf = FrameTransformsChannel("/tf", context=self.fox)
        self.scene = foxglove.Channel(
            "/scene",
            schema=foxglove.Schema(
                name=SceneUpdate.schema_name(), encoding="jsonschema", data=SceneUpdate.official_schema().encode()
            ),
            message_encoding="json",
            context=self.fox,
        )
        self.joints = _json_channel("/joint_states", JointState, self.fox)
        self.base = _json_channel("/base", BaseState, self.fox)
        self.contacts = _json_channel("/contacts", FootContacts, self.fox)
        self.gait = _json_channel("/gait", GaitCommand, self.fox)
        self.velocity = _json_channel("/cmd_velocity", VelocityCommand, self.fox)
        self.stage = _json_channel("/mission/stage", MissionStage, self.fox)
        self.result = _json_channel("/mission/result", MissionResult, self.fox)
        self._client_topics: dict[tuple[int, int], str] = {}
        self._driver: tuple[int, int] | None = None

    # -- bus side ---------------------------------------------------------------------------------------------

    def declare(self) -> None:
        """Declare the bus publishers and subscriptions."""
        observe = self.ctx.clock.observe
        subscribe_gated(self.ctx, CLOCK, SimClock, lambda c: observe(c.stamp_ns, time.time_ns()))
        self.ctx.publisher(CMD_VELOCITY)
        self.ctx.publisher(CMD_GAIT)
        tf_or_scene = (self.tf, self.scene)
        self._subscribe(STATE_BASE, BaseState, self.on_base, (*tf_or_scene, self.base))
        self._subscribe(STATE_CONTACTS, FootContacts, self.on_contacts, (self.scene, self.contacts))
        self._subscribe(STATE_JOINTS, JointState, self.on_joints, (*tf_or_scene, self.joints))
        self._subscribe(STATE_OBJECTS, ObjectStates, self.on_objects, (self.scene,))
        self.ctx.subscribe(CMD_GAIT, GaitCommand, lambda m: self._log(self.gait, m))
        self.ctx.subscribe(CMD_VELOCITY, VelocityCommand, lambda m: self._log(self.velocity, m))
        self.ctx.subscribe(MISSION_STAGE, MissionStage, lambda m: self._log(self.stage, m))
        self.ctx.subscribe(MISSION_RESULT, MissionResult, lambda m: self._log(self.result, m))

    def _subscribe(
        self,
        key: str,
        model: type[M],
        callback: Callable[[M], None],
        channels: tuple[foxglove.Channel | FrameTransformsChannel, ...],
    ) -> None:
        """A gated subscription (:func:`.gated.subscribe_gated`), wanted while a client subscribes any of
        ``channels``."""
        subscribe_gated(self.ctx, key, model, callback, lambda: any(c.has_sinks() for c in channels))

    def _log(self, channel: foxglove.Channel, message: BaseModel) -> None:
        if channel.has_sinks():
            channel.log(message.model_dump_json(), log_time=time.time_ns())

    def on_base(self, base: BaseState) -> None:
        """Keep the base for the transforms; forward it."""
        with self.lock:
            self.viz.base = base
        self._log(self.base, base)

    def on_contacts(self, contacts: FootContacts) -> None:
        """Keep the contacts for the support polygon; forward them."""
        with self.lock:
            self.viz.contacts = contacts
        self._log(self.contacts, contacts)

    def on_joints(self, joints: JointState) -> None:
        """The transforms and the support scene due at this joint state; forward it."""
        self._log(self.joints, joints)
        if not (self.tf.has_sinks() or self.scene.has_sinks()):
            return
        with self.lock:
            tf, scene = self.viz.on_joints(joints)
        now = time.time_ns()
        if tf is not None:
            self.tf.log(foxglove_transforms(tf, now), log_time=now)
        if scene is not None:
            self.scene.log(scene_json(scene, now), log_time=now)

    def on_objects(self, objects: ObjectStates) -> None:
        """The parcels' scene entity when due."""
        with self.lock:
            scene = self.viz.on_objects(objects)
        if scene is not None and self.scene.has_sinks():
            now = time.time_ns()
            self.scene.log(scene_json(scene, now), log_time=now)

    def send_velocity(self, velocity: Velocity) -> None:
        """Publish ``velocity`` on ``cmd/velocity``."""
        command = VelocityCommand(
            stamp_ns=self.ctx.now_ns(), vx_m_s=velocity.vx_m_s, yaw_rate_rad_s=velocity.yaw_rate_rad_s
        )
        self.ctx.publish(CMD_VELOCITY, command)

    def repeat(self) -> None:
        """Until the stop: the dead man's switch every tick, the URDF and the terrain every :data:`REPEAT_S`."""
        next_repeat = 0.0
        while not self.ctx.stop.wait(DEADMAN_TICK_S):
            with self.lock:
                stop = self.deadman.tick(time.monotonic())
            if stop is not None:
                self.send_velocity(stop)
                self.status("no twist for the dead man's timeout: stopped", StatusLevel.Info)
            if time.monotonic() >= next_repeat:
                next_repeat = time.monotonic() + REPEAT_S
                self.publish_latched()

    def publish_latched(self) -> None:
        """The URDF, and the terrain entity when a terrain is drawn."""
        now = time.time_ns()
        self.robot_description.log({"data": self.urdf}, log_time=now)
        if self.config.terrain is not None and self.scene.has_sinks():
            self.scene.log(scene_json(terrain_scene(self.config.terrain, self.ctx.now_ns()), now), log_time=now)

    def status(self, message: str, level: StatusLevel) -> None:
        """A status message to every client (the app shows it in its problems list)."""
        if self.server is not None:
            self.server.publish_status(message, level)
        log = self.ctx.log.warning if level != StatusLevel.Info else self.ctx.log.info
        log(message)

    # -- client side (called on the server's threads) ---------------------------------------------------------

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        """Send the URDF again as soon as someone subscribes to it."""
        if channel.topic == "/robot_description":
            threading.Thread(target=self.publish_latched, daemon=True).start()

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        """Nothing to do."""

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        """Remember the client's channel; say so when nothing will read it."""
        with self.lock:
            self._client_topics[(client.id, channel.id)] = channel.topic
        if channel.topic != TWIST_TOPIC:
            self.status(
                f"client topic {channel.topic!r} is not read; publish geometry_msgs/Twist on {TWIST_TOPIC}",
                StatusLevel.Warning,
            )
        elif channel.encoding != "json":
            self.status(f"{TWIST_TOPIC}: encoding {channel.encoding!r} is not read; use json", StatusLevel.Warning)

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        """Forget the channel; if it was driving, stop now."""
        with self.lock:
            self._client_topics.pop((client.id, client_channel_id), None)
            stop = self.deadman.release() if self._driver == (client.id, client_channel_id) else None
        if stop is not None:
            self.send_velocity(stop)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        """A twist on ``/cmd_vel`` becomes ``cmd/velocity``; anything else gets a status message back."""
        try:
            with self.lock:
                topic = self._client_topics.get((client.id, client_channel_id))
            if topic != TWIST_TOPIC:
                raise BridgeInputError(
                    f"client topic {topic!r} is not read; publish geometry_msgs/Twist on {TWIST_TOPIC}"
                )
            velocity = velocity_from_twist(data, self.config.limits)
            with self.lock:
                self._driver = (client.id, client_channel_id)
                self.deadman.on_twist(velocity, time.monotonic())
            self.send_velocity(velocity)
        except BridgeInputError as exc:
            self.status(exc.message, StatusLevel.Error)
        except Exception as exc:  # a callback of the server's thread must not raise; say what happened
            self.ctx.log.exception("client message failed")
            self.status(f"client message failed: {exc}", StatusLevel.Error)

    def on_connection_graph_subscribe(self) -> None:
        """Not offered."""

    def on_connection_graph_unsubscribe(self) -> None:
        """Not offered."""

    # -- services ---------------------------------------------------------------------------------------------

    def services(self) -> list[Service]:
        """``sim/reset``, ``sim/spawn_parcel`` and ``gait/set``, each with its JSON Schema."""
        return [
            self._service("sim/reset", ResetArgs, SimControlReply, lambda p: self._sim(reset_request(p))),
            self._service("sim/spawn_parcel", SpawnParcelArgs, SimControlReply, lambda p: self._sim(spawn_request(p))),
            self._service("gait/set", SetGaitArgs, GaitCommand, self._set_gait),
            self._service(
                "mission/deliver", DeliverRequest, DeliverReply, self._mission(MISSION_DELIVER, DeliverRequest)
            ),
            self._service("mission/cancel", MissionCancel, MissionStatus, self._mission(MISSION_CANCEL, MissionCancel)),
            self._service(
                "mission/status",
                MissionStatusRequest,
                MissionStatus,
                self._mission(MISSION_STATUS, MissionStatusRequest),
            ),
        ]

    def _mission(self, key: str, model: type[StrictModel]) -> Callable[[bytes], BaseModel]:
        """A call forwarded to the mission service's query ``key`` (its reply, or its error as the call's)."""

        def call(payload: bytes) -> BaseModel:
            request = parse_args(model, payload, key.rsplit("/", 2)[-2] + "/" + key.rsplit("/", 1)[-1])
            return query_json(self.ctx.session, self.ctx.key(key), request, QUERY_TIMEOUT_S)

        return call

    def _service(
        self, name: str, args: type[StrictModel], reply: type[StrictModel], call: Callable[[bytes], BaseModel]
    ) -> Service:
        def handler(request: ServiceRequest) -> bytes:
            try:
                return call(request.payload).model_dump_json().encode()
            except MulebotError as exc:  # the SDK sends an exception's text to the client as the call's error
                raise RuntimeError(f"{name}: {exc.message}") from exc

        def schema(model: type[StrictModel]) -> MessageSchema:
            text = service_schema_text(model).encode()
            return MessageSchema(
                encoding="json", schema=foxglove.Schema(name=model.schema_name(), encoding="jsonschema", data=text)
            )

        return Service(name, schema=ServiceSchema(name, request=schema(args), response=schema(reply)), handler=handler)

    def _sim(self, request: SimControlRequest) -> SimControlReply:
        reply = query_json(
            self.ctx.session, self.ctx.key(SIM_CONTROL), request, QUERY_TIMEOUT_S, reply_model=SimControlReply
        )
        assert isinstance(reply, SimControlReply)
        return reply

    def _set_gait(self, payload: bytes) -> GaitCommand:
        command = gait_command(payload, self.ctx.now_ns())
        token = self.ctx.key(ALIVE, service="gait")
        if not any(r.ok is not None for r in self.ctx.session.liveliness().get(token, timeout=ALIVE_TIMEOUT_S)):
            raise BridgeInputError(f"no gait service is running for robot {self.ctx.robot!r} ({token} is not alive)")
        self.ctx.publish(CMD_GAIT, command)
        return command

    # -- the server -------------------------------------------------------------------------------------------

    def start(self) -> WebSocketServer:
        """Start the WebSocket server (it logs nothing until a client subscribes)."""
        self.server = foxglove.start_server(
            name=f"mulebot {self.ctx.robot}",
            host=self.config.host,
            port=self.config.port,
            capabilities=[Capability.ClientPublish, Capability.Services],
            server_listener=self,
            supported_encodings=["json"],
            services=self.services(),
            context=self.fox,
        )
        return self.server


def run(args: argparse.Namespace) -> int:
    """Serve until SIGINT/SIGTERM; on the way out, a zero velocity if a client was driving."""
    config = BridgeConfig(
        host=args.host,
        port=args.port,
        terrain=parse_terrain(args.terrain),
        tf_rate_hz=args.tf_rate_hz,
        state_rate_hz=args.state_rate_hz,
        deadman_s=args.deadman_s,
    )
    log = ServiceLogger("live", args.robot, args.log_level)
    with open_session(args, ingress_rates(args.robot, config.stream_rates_hz())) as session:
        ctx = ServiceContext(session, "client", args.robot, log)
        SignalStop(lambda _signum: ctx.shutdown(0))
        bridge = LiveBridge(ctx, config)
        try:
            bridge.declare()
            server = bridge.start()
            print(f"mulebot live: ws://{config.host}:{server.port} (robot {args.robot})", flush=True)
            bridge.repeat()  # until the stop
            with bridge.lock:
                stop = bridge.deadman.release()
            if stop is not None:
                bridge.send_velocity(stop)
        finally:
            bound_cleanup(log, ctx.exit_code)
            if bridge.server is not None:
                bridge.server.stop()
            ctx.close()
            log.close()
    return ctx.exit_code
