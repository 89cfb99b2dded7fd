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
DEFAULT_TF_RATE_HZ = 30.0
"""What a Foxglove 3D view needs (its frame rate); the sim's snapshots come at a higher one."""
DEFAULT_SCENE_RATE_HZ = 10.0


@dataclass
class Slots:
    """A rate in message time: a stamp is due when it is the first seen of its ``1 / rate_hz`` slot (slots
    counted from stamp 0), so the choice depends on the stamps alone, wherever a stream starts."""

    rate_hz: float
    _slot_ns: int = field(default=0, repr=False)
    _slot: int | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self._slot_ns = max(1, round(NS_PER_S / self.rate_hz))

    def would(self, stamp_ns: int) -> bool:
        """Whether :meth:`due` would be true for ``stamp_ns`` (remembers nothing)."""
        return stamp_ns // self._slot_ns != self._slot

    def due(self, stamp_ns: int) -> bool:
        """True when ``stamp_ns`` is the first seen of its slot (then remembered)."""
        slot = stamp_ns // self._slot_ns
        if slot == self._slot:
            return False
        self._slot = slot
        return True


@dataclass
class VizCore:
    """Latest base state and contacts; turns each joint state into transforms and scene updates at set rates."""

    tf_rate_hz: float = DEFAULT_TF_RATE_HZ
    scene_rate_hz: float = DEFAULT_SCENE_RATE_HZ
    base: BaseState | None = None
    contacts: FootContacts | None = None
    _tf: Slots = field(init=False, repr=False)
    _scene: Slots = field(init=False, repr=False)
    _objects: Slots = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._tf, self._scene, self._objects = (
            Slots(r) for r in (self.tf_rate_hz, self.scene_rate_hz, self.scene_rate_hz)
        )

    def on_objects(self, objects: ObjectStates) -> SceneUpdate | None:
        """The parcels' scene entity at the scene rate (``None`` when not yet due)."""
        if not self._objects.due(objects.stamp_ns):
            return None
        return objects_scene(objects)

    def wants(self, stamp_ns: int, tf: bool = True, scene: bool = True) -> bool:
        """Whether :meth:`on_joints` or :meth:`on_objects` with these flags would make anything of a state
        stamped ``stamp_ns`` (so a caller decodes it only then)."""
        return (tf and self._tf.would(stamp_ns)) or (
            scene and (self._scene.would(stamp_ns) or self._objects.would(stamp_ns))
        )

    def on_joints(
        self, joints: JointState, tf: bool = True, scene: bool = True
    ) -> tuple[FrameTransforms | None, SceneUpdate | None]:
        """The transforms and support scene due at this joint state's stamp (``None`` when not yet due, or not
        asked for: ``tf`` / ``scene`` false, e.g. while nobody subscribes to them)."""
        stamp = joints.stamp_ns
        base_pose = None if self.base is None else (self.base.position_m, self.base.orientation_xyzw)
        transforms = None
        if tf and self._tf.due(stamp):
            transforms = frame_transforms(joints.position_rad, base_pose, stamp)
        support = None
        if scene and base_pose is not None and self.contacts is not None and self._scene.due(stamp):
            frames = frames_in_base(joints.position_rad)
            feet = {leg: frames[foot_frame(leg)][0] for leg in LEGS}
            in_contact = {leg: c.in_contact for leg, c in self.contacts.feet.items()}
            support = support_scene(base_pose, feet, in_contact, com_in_base_m(joints.position_rad), stamp)
        return transforms, support
