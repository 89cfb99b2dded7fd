"""The viz core: transforms for every URDF link and scene entities that validate against Foxglove's schemas."""

from __future__ import annotations

import json

import jsonschema
import numpy as np

from mulebot.robot.kinematics import frames_in_base
from mulebot.robot.model import build_model
from mulebot.robot.names import ALL_JOINTS, LEGS
from mulebot.robot.rotations import compose
from mulebot.schemas.base import Pose
from mulebot.schemas.export import schema_for
from mulebot.schemas.foxglove import FrameTransforms, SceneUpdate
from mulebot.schemas.state import BaseState, FootContact, FootContacts, JointState
from mulebot.services.viz.core import VizCore
from mulebot.services.viz.scene import terrain_scene
from mulebot.terrain import parse_terrain


def _joint_state(stamp_ns: int, rng: np.random.Generator) -> JointState:
    positions = {n: float(rng.uniform(0.0, 0.04) if "gripper" in n else rng.uniform(-1.0, 1.0)) for n in ALL_JOINTS}
    return JointState(stamp_ns=stamp_ns, position_rad=positions)


def _base(stamp_ns: int) -> BaseState:
    return BaseState.build(
        stamp_ns=stamp_ns,
        pose=Pose(position_m=(1.0, 2.0, 0.17), orientation_xyzw=(0.0, 0.0, 0.3826834, 0.9238795)),
        linear_velocity_m_s=(0.0, 0.0, 0.0),
        angular_velocity_rad_s=(0.0, 0.0, 0.0),
        linear_acceleration_m_s2=(0.0, 0.0, 9.81),
    )


def _validate(message: FrameTransforms | SceneUpdate) -> None:
    _, text = schema_for(type(message))
    jsonschema.validate(json.loads(message.model_dump_json()), json.loads(text))


def test_transforms_cover_every_link_and_compose_to_fk() -> None:
    """One transform per URDF joint plus world→base; composing them reproduces the analytic foot and tool FK."""
    core = VizCore()
    core.base = _base(0)
    joints = _joint_state(0, np.random.default_rng(1))
    tf, _ = core.on_joints(joints)
    assert tf is not None
    _validate(tf)
    model = build_model()
    assert len(tf.transforms) == len(model.joints) + 1
    by_child = {t.child_frame_id: t for t in tf.transforms}
    assert {link.name for link in model.links} <= set(by_child)

    def pose_in_base(link: str) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        t = by_child[link]
        local = (
            (t.translation.x, t.translation.y, t.translation.z),
            (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w),
        )
        return local if t.parent_frame_id == "base_link" else compose(pose_in_base(t.parent_frame_id), local)

    for frame, (position, _) in frames_in_base(joints.position_rad).items():
        np.testing.assert_allclose(pose_in_base(frame)[0], position, atol=1e-12)


def test_rates_follow_stamps() -> None:
    """At 50 Hz of sim time, 250 Hz joint states give one transform message in five."""
    core = VizCore(tf_rate_hz=50.0)
    rng = np.random.default_rng(2)
    emitted = sum(core.on_joints(_joint_state(i * 4_000_000, rng))[0] is not None for i in range(250))
    assert emitted == 50


def test_default_rates_are_thirty_and_ten_hz_on_the_stamp_grid() -> None:
    """By default a second of 250 Hz joint states gives 30 transform and 10 support messages, each the first joint
    state of its slot of stamps, so a replay started anywhere picks the same ones after its first."""
    rng = np.random.default_rng(4)
    feet = {leg: FootContact(in_contact=True, normal_force_n=5.0) for leg in LEGS}
    runs = []
    for first in (0, 7):
        core = VizCore(base=_base(0), contacts=FootContacts(stamp_ns=0, feet=feet))
        out = [(i * 4_000_000, *core.on_joints(_joint_state(i * 4_000_000, rng))) for i in range(first, 250)]
        runs.append(([t for t, tf, _ in out if tf], [t for t, _, scene in out if scene]))
    (tf, scene), (tf_late, scene_late) = runs
    assert len(tf) == 30 and len(scene) == 10
    assert tf_late[1:] == [t for t in tf if t > 7 * 4_000_000] and scene_late[1:] == scene[1:]


def test_nothing_is_made_that_is_not_asked_for() -> None:
    """wants() says whether on_joints would make anything; with tf=False no transforms come, nor is the slot
    spent, so asking again at the same stamp gives them."""
    rng = np.random.default_rng(5)
    core = VizCore()
    joints = _joint_state(0, rng)
    assert core.wants(0) and not core.wants(0, tf=False, scene=False)
    assert core.on_joints(joints, tf=False, scene=False) == (None, None)
    tf, scene = core.on_joints(joints)
    assert tf is not None and scene is None  # no base state or contacts yet: no support polygon
    assert not core.wants(4_000_000, scene=False) and core.on_joints(_joint_state(4_000_000, rng))[0] is None


def test_support_scene_validates_and_has_stance_feet() -> None:
    """The support polygon holds one point per stance foot and validates against foxglove.SceneUpdate."""
    core = VizCore()
    core.base = _base(0)
    feet = {leg: FootContact(in_contact=leg != "left_front", normal_force_n=5.0) for leg in LEGS}
    core.contacts = FootContacts(stamp_ns=0, feet=feet)
    _, scene = core.on_joints(_joint_state(0, np.random.default_rng(3)))
    assert scene is not None
    _validate(scene)
    assert len(scene.entities[0].lines[0].points) == 3


def test_terrain_scene_validates() -> None:
    """Every terrain kind draws as a valid SceneUpdate; steps draw one box per step and landing."""
    for text in ("flat", "slope:10", "steps:0.02", "rough:0.01:3"):
        scene = terrain_scene(parse_terrain(text), 0)
        _validate(scene)
    assert len(terrain_scene(parse_terrain("steps:0.02"), 0).entities[0].cubes) > 2


def test_parcels_draw_as_cubes() -> None:
    """Tracked objects (parcels) become one cube each in a valid foxglove.SceneUpdate, at the scene rate."""
    from mulebot.schemas.state import ObjectPose, ObjectStates

    core = VizCore(scene_rate_hz=10.0)
    parcel = ObjectPose(size_m=(0.1, 0.2, 0.12), position_m=(0.5, 0.0, 0.06), orientation_xyzw=(0.0, 0.0, 0.0, 1.0))
    objects = ObjectStates(stamp_ns=0, objects={"parcel_0": parcel, "parcel_1": parcel})
    scene = core.on_objects(objects)
    assert scene is not None
    _validate(scene)
    assert scene.entities[0].id == "parcels" and len(scene.entities[0].cubes) == 2
    assert core.on_objects(ObjectStates(stamp_ns=50_000_000, objects=objects.objects)) is None  # not yet due
