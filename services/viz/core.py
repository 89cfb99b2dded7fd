"""Pure: the viz service's state and its rate limits, by message stamps (so replay and lock-step agree)."""

from __future__ import annotations

from dataclasses import dataclass, field

from mulebot.robot.kinematics import frames_in_base
from mulebot.robot.mass import com_in_base_m
from mulebot.robot.names import LEGS, foot_frame
from mulebot.schemas.foxglove import FrameTransforms, SceneUpdate
from mulebot.schemas.state import BaseState, FootContacts, JointState, ObjectStates
from mulebot.services.viz.scene import objects_scene, support_scene
from mulebot.services.viz.transforms import frame_transforms

NS_PER_S = 1_000_000_000


@dataclass
class VizCore:
    """Latest base state and contacts; turns each joint state into transforms and scene updates at set rates."""

    tf_rate_hz: float = 50.0
    scene_rate_hz: float = 10.0
    base: BaseState | None = None
    contacts: FootContacts | None = None
    _last_tf_ns: int | None = field(default=None, repr=False)
    _last_scene_ns: int | None = field(default=None, repr=False)
    _last_objects_ns: int | None = field(default=None, repr=False)

    def on_objects(self, objects: ObjectStates) -> SceneUpdate | None:
        """The parcels' scene entity at the scene rate (``None`` when not yet due)."""
        if not _due(self._last_objects_ns, objects.stamp_ns, self.scene_rate_hz):
            return None
        self._last_objects_ns = objects.stamp_ns
        return objects_scene(objects)

    def on_joints(self, joints: JointState) -> tuple[FrameTransforms | None, SceneUpdate | None]:
        """The transforms and support scene due at this joint state's stamp (``None`` when not yet due)."""
        stamp = joints.stamp_ns
        base_pose = None if self.base is None else (self.base.position_m, self.base.orientation_xyzw)
        tf = None
        if _due(self._last_tf_ns, stamp, self.tf_rate_hz):
            self._last_tf_ns = stamp
            tf = frame_transforms(joints.position_rad, base_pose, stamp)
        scene = None
        if base_pose is not None and self.contacts is not None and _due(self._last_scene_ns, stamp, self.scene_rate_hz):
            self._last_scene_ns = stamp
            frames = frames_in_base(joints.position_rad)
            feet = {leg: frames[foot_frame(leg)][0] for leg in LEGS}
            in_contact = {leg: c.in_contact for leg, c in self.contacts.feet.items()}
            scene = support_scene(base_pose, feet, in_contact, com_in_base_m(joints.position_rad), stamp)
        return tf, scene


def _due(last_ns: int | None, stamp_ns: int, rate_hz: float) -> bool:
    return last_ns is None or stamp_ns < last_ns or stamp_ns - last_ns >= NS_PER_S / rate_hz
