"""``mulebot console``: a browser console on ``viser``, with no account and no internet needed.

A client of the bus like ``mulebot live``. The 3D view is the URDF (viser's ``ViserUrdf`` on ``yourdfpy``) posed
from the measured base and joints, with the terrain, the parcels, the support polygon and the CoM of the viz core's
scene. Controls: gait, forward speed and yaw rate, stop, body height, spawn a parcel; the mission's stage and the
measured speed are shown live. It listens on ``http://127.0.0.1:8080`` (``--host``/``--port``).

Driving: while the speed or the yaw rate is not zero, the command goes out every :data:`RESEND_S` (inside the
gait's own timeout). When the last browser tab closes, the console sends a zero at once: a browser that went
away cannot hold the robot.
"""

from __future__ import annotations

import argparse
import itertools
import threading
from typing import Final, get_args

import numpy as np
import viser
from viser.extras import ViserUrdf

from mulebot.apps.live.gated import ingress_rates, subscribe_gated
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
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.robot.urdf import committed_urdf_path
from mulebot.schemas.commands import BodyPoseCommand, GaitCommand, GaitName, VelocityCommand
from mulebot.schemas.foxglove import Color, Pose, SceneEntity, SceneUpdate
from mulebot.schemas.mission import DeliverReply, DeliverRequest, MissionStage
from mulebot.schemas.registry import (
    CMD_BODY,
    CMD_GAIT,
    CMD_VELOCITY,
    MISSION_DELIVER,
    MISSION_STAGE,
    SIM_CONTROL,
    STATE_BASE,
    STATE_CONTACTS,
    STATE_JOINTS,
    STATE_OBJECTS,
)
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import BaseState, FootContacts, JointState, ObjectStates
from mulebot.services.analysis.window import SpeedWindow
from mulebot.services.viz.core import VizCore
from mulebot.services.viz.scene import terrain_scene
from mulebot.terrain import parse_terrain

DEFAULT_HOST: Final = "127.0.0.1"
DEFAULT_PORT: Final = 8080
VIEW_RATE_HZ: Final = 30.0
STREAM_RATES_HZ: Final = {
    STATE_BASE: VIEW_RATE_HZ,
    STATE_JOINTS: VIEW_RATE_HZ,
    STATE_CONTACTS: 10.0,
    STATE_OBJECTS: 5.0,
}
"""Samples a second the console takes of each state stream, by arrival (the rest Zenoh drops unread)."""
RESEND_S: Final = 0.2
CAMERA_OFFSET_M: Final = (-0.8, -1.1, 0.5)
ROBOT_COLOR: Final = (0.95, 0.45, 0.1)
"""The URDF's links carry no colour; on viser's light ground an untinted robot is nearly invisible."""
GAITS: Final[tuple[GaitName, ...]] = get_args(GaitName)
PARCEL: Final = SimControlRequest(
    op="spawn_parcel", parcel_size_m=(0.2, 0.15, 0.1), parcel_mass_kg=0.5, parcel_position_m=(0.6, 0.0, 0.1)
)


def configure(parser: argparse.ArgumentParser) -> None:
    """The bus flags, where to listen and the terrain to draw."""
    add_service_flags(parser)
    parser.add_argument("--host", default=DEFAULT_HOST, help=f"address to listen on (default {DEFAULT_HOST})")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT})")
    parser.add_argument("--terrain", default="flat", help="the sim's terrain, to draw it (default flat)")


def _rgb(color: Color) -> tuple[int, int, int]:
    return round(color.r * 255), round(color.g * 255), round(color.b * 255)


def _wxyz(pose: Pose) -> tuple[float, float, float, float]:
    q = pose.orientation
    return q.w, q.x, q.y, q.z


def _xyz(pose: Pose) -> tuple[float, float, float]:
    return pose.position.x, pose.position.y, pose.position.z


def draw_scene(scene: viser.SceneApi, update: SceneUpdate) -> None:
    """Draw each entity of a ``foxglove.SceneUpdate`` (world frame) with viser: cubes, spheres, lines."""
    for entity in update.entities:
        _draw_entity(scene, entity)


def _draw_entity(scene: viser.SceneApi, entity: SceneEntity) -> None:
    root = f"/scene/{entity.id}"
    for i, cube in enumerate(entity.cubes):
        size = (cube.size.x, cube.size.y, cube.size.z)
        scene.add_box(
            f"{root}/cube{i}", color=_rgb(cube.color), dimensions=size, wxyz=_wxyz(cube.pose), position=_xyz(cube.pose)
        )
    for i, sphere in enumerate(entity.spheres):
        scene.add_icosphere(
            f"{root}/sphere{i}", radius=sphere.size.x / 2, color=_rgb(sphere.color), position=_xyz(sphere.pose)
        )
    for i, line in enumerate(entity.lines):
        points = [(p.x, p.y, p.z) for p in line.points]
        if len(points) < 2:
            continue
        if line.type == 1:  # LINE_LOOP
            points.append(points[0])
        pairs = np.array(list(itertools.pairwise(points)), dtype=np.float32)
        scene.add_line_segments(
            f"{root}/line{i}",
            points=pairs,
            colors=_rgb(line.color),
            thickness=max(line.thickness, 0.004),
            position=_xyz(line.pose),
        )


class Console:
    """The viser scene and controls between one browser console and the bus."""

    def __init__(self, ctx: ServiceContext, server: viser.ViserServer) -> None:
        self.ctx = ctx
        self.server = server
        self.viz = VizCore(tf_rate_hz=1000.0, scene_rate_hz=10.0)
        self.window = SpeedWindow()
        self.lock = threading.Lock()
        self.command = Velocity()
        scene = server.scene
        scene.set_up_direction("+z")
        scene.configure_environment_map(None)  # viser's HDRI maps are fetched from the internet; light it here
        scene.add_light_ambient("/light/ambient", intensity=0.6)
        scene.add_light_directional("/light/sun", intensity=2.0, wxyz=(0.92, 0.2, 0.3, 0.1))
        scene.add_grid("/ground", width=20.0, height=20.0, cell_size=0.25, section_size=1.0, position=(0.0, 0.0, 0.002))
        self.root = scene.add_frame("/robot", show_axes=False)
        self.urdf = ViserUrdf(server, committed_urdf_path(), root_node_name="/robot", mesh_color_override=ROBOT_COLOR)
        self.joint_names = self.urdf.get_actuated_joint_names()
        self.robot_in_world_m: tuple[float, float, float] = (0.0, 0.0, DEFAULT_SPEC.stand_height_m)
        self._controls()

    def _controls(self) -> None:
        gui = self.server.gui
        gui.add_markdown("**mulebot** live console")
        self.status = gui.add_markdown("waiting for the robot…")
        self.gait = gui.add_button_group("gait", options=list(GAITS))
        self.gait.on_click(lambda event: self.send_gait(event.target.value))
        self.speed = gui.add_slider("forward speed (m/s)", min=-0.3, max=0.5, step=0.05, initial_value=0.0)
        self.yaw = gui.add_slider("yaw rate (rad/s)", min=-1.0, max=1.0, step=0.1, initial_value=0.0)
        self.speed.on_update(lambda _event: self._on_drive())
        self.yaw.on_update(lambda _event: self._on_drive())
        self.presets = gui.add_button_group("drive", options=["stop", "0.1 m/s", "0.2 m/s", "0.3 m/s"])
        self.presets.on_click(lambda event: self._preset(event.target.value))
        self.height = gui.add_slider(
            "body height (m)", min=0.12, max=0.22, step=0.005, initial_value=DEFAULT_SPEC.stand_height_m
        )
        self.height.on_update(lambda _event: self.send_body())
        self.spawn = gui.add_button("spawn parcel")
        self.spawn.on_click(lambda _event: self.spawn_parcel())
        self.deliver = gui.add_button("deliver", hint="mission/deliver with its defaults (needs the mission service)")
        self.deliver.on_click(lambda _event: self.start_delivery())
        self.follow = gui.add_checkbox("camera follows the robot", initial_value=True)
        self.stage = gui.add_markdown("mission: no stage yet")
        self.message = gui.add_markdown("")

    # -- controls -> bus --------------------------------------------------------------------------------------

    def send_gait(self, gait: str) -> None:
        """Publish the gait picked."""
        if gait in GAITS:
            self.ctx.publish(CMD_GAIT, GaitCommand(stamp_ns=self.ctx.now_ns(), gait=gait))
            self.message.content = f"gait **{gait}** sent"

    def _preset(self, label: str) -> None:
        self.speed.value = 0.0 if label == "stop" else float(label.split()[0])  # type: ignore[misc]
        if label == "stop":
            self.yaw.value = 0.0  # type: ignore[misc]
        self._on_drive()

    def _on_drive(self) -> None:
        with self.lock:
            self.command = Velocity(float(self.speed.value), float(self.yaw.value))
            command = self.command
        self.send_velocity(command)

    def send_velocity(self, velocity: Velocity) -> None:
        """Publish ``velocity`` on ``cmd/velocity``."""
        message = VelocityCommand(
            stamp_ns=self.ctx.now_ns(), vx_m_s=velocity.vx_m_s, yaw_rate_rad_s=velocity.yaw_rate_rad_s
        )
        self.ctx.publish(CMD_VELOCITY, message)

    def send_body(self) -> None:
        """Publish the body height (pitch 0)."""
        self.ctx.publish(
            CMD_BODY, BodyPoseCommand(stamp_ns=self.ctx.now_ns(), height_m=float(self.height.value), pitch_rad=0.0)
        )

    def spawn_parcel(self) -> None:
        """Ask the sim for a parcel in front of the spawn point."""
        try:
            reply = query_json(self.ctx.session, self.ctx.key(SIM_CONTROL), PARCEL, 10.0, reply_model=SimControlReply)
            self.message.content = f"spawn parcel: {getattr(reply, 'message', '') or 'ok'}"
        except MulebotError as exc:
            self.message.content = f"spawn parcel failed: {exc.message}"

    def follow_robot(self) -> None:
        """Point every browser's camera at the robot, from behind its left shoulder (while *follow* is ticked)."""
        if not self.follow.value:
            return
        x, y, z = self.robot_in_world_m
        for client in self.server.get_clients().values():
            client.camera.look_at = (x, y, z - 0.05)
            client.camera.position = (x + CAMERA_OFFSET_M[0], y + CAMERA_OFFSET_M[1], z + CAMERA_OFFSET_M[2])

    def start_delivery(self) -> None:
        """Ask the mission service for a delivery (its defaults); show the reply."""
        try:
            reply = query_json(self.ctx.session, self.ctx.key(MISSION_DELIVER), DeliverRequest(), 10.0)
            assert isinstance(reply, DeliverReply)
            self.message.content = f"deliver: {'accepted ' + str(reply.mission_id) if reply.accepted else reply.error}"
            if reply.message:
                self.message.content += f" ({reply.message})"
        except MulebotError as exc:
            self.message.content = f"deliver failed: {exc.message}"

    def resend(self) -> None:
        """Until the stop: the held command every :data:`RESEND_S`; a zero when the last browser tab has gone."""
        while not self.ctx.stop.wait(RESEND_S):
            self.follow_robot()
            with self.lock:
                command = self.command
                if not self.server.get_clients() and not command.is_zero:
                    self.command = command = Velocity()
                    self.speed.value, self.yaw.value = 0.0, 0.0  # type: ignore[misc]
                    gone = True
                else:
                    gone = False
            if gone or not command.is_zero:
                self.send_velocity(command)

    # -- bus -> view ------------------------------------------------------------------------------------------

    def declare(self) -> None:
        """Declare the publishers and the gated subscriptions (nothing parsed while no browser is connected)."""
        for key in (CMD_VELOCITY, CMD_GAIT, CMD_BODY):
            self.ctx.publisher(key)

        def watched() -> bool:
            return bool(self.server.get_clients())

        subscribe_gated(self.ctx, STATE_BASE, BaseState, self.on_base, watched)
        subscribe_gated(self.ctx, STATE_JOINTS, JointState, self.on_joints, watched)
        subscribe_gated(self.ctx, STATE_CONTACTS, FootContacts, self.on_contacts, watched)
        subscribe_gated(self.ctx, STATE_OBJECTS, ObjectStates, self.on_objects, watched)
        self.ctx.subscribe(MISSION_STAGE, MissionStage, self.on_stage)

    def on_base(self, base: BaseState) -> None:
        """Move the robot's root; the measured speed over the last second."""
        with self.lock:
            self.viz.base = base
            if self.window.samples and base.stamp_ns < self.window.samples[-1].stamp_ns:
                self.window = SpeedWindow()
            self.window.feed(base)
            forward, turn = self.window.speeds()
            command = self.command
        x, y, z = base.position_m
        self.robot_in_world_m = (x, y, z)
        qx, qy, qz, qw = base.orientation_xyzw
        self.root.position = (x, y, z)
        self.root.wxyz = (qw, qx, qy, qz)
        self.status.content = (
            f"measured **{forward:+.2f} m/s**, yaw {turn:+.2f} rad/s · commanded {command.vx_m_s:+.2f} m/s, "
            f"{command.yaw_rate_rad_s:+.2f} rad/s · sim time {base.stamp_ns / 1e9:.1f} s"
        )

    def on_joints(self, joints: JointState) -> None:
        """Pose the URDF; draw the support polygon and CoM when due."""
        config = np.array([joints.position_rad.get(name, 0.0) for name in self.joint_names])
        self.urdf.update_cfg(config)
        with self.lock:
            _tf, scene = self.viz.on_joints(joints)
        if scene is not None:
            draw_scene(self.server.scene, scene)

    def on_contacts(self, contacts: FootContacts) -> None:
        """Keep the contacts for the support polygon."""
        with self.lock:
            self.viz.contacts = contacts

    def on_objects(self, objects: ObjectStates) -> None:
        """Draw the parcels."""
        with self.lock:
            scene = self.viz.on_objects(objects)
        if scene is not None:
            draw_scene(self.server.scene, scene)

    def on_stage(self, stage: MissionStage) -> None:
        """Show the mission's latest stage transition."""
        self.stage.content = f"mission: **{stage.stage}** {stage.event}" + (f" ({stage.error})" if stage.error else "")


def run(args: argparse.Namespace) -> int:
    """Serve the console until SIGINT/SIGTERM; a zero velocity on the way out if it was driving."""
    terrain = parse_terrain(args.terrain)
    log = ServiceLogger("console", args.robot, args.log_level)
    with open_session(args, ingress_rates(args.robot, STREAM_RATES_HZ)) as session:
        ctx = ServiceContext(session, "client", args.robot, log)
        SignalStop(lambda _signum: ctx.shutdown(0))
        server = viser.ViserServer(host=args.host, port=args.port, verbose=False)
        console: Console | None = None
        try:
            console = Console(ctx, server)
            draw_scene(server.scene, terrain_scene(terrain, 0))
            console.declare()
            print(f"mulebot console: http://{args.host}:{server.get_port()} (robot {args.robot})", flush=True)
            console.resend()  # until the stop
        finally:
            bound_cleanup(log, ctx.exit_code)
            if console is not None and not console.command.is_zero:
                console.send_velocity(Velocity())
            server.stop()
            ctx.close()
            log.close()
    return ctx.exit_code
