"""A :class:`mulebot.sim.world.SimWorld` that records itself as the sim node would publish it, for ``deliver --record``.

Every :data:`PUBLISH_EVERY` physics steps (4 ms at 1 kHz, the sim node's default rate) it writes
``state/base``, ``state/contacts``, ``state/joints`` and ``state/objects`` (:mod:`mulebot.sim.messages`), and for each
joint group (legs, arms, grippers) that was commanded since the last sample, one ``cmd/joints/<group>``
``JointCommand`` with the targets last set (source ``mission``: the in-process mission sent them all). The
viz core (:class:`mulebot.services.viz.core.VizCore`, the viz service's) turns the same samples into ``viz/tf`` and
``viz/scene`` at its rates, so Foxglove shows the mission as it shows a live session (the doorstep, a static
body of the mission's scene, is not drawn). The walk writes the gait's own messages (foot targets, gait and
velocity commands) to the same recorder.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Final

from mulebot.apps.delivery.recording import MissionRecorder
from mulebot.robot.names import GROUP_JOINTS, JOINT_GROUPS, JointGroup
from mulebot.schemas.commands import JointCommand
from mulebot.schemas.registry import (
    CMD_JOINTS,
    STATE_BASE,
    STATE_CONTACTS,
    STATE_JOINTS,
    STATE_OBJECTS,
    VIZ_SCENE,
    VIZ_TF,
    key_for,
)
from mulebot.services.viz.core import VizCore
from mulebot.sim.messages import base_state_message, contacts_message, joint_state_message, objects_message
from mulebot.sim.world import SimWorld

PUBLISH_EVERY: Final = 4
COMMAND_SOURCE: Final = "mission"


class RecordedWorld(SimWorld):
    """A world whose state and joint commands go into ``recorder`` at the sim node's publishing rate."""

    def __init__(self, recorder: MissionRecorder, *args: Any, **kwargs: Any) -> None:
        self.recorder = recorder
        robot = recorder.robot
        self._keys = {
            name: key_for(name, robot=robot)
            for name in (STATE_BASE, STATE_CONTACTS, STATE_JOINTS, STATE_OBJECTS, VIZ_TF, VIZ_SCENE)
        }
        self._viz = VizCore()
        self._command_keys = {group: key_for(CMD_JOINTS[group], robot=robot) for group in JOINT_GROUPS}
        self._group_of = {name: group for group in JOINT_GROUPS for name in GROUP_JOINTS[group]}
        self._pending: dict[JointGroup, dict[str, float]] = {}
        super().__init__(*args, **kwargs)

    def set_joint_targets(
        self, targets_rad: Mapping[str, float], velocities_rad_s: Mapping[str, float] | None = None
    ) -> None:
        """As :meth:`SimWorld.set_joint_targets`; an accepted command is recorded at the next sample."""
        super().set_joint_targets(targets_rad, velocities_rad_s)
        for name, value in targets_rad.items():
            self._pending.setdefault(self._group_of[name], {})[name] = float(value)

    def step(self, n: int = 1) -> None:
        """As :meth:`SimWorld.step`, sampling every :data:`PUBLISH_EVERY` steps on the way."""
        remaining = n
        while remaining > 0:
            chunk = min(remaining, PUBLISH_EVERY - self.step_count % PUBLISH_EVERY)
            super().step(chunk)
            remaining -= chunk
            if self.step_count % PUBLISH_EVERY == 0:
                self._sample()

    def _sample(self) -> None:
        stamp = self.time_ns
        write = self.recorder.write
        viz = self._viz
        viz.base = base_state_message(self.base_state())
        viz.contacts = contacts_message(self.foot_contacts())
        joints = joint_state_message(self.joint_state())
        objects = objects_message(stamp, self.object_states())
        write(self._keys[STATE_BASE], viz.base, stamp)
        write(self._keys[STATE_CONTACTS], viz.contacts, stamp)
        write(self._keys[STATE_JOINTS], joints, stamp)
        write(self._keys[STATE_OBJECTS], objects, stamp)
        tf, support = viz.on_joints(joints)
        for key, message in ((VIZ_TF, tf), (VIZ_SCENE, support), (VIZ_SCENE, viz.on_objects(objects))):
            if message is not None:
                write(self._keys[key], message, stamp)
        for group, targets in self._pending.items():
            command = JointCommand(stamp_ns=stamp, group=group, position_rad=targets, source=COMMAND_SOURCE)
            write(self._command_keys[group], command, stamp)
        self._pending = {}
