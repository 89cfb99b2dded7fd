"""Strict message models: round trips, rejections, and Foxglove messages against the official schemas."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from pydantic import ValidationError

from mulebot.errors import UnreachableTargetError
from mulebot.robot.names import ALL_JOINTS, FOOT_FRAMES, LEGS, TOOL_FRAMES, arm_joints, leg_joints
from mulebot.schemas import (
    BaseState,
    BatchFailure,
    BodyPoseCommand,
    ErrorReply,
    FkReply,
    FkRequest,
    FootContact,
    FootContacts,
    FootTargets,
    FrameStates,
    FrameTransforms,
    GaitCommand,
    IkArmBatchReply,
    IkArmBatchRequest,
    IkArmReply,
    IkArmRequest,
    IkLegBatchReply,
    IkLegBatchRequest,
    IkLegReply,
    IkLegRequest,
    JointCommand,
    JointState,
    Pose,
    RecorderControlRequest,
    RecorderStatus,
    SceneUpdate,
    ServiceHealth,
    SimClock,
    SimControlReply,
    SimControlRequest,
    StrictModel,
    VelocityCommand,
    parse_request,
)
from mulebot.schemas import foxglove as fg
from mulebot.schemas.arms import ArmGoal, ArmStatus, ToolTarget
from mulebot.schemas.export import schema_for
from mulebot.schemas.mission import (
    DeliverReply,
    DeliverRequest,
    MissionCancel,
    MissionResult,
    MissionStage,
    MissionStatus,
    MissionStatusRequest,
)
from mulebot.schemas.registry import all_models
from mulebot.schemas.state import ObjectPose, ObjectStates, StateSnapshot, rpy_from_xyzw, xyzw_from_rpy

GOLDEN = Path(__file__).parent / "golden_foxglove"
PACKAGE_COPY = Path(__file__).parents[1] / "schemas" / "foxglove_jsonschema"
GOLDEN_SHA256 = {
    "FrameTransforms.json": "95a598789fd7e5a588448cd527fce6a90830a64613ed0daa514a954f7c597099",
    "SceneUpdate.json": "bc563208a8b4bb2eaecd17713405ef2d9ba87264ac73ae375ba5ab30368c8991",
}
IK_JSON = '{"leg": "left_front", "foot": [0.1016, 0.1038, -0.16]}'
Q_YAW_90 = (0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5))
POSE = Pose(position_m=(0.1, 0.2, -0.3), orientation_xyzw=(0.0, 0.0, 0.0, 1.0))
finite = st.floats(allow_nan=False, allow_infinity=False)


def _scene() -> SceneUpdate:
    t = fg.Time.from_ns(1_500_000_000)
    pose = fg.Pose(position=fg.Vector3(x=1.0, y=0.0, z=0.05))
    grey, red = fg.Color(r=0.5, g=0.5, b=0.5), fg.Color(r=1.0, g=0.0, b=0.0, a=0.8)
    corners = [fg.Point3(x=x, y=y, z=0.0) for x, y in ((0.2, 0.1), (0.2, -0.1), (-0.2, -0.1), (-0.2, 0.1))]
    terrain = fg.SceneEntity(
        timestamp=t,
        frame_id="world",
        id="terrain",
        cubes=[fg.CubePrimitive(pose=pose, size=fg.Vector3(x=0.4, y=0.3, z=0.1), color=grey)],
        triangles=[fg.TriangleListPrimitive(pose=pose, points=corners[:3], color=grey)],
        metadata=[fg.KeyValuePair(key="seed", value="7")],
    )
    support = fg.SceneEntity(
        timestamp=t,
        frame_id="base",
        id="support_polygon",
        lifetime=fg.Duration(sec=1),
        lines=[fg.LinePrimitive(type=fg.LINE_LOOP, pose=pose, thickness=0.01, points=corners, color=red)],
        spheres=[fg.SpherePrimitive(pose=pose, size=fg.Vector3(x=0.04, y=0.04, z=0.04), color=red)],
        arrows=[
            fg.ArrowPrimitive(
                pose=pose, shaft_length=0.2, shaft_diameter=0.01, head_length=0.05, head_diameter=0.02, color=red
            )
        ],
        texts=[fg.TextPrimitive(pose=pose, font_size=12.0, color=red, text="stance")],
    )
    deletion = fg.SceneEntityDeletion(timestamp=t, type=fg.DELETE_MATCHING_ID, id="parcel_3")
    return SceneUpdate(deletions=[deletion], entities=[terrain, support])


def _tf() -> FrameTransforms:
    transform = fg.FrameTransform(
        timestamp=fg.Time(sec=3, nsec=999_999_999),
        parent_frame_id="world",
        child_frame_id="base",
        translation=fg.Vector3(x=1.0, y=2.0, z=0.3),
        rotation=fg.Quaternion(x=0.0, y=0.0, z=math.sqrt(0.5), w=math.sqrt(0.5)),
    )
    return FrameTransforms(transforms=[transform])


SAMPLES: list[StrictModel] = [
    JointState(
        stamp_ns=5,
        position_rad=dict.fromkeys(ALL_JOINTS, 0.1),
        velocity_rad_s=dict.fromkeys(ALL_JOINTS, -0.2),
        effort_nm=dict.fromkeys(ALL_JOINTS, 1.5),
    ),
    BaseState.build(
        stamp_ns=10,
        pose=Pose(position_m=(0.0, 0.0, 0.3), orientation_xyzw=Q_YAW_90),
        linear_velocity_m_s=(0.2, 0.0, 0.0),
        angular_velocity_rad_s=(0.0, 0.0, 0.1),
        linear_acceleration_m_s2=(0.0, 0.0, 9.81),
    ),
    FootContacts(stamp_ns=1, feet={leg: FootContact(in_contact=True, normal_force_n=30.0) for leg in LEGS}),
    SimClock(stamp_ns=2_000_000, step=2, real_time_factor=1.0),
    FrameStates(stamp_ns=5, frames=dict.fromkeys(FOOT_FRAMES + TOOL_FRAMES, POSE)),
    JointCommand(stamp_ns=0, group="legs", position_rad={"left_front_hip": 0.3}, source="ik"),
    FootTargets(stamp_ns=0, feet_in_base_m={"left_front": (0.1, 0.1, -0.16)}, swing={"left_front": True}),
    VelocityCommand(stamp_ns=0, vx_m_s=0.3, yaw_rate_rad_s=-0.1),
    BodyPoseCommand(stamp_ns=0, height_m=0.18, pitch_rad=0.05),
    GaitCommand(stamp_ns=0, gait="trot"),
    ArmGoal(stamp_ns=0, goal_id="g1", tools={"left": ToolTarget(tool_in_base_m=(0.3, 0.125, -0.1))}, payload_kg=0.5),
    ArmStatus(stamp_ns=1, goal_id="g1", state="moving", progress=0.5, duration_s=2.0),
    MissionStage(stamp_ns=7, stage="set_down", event="failed", duration_s=3.5, error="unreachable", message="far"),
    DeliverRequest(seed=3, gait="trot", parcel_mass_kg=0.4, door_distance_m=0.6),
    DeliverReply(accepted=False, error="unreachable", message="too far", distance_m=4.0, beyond_m=1.0),
    MissionStatus(stamp_ns=9, state="running", mission_id="m1", stage="walk"),
    MissionCancel(mission_id="m1"),
    MissionStatusRequest(),
    MissionResult(stamp_ns=11, mission_id="m1", state="done", success=True, summary={"stages": []}),
    SimControlRequest(op="reset", seed=3, base_position_m=(0.0, 0.0, 0.3), base_yaw_rad=0.5),
    SimControlRequest(
        op="spawn_parcel", parcel_size_m=(0.1, 0.2, 0.12), parcel_mass_kg=0.5, parcel_position_m=(0.4, 0.0, 0.1)
    ),
    ObjectStates(
        stamp_ns=3,
        objects={
            "parcel_0": ObjectPose(
                size_m=(0.1, 0.2, 0.12), position_m=(0.4, 0.0, 0.06), orientation_xyzw=(0.0, 0.0, 0.0, 1.0)
            )
        },
    ),
    SimControlReply(ok=True, mode="lockstep", paused=False, step=10, stamp_ns=10_000_000, message="reset"),
    RecorderControlRequest(op="start", path="recordings/a.mcap"),
    RecorderStatus(recording=True, path="a.mcap", messages=3, bytes=900, rate_hz=50.0, dropped=0, gaps=0, channels=4),
    IkLegRequest.model_validate_json(IK_JSON),
    IkLegReply(
        leg="left_front", joints=dict.fromkeys(leg_joints("left_front"), 0.2), branch="backward", residual_m=1e-12
    ),
    IkLegBatchRequest(leg="right_rear", feet=[(0.1, -0.1, -0.16), (9.0, 0.0, 0.0)], branch="forward"),
    IkLegBatchReply(
        leg="right_rear",
        joint_names=leg_joints("right_rear"),
        positions_rad=[(0.1, -0.5), None],
        failures=[BatchFailure(index=1, error="unreachable", message="too far", distance_m=8.7)],
    ),
    IkArmRequest(
        arm="left", tool=(0.3, 0.1, 0.2), pitch_rad=0.0, branch="up", current=dict.fromkeys(arm_joints("left"), 0.0)
    ),
    IkArmReply(arm="left", joints=dict.fromkeys(arm_joints("left"), 0.1), branch="up", pitch_rad=0.0, residual_m=0.0),
    IkArmBatchRequest(arm="right", tools=[(0.3, -0.1, 0.2)] * 2, pitch_rad=[0.0, 0.1]),
    IkArmBatchReply(arm="right", joint_names=arm_joints("right"), positions_rad=[(0.1, 0.2, 0.3)], failures=[]),
    FkRequest(joints={"left_front_hip": 0.1, "left_front_knee": -0.4}),
    FkReply(frames={"left_front_foot": POSE}),
    _tf(),
    _scene(),
    ServiceHealth(service="gait", robot="mule1", pid=42, started_ns=1_700_000_000_000_000_000, version="0.1.0"),
    ErrorReply.from_error(UnreachableTargetError("foot out of reach", leg="left_front", distance_m=0.05)),
]


def _snapshot(stamp_ns: int = 5) -> StateSnapshot:
    """A snapshot of the state samples above, restamped to one instant."""
    parts = {type(s): s.model_copy(update={"stamp_ns": stamp_ns}) for s in SAMPLES}
    return StateSnapshot(
        stamp_ns=stamp_ns,
        base=parts[BaseState],  # type: ignore[arg-type]
        joints=parts[JointState],  # type: ignore[arg-type]
        contacts=parts[FootContacts],  # type: ignore[arg-type]
        objects=parts[ObjectStates],  # type: ignore[arg-type]
    )


SAMPLES.append(_snapshot())


def test_a_snapshot_holds_one_instant() -> None:
    """A snapshot whose parts carry another stamp than its own is rejected, naming them."""
    data = json.loads(_snapshot().model_dump_json())
    data["contacts"]["stamp_ns"] = data["objects"]["stamp_ns"] = 6
    with pytest.raises(ValidationError) as exc:
        StateSnapshot.model_validate(data)
    assert _errors(exc) == ["stamp_mismatch"]
    assert "contacts, objects" in str(exc.value)


def _id(sample: StrictModel) -> str:
    return type(sample).__name__


def _errors(exc: pytest.ExceptionInfo[ValidationError]) -> list[str]:
    return [e["type"] for e in exc.value.errors()]


def test_samples_cover_every_registered_model() -> None:
    """There is a sample of every model the registry knows."""
    assert set(all_models()) <= {type(s) for s in SAMPLES}


@pytest.mark.parametrize("sample", SAMPLES, ids=_id)
def test_json_round_trip(sample: StrictModel) -> None:
    """model -> JSON -> model gives the same model."""
    assert type(sample).model_validate_json(sample.model_dump_json()) == sample


@pytest.mark.parametrize("sample", SAMPLES, ids=_id)
def test_python_and_json_dict_round_trip(sample: StrictModel) -> None:
    """model_dump() and json.loads() of the JSON both validate back to the same model."""
    model = type(sample)
    assert model.model_validate(sample.model_dump()) == sample
    assert model.model_validate(json.loads(sample.model_dump_json())) == sample


@pytest.mark.parametrize("sample", SAMPLES, ids=_id)
def test_unknown_field_rejected(sample: StrictModel) -> None:
    """An unknown top-level field is rejected (ErrorReply alone keeps it as a detail)."""
    data = json.loads(sample.model_dump_json()) | {"bogus_field": 1}
    if isinstance(sample, ErrorReply):
        assert ErrorReply.model_validate(data).model_extra == {
            "leg": "left_front",
            "distance_m": 0.05,
            "bogus_field": 1,
        }
        return
    with pytest.raises(ValidationError) as exc:
        type(sample).model_validate(data)
    assert _errors(exc) == ["extra_forbidden"]


def test_unknown_nested_field_rejected() -> None:
    """An unknown field inside a nested model is rejected too."""
    data = json.loads(SAMPLES[4].model_dump_json())
    data["frames"]["left_front_foot"]["colour"] = 1
    with pytest.raises(ValidationError) as exc:
        FrameStates.model_validate(data)
    assert _errors(exc) == ["extra_forbidden"]


NON_FINITE_JSON = [
    (VelocityCommand, '{"stamp_ns": 0, "vx_m_s": NaN, "yaw_rate_rad_s": 0}'),
    (VelocityCommand, '{"stamp_ns": 0, "vx_m_s": Infinity, "yaw_rate_rad_s": 0}'),
    (VelocityCommand, '{"stamp_ns": 0, "vx_m_s": 0, "yaw_rate_rad_s": -Infinity}'),
    (VelocityCommand, '{"stamp_ns": 0, "vx_m_s": 1e400, "yaw_rate_rad_s": 0}'),
    (IkLegRequest, '{"leg": "left_front", "foot": [0.1, NaN, -0.16]}'),
    (IkLegBatchRequest, '{"leg": "left_front", "feet": [[0, 0, -0.1], [0.1, 0.1, Infinity]]}'),
    (JointState, '{"stamp_ns": 0, "position_rad": {"left_front_hip": NaN}}'),
    (FkReply, '{"frames": {"left_front_foot": {"position_m": [0, 0, 0], "orientation_xyzw": [0, 0, NaN, 1]}}}'),
    (IkArmBatchRequest, '{"arm": "left", "tools": [[0.3, 0, 0.2]], "pitch_rad": [NaN]}'),
    (fg.Vector3, '{"x": 0, "y": NaN, "z": 0}'),
]


@pytest.mark.parametrize(("model", "payload"), NON_FINITE_JSON)
def test_non_finite_json_rejected(model: type[StrictModel], payload: str) -> None:
    """NaN and +-Infinity (and overflowing numbers) are rejected in scalars, tuples, lists and dicts."""
    with pytest.raises(ValidationError) as exc:
        model.model_validate_json(payload)
    assert "finite_number" in _errors(exc)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_python_rejected(bad: float) -> None:
    """Python NaN and infinities are rejected in a vector, a dict and a list of vectors."""
    with pytest.raises(ValidationError):
        IkLegRequest(leg="left_front", foot=(0.1, bad, 0.0))
    with pytest.raises(ValidationError):
        JointCommand(stamp_ns=0, group="legs", position_rad={"left_front_hip": bad}, source="t")
    with pytest.raises(ValidationError):
        IkLegBatchRequest(leg="left_front", feet=[(0.0, 0.0, 0.0), (bad, 0.0, 0.0)])


def test_int_accepted_for_float() -> None:
    """A JSON integer is accepted where a float is expected, and becomes a float."""
    cmd = VelocityCommand.model_validate_json('{"stamp_ns": 0, "vx_m_s": 1, "yaw_rate_rad_s": 0}')
    assert cmd.vx_m_s == 1.0 and isinstance(cmd.vx_m_s, float)


def test_exact_ik_json_parses() -> None:
    """The documented IK request parses, with the foot as a tuple and no branch."""
    request = IkLegRequest.model_validate_json(IK_JSON)
    assert request.foot == (0.1016, 0.1038, -0.16)
    assert request.leg == "left_front" and request.branch is None and request.current is None


def test_vectors_accept_python_lists() -> None:
    """A Python list (e.g. from json.loads or numpy's tolist) is accepted for a tuple field."""
    assert IkLegRequest.model_validate(json.loads(IK_JSON)).foot == (0.1016, 0.1038, -0.16)
    assert IkLegRequest(leg="left_front", foot=[0, 0, -0.2]).foot == (0.0, 0.0, -0.2)  # type: ignore[arg-type]


STRING_FOR_NUMBER = [
    (VelocityCommand, '{"stamp_ns": 0, "vx_m_s": "1.0", "yaw_rate_rad_s": 0}'),
    (VelocityCommand, '{"stamp_ns": "5", "vx_m_s": 1.0, "yaw_rate_rad_s": 0}'),
    (VelocityCommand, '{"stamp_ns": 0, "vx_m_s": true, "yaw_rate_rad_s": 0}'),
    (VelocityCommand, '{"stamp_ns": 1.5, "vx_m_s": 1.0, "yaw_rate_rad_s": 0}'),
    (IkLegRequest, '{"leg": "left_front", "foot": ["0.1", 0.1, -0.16]}'),
    (IkLegRequest, '{"leg": "left_front", "foot": "0.1, 0.1, -0.16"}'),
    (JointState, '{"stamp_ns": 0, "position_rad": {"left_front_hip": "0.1"}}'),
    (FootContact, '{"in_contact": 1, "normal_force_n": 0}'),
]


@pytest.mark.parametrize(("model", "payload"), STRING_FOR_NUMBER)
def test_no_type_coercion(model: type[StrictModel], payload: str) -> None:
    """Strings are never numbers, bools never floats, floats never ints, ints never bools."""
    with pytest.raises(ValidationError):
        model.model_validate_json(payload)


def test_bad_joint_name_rejected_with_valid_names() -> None:
    """An unknown joint name is rejected and the message lists the valid names."""
    with pytest.raises(ValidationError) as exc:
        JointState(stamp_ns=0, position_rad={"left_front_kne": 0.0})
    assert _errors(exc) == ["unknown_name"]
    assert "left_front_kne" in str(exc.value) and "left_front_knee" in str(exc.value)


def test_bad_frame_name_rejected() -> None:
    """An unknown frame name in FK output is rejected."""
    with pytest.raises(ValidationError, match="left_front_tool"):
        FkReply(frames={"left_front_tool": POSE})


def test_wrong_group_joint_rejected() -> None:
    """A joint command may only name joints of its own group."""
    with pytest.raises(ValidationError) as exc:
        JointCommand(stamp_ns=0, group="arms", position_rad={"left_front_hip": 0.0}, source="arms")
    assert _errors(exc) == ["wrong_group"]
    assert "left_arm_shoulder" in str(exc.value)


def test_partial_group_accepted() -> None:
    """A joint command may name any non-empty subset of its group."""
    cmd = JointCommand(stamp_ns=0, group="grippers", position_rad={"right_arm_gripper": 0.01}, source="arms")
    assert list(cmd.position_rad) == ["right_arm_gripper"]
    with pytest.raises(ValidationError):
        JointCommand(stamp_ns=0, group="grippers", position_rad={}, source="arms")


@pytest.mark.parametrize("q", [(0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.01), (1.0, 1.0, 0.0, 0.0)])
def test_non_unit_quaternion_rejected(q: tuple[float, float, float, float]) -> None:
    """A quaternion whose norm is not 1 (within 1e-6) is rejected."""
    with pytest.raises(ValidationError) as exc:
        Pose(position_m=(0.0, 0.0, 0.0), orientation_xyzw=q)
    assert _errors(exc) == ["quaternion_norm"]


def test_nearly_unit_quaternion_accepted() -> None:
    """A quaternion within 1e-6 of unit norm is accepted."""
    Pose(position_m=(0.0, 0.0, 0.0), orientation_xyzw=(0.0, 0.0, 0.0, 1.0 + 5e-7))


@pytest.mark.parametrize("stamp", [-1, 2**63])
def test_stamp_out_of_range_rejected(stamp: int) -> None:
    """Stamps are non-negative and fit a signed 64-bit integer."""
    with pytest.raises(ValidationError):
        SimClock(stamp_ns=stamp, step=0, real_time_factor=1.0)


def test_models_are_frozen() -> None:
    """A message cannot be changed after it is made."""
    cmd = VelocityCommand(stamp_ns=0, vx_m_s=0.0, yaw_rate_rad_s=0.0)
    with pytest.raises(ValidationError):
        cmd.vx_m_s = 1.0  # type: ignore[misc]


def test_foot_contacts_need_all_four_legs() -> None:
    """FootContacts without every leg is rejected and names the missing one."""
    feet = {leg: FootContact(in_contact=False, normal_force_n=0.0) for leg in LEGS[:3]}
    with pytest.raises(ValidationError, match="left_rear"):
        FootContacts(stamp_ns=0, feet=feet)
    with pytest.raises(ValidationError):
        FootContact(in_contact=True, normal_force_n=-1.0)


def test_foot_targets_rules() -> None:
    """Foot targets need at least one leg, known legs, and swing flags only for targeted legs."""
    with pytest.raises(ValidationError):
        FootTargets(stamp_ns=0, feet_in_base_m={})
    with pytest.raises(ValidationError):
        FootTargets.model_validate_json('{"stamp_ns": 0, "feet_in_base_m": {"middle": [0, 0, 0]}}')
    with pytest.raises(ValidationError, match="right_rear"):
        FootTargets(stamp_ns=0, feet_in_base_m={"left_front": (0, 0, 0)}, swing={"right_rear": True})


def test_joint_state_vectors_match_positions() -> None:
    """Velocity and effort are empty or name the same joints as position."""
    JointState(stamp_ns=0, position_rad={"left_front_hip": 0.0})
    with pytest.raises(ValidationError) as exc:
        JointState(stamp_ns=0, position_rad={"left_front_hip": 0.0}, velocity_rad_s={"left_front_knee": 0.0})
    assert _errors(exc) == ["joint_mismatch"]


def test_base_state_rpy_must_match_quaternion() -> None:
    """roll/pitch/yaw that disagree with the quaternion are rejected; build() fills them in."""
    good = SAMPLES[1]
    assert isinstance(good, BaseState)
    assert good.yaw_rad == pytest.approx(math.pi / 2) and good.roll_rad == pytest.approx(0.0)
    with pytest.raises(ValidationError) as exc:
        BaseState.model_validate(good.model_dump() | {"yaw_rad": 0.0})
    assert _errors(exc) == ["rpy_mismatch"]


unit_range = st.floats(-1.0, 1.0)


@given(st.tuples(unit_range, unit_range, unit_range, unit_range).filter(lambda q: sum(c * c for c in q) > 0.01))
@example((1.0, 0.0, 1.0, 0.0))
@example((0.0, 1.0, 0.0, 1.0))
@example((0.5, 0.5, 0.5, 0.5))
def test_base_state_build_accepts_any_orientation(raw: tuple[float, float, float, float]) -> None:
    """BaseState.build() accepts every unit quaternion, gimbal lock included."""
    norm = math.sqrt(sum(c * c for c in raw))
    q = (raw[0] / norm, raw[1] / norm, raw[2] / norm, raw[3] / norm)
    BaseState.build(
        stamp_ns=0,
        pose=Pose(position_m=(0, 0, 0), orientation_xyzw=q),
        linear_velocity_m_s=(0, 0, 0),
        angular_velocity_rad_s=(0, 0, 0),
        linear_acceleration_m_s2=(0, 0, 9.81),
    )


@pytest.mark.parametrize("offset", [1e-4, 1e-7, 1e-9, 1e-11, 0.0])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_base_state_build_near_gimbal_lock(offset: float, sign: float) -> None:
    """build() stays within tolerance at and near pitch = +-pi/2 with any roll and yaw."""
    q = xyzw_from_rpy(0.7, sign * (math.pi / 2 - offset), -1.2)
    state = BaseState.build(
        stamp_ns=0,
        pose=Pose(position_m=(0, 0, 0), orientation_xyzw=q),
        linear_velocity_m_s=(0, 0, 0),
        angular_velocity_rad_s=(0, 0, 0),
        linear_acceleration_m_s2=(0, 0, 9.81),
    )
    assert state.pitch_rad == pytest.approx(sign * (math.pi / 2 - offset), abs=1e-7)


@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1))
def test_rpy_quaternion_round_trip(roll: float, pitch: float, yaw: float) -> None:
    """rpy -> quaternion -> rpy is the identity away from gimbal lock."""
    assert rpy_from_xyzw(xyzw_from_rpy(roll, pitch, yaw)) == pytest.approx((roll, pitch, yaw), abs=1e-9)


@given(finite, finite)
def test_any_finite_float_round_trips_exactly(vx: float, yaw_rate: float) -> None:
    """Every finite float survives model -> JSON -> model bit for bit."""
    cmd = VelocityCommand(stamp_ns=0, vx_m_s=vx, yaw_rate_rad_s=yaw_rate)
    back = VelocityCommand.model_validate_json(cmd.model_dump_json())
    assert (back.vx_m_s, back.yaw_rate_rad_s) == (vx, yaw_rate)


@given(st.tuples(finite, finite, finite), st.integers(0, 2**63 - 1))
def test_any_vector_and_stamp_round_trip(foot: tuple[float, float, float], stamp: int) -> None:
    """Every finite vector and every valid stamp round trip through JSON."""
    targets = FootTargets(stamp_ns=stamp, feet_in_base_m={"right_front": foot})
    assert FootTargets.model_validate_json(targets.model_dump_json()) == targets


def test_ik_current_must_be_own_joints() -> None:
    """IK 'current' must hold exactly the limb's own joints."""
    with pytest.raises(ValidationError, match="must name exactly"):
        IkLegRequest(leg="left_front", foot=(0, 0, -0.1), current={"right_front_hip": 0.0, "right_front_knee": 0})
    with pytest.raises(ValidationError):
        IkArmRequest(arm="right", tool=(0.3, 0, 0.2), current={"right_arm_shoulder": 0.0})
    with pytest.raises(ValidationError):
        IkLegReply(leg="left_front", joints={"left_front_hip": 0.0}, branch="forward", residual_m=0.0)


def test_batch_reply_consistency() -> None:
    """Batch replies name the limb's joints in order, and list a failure for each null position only."""
    kwargs: dict[str, Any] = {"leg": "left_front", "joint_names": leg_joints("left_front")}
    with pytest.raises(ValidationError) as exc:
        IkLegBatchReply(**kwargs, positions_rad=[None], failures=[])
    assert _errors(exc) == ["batch_mismatch"]
    with pytest.raises(ValidationError):
        IkLegBatchReply(**kwargs, positions_rad=[(0.0, 0.0)], failures=[BatchFailure(index=0, error="x", message="y")])
    with pytest.raises(ValidationError):
        IkLegBatchReply(
            leg="left_front", joint_names=("left_front_knee", "left_front_hip"), positions_rad=[], failures=[]
        )


def test_batch_sizes() -> None:
    """Batch requests hold 1 to 1,000,000 targets; per-tool pitches must match the tools."""
    with pytest.raises(ValidationError):
        IkLegBatchRequest(leg="left_front", feet=[])
    too_many = '{"leg": "left_front", "feet": [' + ",".join(["[0,0,0]"] * 1_000_001) + "]}"
    with pytest.raises(ValidationError) as exc:
        IkLegBatchRequest.model_validate_json(too_many)
    assert _errors(exc) == ["too_long"]
    with pytest.raises(ValidationError) as exc:
        IkArmBatchRequest(arm="left", tools=[(0.3, 0.0, 0.2)], pitch_rad=[0.0, 0.1])
    assert _errors(exc) == ["length_mismatch"]
    assert IkArmBatchRequest(arm="left", tools=[(0.3, 0.0, 0.2)], pitch_rad=1).pitch_rad == 1.0


def test_sim_control_fields_match_op() -> None:
    """A sim control request may only set the fields of its op; set_mode needs a mode."""
    SimControlRequest(op="step", steps=5)
    SimControlRequest(op="set_mode", mode="free")
    for bad in (
        {"op": "status", "steps": 1},
        {"op": "set_mode"},
        {"op": "pause", "seed": 1},
        {"op": "step", "steps": 0},
    ):
        with pytest.raises(ValidationError):
            SimControlRequest.model_validate(bad)


def test_recorder_path_only_when_opening() -> None:
    """A recorder path may only come with start or split."""
    RecorderControlRequest(op="split", path="b.mcap")
    with pytest.raises(ValidationError):
        RecorderControlRequest(op="stop", path="b.mcap")


def test_error_reply_from_mulebot_error() -> None:
    """A MulebotError becomes an ErrorReply with its code, message and details."""
    reply = ErrorReply.from_error(UnreachableTargetError("foot out of reach", leg="left_front", distance_m=0.05))
    assert json.loads(reply.model_dump_json()) == {
        "error": "unreachable",
        "message": "foot out of reach",
        "leg": "left_front",
        "distance_m": 0.05,
    }


def test_error_reply_from_validation_error() -> None:
    """A bad request becomes invalid_request naming the first problem, with a compact error list."""
    reply = parse_request(IkLegRequest, b'{"leg": "left_middle", "foot": [0.1, NaN, 0]}')
    assert isinstance(reply, ErrorReply)
    assert reply.error == "invalid_request"
    assert reply.message.startswith("invalid IkLegRequest request: leg: ") and "(and 1 more)" in reply.message
    assert reply.model_extra is not None
    assert [e["loc"] for e in reply.model_extra["errors"]] == ["leg", "foot.1"]
    assert ErrorReply.model_validate_json(reply.model_dump_json()) == reply


@pytest.mark.parametrize("payload", [b"{not json", b"\xff\xfe", b""])
def test_error_reply_for_invalid_json(payload: bytes) -> None:
    """Bytes that are not JSON give invalid_json."""
    reply = parse_request(IkLegRequest, payload)
    assert isinstance(reply, ErrorReply) and reply.error == "invalid_json"


def test_parse_request_returns_the_model() -> None:
    """A good payload parses to the model."""
    assert parse_request(IkLegRequest, IK_JSON.encode()) == IkLegRequest.model_validate_json(IK_JSON)


def _official(name: str) -> dict[str, Any]:
    schema: dict[str, Any] = json.loads((GOLDEN / f"{name}.json").read_text("utf-8"))
    return schema


@pytest.mark.parametrize("sample", [_tf(), _scene(), SceneUpdate(), FrameTransforms(transforms=[])], ids=_id)
def test_foxglove_samples_validate_against_official_schemas(sample: FrameTransforms | SceneUpdate) -> None:
    """Our Foxglove messages, as JSON, validate against Foxglove's official JSON schemas."""
    schema = _official(type(sample).__name__)
    jsonschema.Draft202012Validator(schema).validate(json.loads(sample.model_dump_json()))


def test_official_schema_check_can_fail() -> None:
    """The official-schema check rejects a message without a required field or with a bad value."""
    data = json.loads(_scene().model_dump_json())
    del data["entities"][0]["cylinders"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, _official("SceneUpdate"))
    data = json.loads(_tf().model_dump_json())
    data["transforms"][0]["timestamp"]["nsec"] = 1_000_000_000
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, _official("FrameTransforms"))


@pytest.mark.parametrize("name", sorted(GOLDEN_SHA256))
def test_official_schema_copies_are_identical_and_pinned(name: str) -> None:
    """The shipped schema text equals the golden copy, whose hash is pinned."""
    golden = (GOLDEN / name).read_bytes()
    assert hashlib.sha256(golden).hexdigest() == GOLDEN_SHA256[name]
    assert (PACKAGE_COPY / name).read_bytes() == golden
    assert schema_for(FrameTransforms if name.startswith("Frame") else SceneUpdate)[1] == golden.decode()


def test_foxglove_time_from_ns() -> None:
    """Time.from_ns splits nanoseconds into sec and nsec."""
    assert fg.Time.from_ns(3_000_000_007) == fg.Time(sec=3, nsec=7)


@pytest.mark.parametrize("sample", SAMPLES, ids=_id)
def test_sample_validates_against_exported_schema(sample: StrictModel) -> None:
    """Every exported JSON schema is valid and accepts the sample's JSON."""
    schema = json.loads(schema_for(type(sample))[1])
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.Draft202012Validator(schema).validate(json.loads(sample.model_dump_json()))


def test_exported_schema_lists_joint_names() -> None:
    """Joint-keyed dicts say which keys they take in the exported schema."""
    schema = json.loads(schema_for(JointState)[1])
    assert schema["properties"]["position_rad"]["propertyNames"] == {"enum": list(ALL_JOINTS)}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"stamp_ns": 0, "position_rad": {"nose": 0.0}}, schema)
