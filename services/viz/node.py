"""The viz node: Foxglove transforms and scene entities from the sim's state, for recording and live view.

Subscribes ``state/snapshot`` (the base, joints, contacts and parcels at one stamp, at the sim's observer
rate); publishes ``viz/tf`` and ``viz/scene`` at their rates of message time (:class:`.core.VizCore`), and the
terrain entity on ``viz/scene`` when a subscriber first matches it and every :data:`TERRAIN_REPEAT_S`, stamped
with ``ctx.now_ns()``: sim time, from the stamps of the snapshots it draws (the snapshots are its clock, so it
takes no clock stream of its own).

It draws for someone or not at all, at its rates: a snapshot that would give no drawing somebody takes (none
matches ``viz/tf`` or ``viz/scene``, or none is due at its stamp) is dropped on its stamp, before it is
decoded; the parcels are drawn only while the scene is matched.
"""

from __future__ import annotations

import argparse
import threading
import time
from typing import Final

from mulebot.bus import Service, ServiceContext, add_service_flags
from mulebot.bus.service import Setup
from mulebot.schemas.registry import STATE_SNAPSHOT, VIZ_SCENE, VIZ_TF
from mulebot.schemas.state import StateSnapshot
from mulebot.services.viz.core import DEFAULT_SCENE_RATE_HZ, DEFAULT_TF_RATE_HZ, VizCore
from mulebot.services.viz.scene import terrain_scene
from mulebot.terrain import Terrain, parse_terrain

NAME: Final = "viz"
TERRAIN_REPEAT_S = 2.0
"""The terrain entity is re-sent this often so that a late subscriber (or a recording's reader) has it."""


def _rate_hz(text: str) -> float:
    try:
        hz = float(text)
    except ValueError:
        hz = 0.0
    if not 0 < hz <= 1e9:
        raise argparse.ArgumentTypeError(f"must be a positive rate in Hz, got {text!r}")
    return hz


def configure(parser: argparse.ArgumentParser) -> None:
    """The common service flags plus rates and the terrain to draw."""
    add_service_flags(parser)
    parser.add_argument("--terrain", default="flat", help="the sim's terrain, to draw it (default flat)")
    parser.add_argument(
        "--tf-rate-hz", type=_rate_hz, default=DEFAULT_TF_RATE_HZ,
        help=f"viz/tf rate, Hz of sim time (default {DEFAULT_TF_RATE_HZ:g})",
    )  # fmt: skip
    parser.add_argument(
        "--scene-rate-hz", type=_rate_hz, default=DEFAULT_SCENE_RATE_HZ,
        help=f"support-polygon and parcels rate, Hz of sim time (default {DEFAULT_SCENE_RATE_HZ:g})",
    )  # fmt: skip


class _VizNode:
    """The core between the subscribers' callbacks (they hold ``lock``), and the terrain it draws."""

    def __init__(self, ctx: ServiceContext, core: VizCore, terrain: Terrain) -> None:
        self.ctx = ctx
        self.core = core
        self.terrain = terrain
        self.lock = threading.Lock()

    def wants(self, stamp_ns: int) -> bool:
        """Whether a snapshot stamped ``stamp_ns`` would give a drawing that somebody takes (a pre-filter on the
        stamp; :meth:`on_snapshot` decides again, under the lock)."""
        tf_on, scene_on = self.ctx.matched(VIZ_TF), self.ctx.matched(VIZ_SCENE)
        return self.core.wants(stamp_ns, tf=tf_on, scene=scene_on)

    def on_snapshot(self, snapshot: StateSnapshot) -> None:
        """Publish the transforms, the support scene and the parcels due at this snapshot, those somebody takes;
        its stamp is the service's sim time."""
        self.ctx.clock.observe(snapshot.stamp_ns, time.time_ns())
        tf_on, scene_on = self.ctx.matched(VIZ_TF), self.ctx.matched(VIZ_SCENE)
        with self.lock:
            self.core.base, self.core.contacts = snapshot.base, snapshot.contacts
            tf, scene = self.core.on_joints(snapshot.joints, tf=tf_on, scene=scene_on)
            objects = None
            if scene_on and snapshot.objects is not None:
                objects = self.core.on_objects(snapshot.objects)
        for key, drawing in ((VIZ_TF, tf), (VIZ_SCENE, scene), (VIZ_SCENE, objects)):
            if drawing is not None:
                self.ctx.publish(key, drawing)

    def publish_terrain(self) -> None:
        """Publish the terrain entity, stamped now, if somebody takes the scene."""
        if self.ctx.matched(VIZ_SCENE):
            self.ctx.publish(VIZ_SCENE, terrain_scene(self.terrain, self.ctx.now_ns()))

    def on_scene_matching(self, matching: bool) -> None:
        """A first subscriber of the scene gets the terrain at once, not at the next repeat."""
        if matching:
            self.publish_terrain()

    def repeat_terrain(self) -> None:
        """Re-publish the terrain every :data:`TERRAIN_REPEAT_S` until the service stops."""
        while not self.ctx.stop.wait(TERRAIN_REPEAT_S):
            self.publish_terrain()


def build_setup(args: argparse.Namespace) -> Setup:
    """The node's setup for ``args``: its publishers, its subscriptions, the terrain and its repeating thread."""
    terrain = parse_terrain(args.terrain)
    core = VizCore(tf_rate_hz=args.tf_rate_hz, scene_rate_hz=args.scene_rate_hz)

    def setup(ctx: ServiceContext) -> None:
        for key in (VIZ_TF, VIZ_SCENE):
            ctx.publisher(key)
        node = _VizNode(ctx, core, terrain)
        ctx.subscribe(STATE_SNAPSHOT, StateSnapshot, node.on_snapshot, wants=node.wants)
        ctx.on_matching(VIZ_SCENE, node.on_scene_matching)
        node.publish_terrain()
        threading.Thread(target=node.repeat_terrain, name="viz-terrain", daemon=True).start()

    return setup


def service(args: argparse.Namespace) -> Service:
    """The viz service; its sim time comes from the snapshots it draws (the terrain entity's stamp)."""
    return Service(NAME, args, build_setup(args), follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Run the viz service until SIGINT/SIGTERM."""
    return service(args).run()
