"""The viz node: Foxglove transforms and scene entities from the sim's state, for recording and live view.

Subscribes ``state/base``, ``state/contacts``, ``state/joints`` and ``state/objects``; publishes ``viz/tf`` and
``viz/scene`` at their rates of message time (:class:`.core.VizCore`), and the terrain entity on ``viz/scene`` at
start and every :data:`TERRAIN_REPEAT_S`, stamped with ``ctx.now_ns()`` (it follows the sim clock).
"""

from __future__ import annotations

import argparse
import threading
from typing import Final

from mulebot.bus import Service, ServiceContext, add_service_flags
from mulebot.bus.service import Setup
from mulebot.schemas.registry import STATE_BASE, STATE_CONTACTS, STATE_JOINTS, STATE_OBJECTS, VIZ_SCENE, VIZ_TF
from mulebot.schemas.state import BaseState, FootContacts, JointState, ObjectStates
from mulebot.services.viz.core import VizCore
from mulebot.services.viz.scene import terrain_scene
from mulebot.terrain import Terrain, parse_terrain

NAME: Final = "viz"
TERRAIN_REPEAT_S = 2.0
"""The terrain entity is re-sent this often so that a late subscriber (or a recording's reader) has it."""


def configure(parser: argparse.ArgumentParser) -> None:
    """The common service flags plus rates and the terrain to draw."""
    add_service_flags(parser)
    parser.add_argument("--terrain", default="flat", help="the sim's terrain, to draw it (default flat)")
    parser.add_argument("--tf-rate-hz", type=float, default=50.0, help="transform rate, Hz of sim time (default 50)")
    parser.add_argument("--scene-rate-hz", type=float, default=10.0, help="support-polygon rate (default 10)")


class _VizNode:
    """The core between the subscribers' callbacks (they hold ``lock``), and the terrain it draws."""

    def __init__(self, ctx: ServiceContext, core: VizCore, terrain: Terrain) -> None:
        self.ctx = ctx
        self.core = core
        self.terrain = terrain
        self.lock = threading.Lock()

    def on_base(self, base: BaseState) -> None:
        """Keep the latest base state."""
        with self.lock:
            self.core.base = base

    def on_contacts(self, contacts: FootContacts) -> None:
        """Keep the latest contacts."""
        with self.lock:
            self.core.contacts = contacts

    def on_joints(self, joints: JointState) -> None:
        """Publish the transforms and the support scene due at this joint state."""
        with self.lock:
            tf, scene = self.core.on_joints(joints)
        if tf is not None:
            self.ctx.publish(VIZ_TF, tf)
        if scene is not None:
            self.ctx.publish(VIZ_SCENE, scene)

    def on_objects(self, objects: ObjectStates) -> None:
        """Publish the parcels' scene entity when due."""
        with self.lock:
            scene = self.core.on_objects(objects)
        if scene is not None:
            self.ctx.publish(VIZ_SCENE, scene)

    def publish_terrain(self) -> None:
        """Publish the terrain entity, stamped now."""
        self.ctx.publish(VIZ_SCENE, terrain_scene(self.terrain, self.ctx.now_ns()))

    def repeat_terrain(self) -> None:
        """Re-publish the terrain every :data:`TERRAIN_REPEAT_S` until the service stops."""
        while not self.ctx.stop.wait(TERRAIN_REPEAT_S):
            self.publish_terrain()


def build_setup(args: argparse.Namespace) -> Setup:
    """The node's setup for ``args``: its publishers, its subscriptions, the terrain and its repeating thread."""
    terrain = parse_terrain(args.terrain)
    core = VizCore(tf_rate_hz=args.tf_rate_hz, scene_rate_hz=args.scene_rate_hz)

    def setup(ctx: ServiceContext) -> None:
        node = _VizNode(ctx, core, terrain)
        for key in (VIZ_TF, VIZ_SCENE):
            ctx.publisher(key)
        ctx.subscribe(STATE_BASE, BaseState, node.on_base)
        ctx.subscribe(STATE_CONTACTS, FootContacts, node.on_contacts)
        ctx.subscribe(STATE_JOINTS, JointState, node.on_joints)
        ctx.subscribe(STATE_OBJECTS, ObjectStates, node.on_objects)
        node.publish_terrain()
        threading.Thread(target=node.repeat_terrain, name="viz-terrain", daemon=True).start()

    return setup


def service(args: argparse.Namespace) -> Service:
    """The viz service; it follows the sim clock (the terrain entity's stamp)."""
    return Service(NAME, args, build_setup(args))


def run(args: argparse.Namespace) -> int:
    """Run the viz service until SIGINT/SIGTERM."""
    return service(args).run()
