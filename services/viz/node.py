"""The viz node: Foxglove transforms and scene entities from the sim's state, for recording and live view."""

from __future__ import annotations

import argparse
import threading

from mulebot.bus import ServiceContext, add_service_flags, run_service
from mulebot.schemas.registry import STATE_BASE, STATE_CONTACTS, STATE_JOINTS, STATE_OBJECTS, VIZ_SCENE, VIZ_TF
from mulebot.schemas.state import BaseState, FootContacts, JointState, ObjectStates
from mulebot.services.viz.core import VizCore
from mulebot.services.viz.scene import terrain_scene
from mulebot.terrain import parse_terrain

TERRAIN_REPEAT_S = 2.0
"""The terrain entity is re-sent this often so that a late subscriber (or a recording's reader) has it."""


def configure(parser: argparse.ArgumentParser) -> None:
    """The common service flags plus rates and the terrain to draw."""
    add_service_flags(parser)
    parser.add_argument("--terrain", default="flat", help="the sim's terrain, to draw it (default flat)")
    parser.add_argument("--tf-rate-hz", type=float, default=50.0, help="transform rate, Hz of sim time (default 50)")
    parser.add_argument("--scene-rate-hz", type=float, default=10.0, help="support-polygon rate (default 10)")


def run(args: argparse.Namespace) -> int:
    """Run the viz service until SIGINT/SIGTERM."""
    terrain = parse_terrain(args.terrain)
    core = VizCore(tf_rate_hz=args.tf_rate_hz, scene_rate_hz=args.scene_rate_hz)
    lock = threading.Lock()

    def setup(ctx: ServiceContext) -> None:
        def on_base(base: BaseState) -> None:
            with lock:
                core.base = base

        def on_contacts(contacts: FootContacts) -> None:
            with lock:
                core.contacts = contacts

        def on_joints(joints: JointState) -> None:
            with lock:
                tf, scene = core.on_joints(joints)
            if tf is not None:
                ctx.publish(VIZ_TF, tf)
            if scene is not None:
                ctx.publish(VIZ_SCENE, scene)

        def on_objects(objects: ObjectStates) -> None:
            with lock:
                scene = core.on_objects(objects)
            if scene is not None:
                ctx.publish(VIZ_SCENE, scene)

        def repeat_terrain() -> None:
            while not ctx.stop.wait(TERRAIN_REPEAT_S):
                ctx.publish(VIZ_SCENE, terrain_scene(terrain, ctx.now_ns()))

        ctx.subscribe(STATE_BASE, BaseState, on_base)
        ctx.subscribe(STATE_CONTACTS, FootContacts, on_contacts)
        ctx.subscribe(STATE_JOINTS, JointState, on_joints)
        ctx.subscribe(STATE_OBJECTS, ObjectStates, on_objects)
        ctx.publish(VIZ_SCENE, terrain_scene(terrain, ctx.now_ns()))
        threading.Thread(target=repeat_terrain, name="viz-terrain", daemon=True).start()

    return int(run_service("viz", args, setup))
