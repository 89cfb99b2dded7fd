"""Pure: every URDF link's transform from joint positions and the base pose, as ``foxglove.FrameTransforms``.

The tree comes from :func:`mulebot.robot.model.build_model` (the URDF's own source), so a Foxglove URDF layer
and these transforms cannot disagree.
"""

from __future__ import annotations

from collections.abc import Mapping

from mulebot.robot.model import RobotModel, build_model
from mulebot.robot.rotations import Quat, Vec3
from mulebot.robot.tree import joint_transform, require_joints
from mulebot.schemas.foxglove import FrameTransform, FrameTransforms, Quaternion, Time, Vector3

WORLD_FRAME = "world"
BASE_FRAME = "base_link"


def frame_transforms(
    joints: Mapping[str, float],
    base_in_world: tuple[Vec3, Quat] | None,
    stamp_ns: int,
    model: RobotModel | None = None,
) -> FrameTransforms:
    """Transforms world → base_link (when ``base_in_world`` is given) and parent → child for every joint."""
    tree = model or build_model()
    require_joints(joints, tree)
    stamp = Time.from_ns(stamp_ns)
    out: list[FrameTransform] = []
    if base_in_world is not None:
        out.append(_transform(stamp, WORLD_FRAME, BASE_FRAME, *base_in_world))
    for joint in tree.joints:
        translation, rotation = joint_transform(joint, joints.get(joint.name, 0.0))
        out.append(_transform(stamp, joint.parent, joint.child, translation, rotation))
    return FrameTransforms(transforms=out)


def _transform(stamp: Time, parent: str, child: str, translation: Vec3, rotation: Quat) -> FrameTransform:
    return FrameTransform(
        timestamp=stamp,
        parent_frame_id=parent,
        child_frame_id=child,
        translation=Vector3(x=translation[0], y=translation[1], z=translation[2]),
        rotation=Quaternion(x=rotation[0], y=rotation[1], z=rotation[2], w=rotation[3]),
    )
