"""The IK service over real Zenoh: queries agree with mulebot.robot.kinematics, bad requests get typed errors,
and foot targets stream into leg joint commands."""

from __future__ import annotations

import json
import queue
from collections.abc import Iterator

import numpy as np
import pytest
import zenoh

from mulebot.bus import ServiceContext, query_json, started_service
from mulebot.errors import ServiceError
from mulebot.robot.kinematics import (
    BranchChoice,
    arm_ik,
    arm_ik_batch,
    foot_in_base_m,
    leg_ik,
    leg_ik_batch,
    tool_in_base,
)
from mulebot.robot.names import ARMS, LEGS
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.commands import FootTargets, JointCommand
from mulebot.schemas.kinematics import IkArmBatchReply, IkArmReply, IkLegBatchReply, IkLegReply
from mulebot.schemas.registry import IK_ARM, IK_ARM_BATCH, IK_LEG, IK_LEG_BATCH
from mulebot.services.ik.node import setup
from mulebot.services.ik.stream import FootStream
from tests.zenoh_fixtures import TokenWatch, service_args, service_process

ROBOT = "iktest"
EXACT = 1e-12
WAIT_S = 60.0
LEG = DEFAULT_SPEC.leg
ARM = DEFAULT_SPEC.arm


@pytest.fixture(scope="module")
def ik(router: str, tokens: TokenWatch) -> Iterator[ServiceContext]:
    """The IK service running in this process, connected to the module's router, ready."""
    with started_service("ik", service_args(router, "--robot", ROBOT), setup, follow_clock=False) as ctx:
        tokens.wait(f"mulebot/{ROBOT}/alive/ik", WAIT_S)
        yield ctx


def _feet(rng: np.random.Generator, leg: str, n: int) -> np.ndarray:
    hip = rng.uniform(LEG.hip_limit.lower, LEG.hip_limit.upper, n)
    knee = rng.uniform(0.05, LEG.knee_limit.upper, n)
    return np.array([foot_in_base_m(leg, h, k) for h, k in zip(hip, knee, strict=True)])  # type: ignore[arg-type]


def _arm_targets(rng: np.random.Generator, arm: str, n: int) -> list[tuple[tuple[float, float, float], float]]:
    limits = (ARM.shoulder_limit, ARM.elbow_limit, ARM.wrist_limit)
    out = []
    for _ in range(n):
        angles = tuple(float(rng.uniform(lim.lower, lim.upper)) for lim in limits)
        out.append(tool_in_base(arm, angles))  # type: ignore[arg-type]
    return out


@pytest.mark.integration
def test_leg_query_from_the_docs(ik: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """The documented request gets hip and knee by URDF joint name and a residual below 1e-12 m."""
    reply = query_json(zenoh_client, IK_LEG, {"leg": "left_front", "foot": [0.1016, 0.1038, -0.16]})
    assert isinstance(reply, IkLegReply)
    assert set(reply.joints) == {"left_front_hip", "left_front_knee"}
    assert reply.residual_m < EXACT


@pytest.mark.integration
def test_leg_queries_agree_with_local_ik(ik: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """For seeded random reachable feet of every leg, the service's angles equal leg_ik's within 1e-12."""
    rng = np.random.default_rng(1)
    for leg in LEGS:
        for foot in _feet(rng, leg, 10).tolist():
            reply = query_json(zenoh_client, IK_LEG, {"leg": leg, "foot": foot}, reply_model=IkLegReply)
            local = leg_ik(leg, tuple(foot)).joints()
            assert reply.joints.keys() == local.keys()
            assert max(abs(reply.joints[j] - local[j]) for j in local) <= EXACT
            assert reply.residual_m < 1e-9


@pytest.mark.integration
def test_leg_query_honours_branch_and_current(ik: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """An explicit branch, or the current angles, pick the knee branch as leg_ik does."""
    foot = foot_in_base_m("right_rear", 0.2, -0.6)
    backward = query_json(zenoh_client, IK_LEG, {"leg": "right_rear", "foot": foot, "branch": "backward"})
    assert isinstance(backward, IkLegReply) and backward.branch == "backward"
    current = {"right_rear_hip": 0.2, "right_rear_knee": -0.6}
    near = query_json(zenoh_client, IK_LEG, {"leg": "right_rear", "foot": foot, "current": current})
    assert isinstance(near, IkLegReply)
    assert near.branch == leg_ik("right_rear", foot, BranchChoice(current_rad=current)).branch == "backward"


@pytest.mark.integration
def test_arm_queries_agree_with_local_ik(ik: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """For seeded random reachable tool poses of both arms, the service's angles equal arm_ik's."""
    rng = np.random.default_rng(2)
    for arm in ARMS:
        for tool, pitch in _arm_targets(rng, arm, 10):
            request = {"arm": arm, "tool": tool, "pitch_rad": pitch}
            reply = query_json(zenoh_client, IK_ARM, request, reply_model=IkArmReply)
            local = arm_ik(arm, tool, pitch_rad=pitch)
            assert max(abs(reply.joints[j] - a) for j, a in local.joints().items()) <= EXACT
            assert reply.branch == local.branch and reply.residual_m < 1e-9


@pytest.mark.integration
def test_leg_batch_agrees_and_reports_failures(ik: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """Batch leg IK equals leg_ik_batch; unreachable and out-of-plane items are null with a failure entry."""
    feet = _feet(np.random.default_rng(3), "left_rear", 200)
    feet[5] = (feet[5, 0], feet[5, 1], -1.0)
    feet[9] = (feet[9, 0], 0.5, feet[9, 2])
    reply = query_json(zenoh_client, IK_LEG_BATCH, {"leg": "left_rear", "feet": feet.tolist()})
    assert isinstance(reply, IkLegBatchReply)
    local = leg_ik_batch("left_rear", feet)
    got = np.array([p if p is not None else (0.0, 0.0) for p in reply.positions_rad])
    assert np.abs(got - local.angles_rad).max() <= EXACT
    assert [(f.index, f.error) for f in reply.failures] == [(5, "unreachable"), (9, "out_of_plane")]
    assert reply.failures[0].distance_m == pytest.approx(local.distance_m[5], abs=EXACT)


@pytest.mark.integration
def test_arm_batch_agrees_with_local_batch(ik: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """Batch arm IK with one pitch per tool equals arm_ik_batch."""
    targets = _arm_targets(np.random.default_rng(4), "right", 100)
    tools = [t for t, _ in targets]
    pitches = [p for _, p in targets]
    reply = query_json(zenoh_client, IK_ARM_BATCH, {"arm": "right", "tools": tools, "pitch_rad": pitches})
    assert isinstance(reply, IkArmBatchReply) and reply.failures == []
    local = arm_ik_batch("right", np.array(tools), pitch_rad=np.array(pitches))
    assert np.abs(np.array(reply.positions_rad) - local.angles_rad).max() <= EXACT


BAD_LEG_REQUESTS = [
    (b'{"leg": "left_front", "foot": [0.1, 0.1', "invalid_json", None),
    (b"\xff\xfe not utf-8", "invalid_json", None),
    (b'{"leg": "left_front", "foot": [0.1016, 0.1038, -0.16], "speed": 1}', "invalid_request", "speed"),
    (b'{"leg": "left_front", "foot": [NaN, 0.1038, -0.16]}', "invalid_request", "foot.0"),
    (b'{"leg": "left_front"}', "invalid_request", "foot"),
    (b'{"leg": "left_front", "foot": ["0.1", 0.1038, -0.16]}', "invalid_request", "foot.0"),
    (b'{"leg": "middle", "foot": [0.1016, 0.1038, -0.16]}', "invalid_request", "leg"),
    (b"[1, 2, 3]", "invalid_request", "(root)"),
    (b'{"leg": "left_front", "foot": [0.1016, 0.1038, -0.9]}', "unreachable", None),
    (b'{"leg": "left_front", "foot": [0.1016, -0.1038, -0.16]}', "out_of_plane", None),
    (b'{"leg": "left_front", "foot": [1e308, 0.1038, -0.16]}', "unreachable", None),
]


@pytest.mark.integration
@pytest.mark.parametrize(("payload", "code", "loc"), BAD_LEG_REQUESTS)
def test_bad_leg_requests_get_typed_error_replies(
    ik: ServiceContext, zenoh_client: zenoh.Session, payload: bytes, code: str, loc: str | None
) -> None:
    """Each malformed, invalid or unsolvable leg request gets an error reply with the right code."""
    with pytest.raises(ServiceError) as caught:
        query_json(zenoh_client, IK_LEG, payload)
    reply = caught.value.details["reply"]
    assert reply["error"] == code, reply
    if loc is not None:
        assert loc in [e["loc"] for e in reply["errors"]]
    if code in ("unreachable", "out_of_plane"):
        assert reply["leg"] == "left_front" and reply["distance_m"] > 0


@pytest.mark.integration
def test_unreachable_arm_target_names_the_arm(ik: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """An arm target beyond reach answers 'unreachable' with the arm and the distance."""
    with pytest.raises(ServiceError) as caught:
        query_json(zenoh_client, IK_ARM, {"arm": "left", "tool": [2.0, 0.125, 0.0]})
    reply = caught.value.details["reply"]
    assert (reply["error"], reply["arm"]) == ("unreachable", "left") and reply["distance_m"] > 1.0


@pytest.mark.integration
def test_foot_targets_stream_into_leg_commands(ik: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """FootTargets on cmd/feet give a JointCommand on cmd/joints/legs; an unsolvable foot keeps its last angles."""
    commands: queue.Queue[JointCommand] = queue.Queue()
    subscriber = zenoh_client.declare_subscriber(
        f"mulebot/{ROBOT}/cmd/joints/legs",
        lambda s: commands.put(JointCommand.model_validate_json(s.payload.to_bytes())),
    )
    try:
        feet = {leg: foot_in_base_m(leg, 0.1, 0.8) for leg in LEGS}
        first = FootTargets(stamp_ns=1_000, feet_in_base_m=feet)
        zenoh_client.put(f"mulebot/{ROBOT}/cmd/feet", first.model_dump_json())
        command = commands.get(timeout=WAIT_S)
        assert (command.stamp_ns, command.group, command.source) == (1_000, "legs", "ik")
        for leg in LEGS:
            expected = leg_ik(leg, feet[leg]).joints()
            assert all(abs(command.position_rad[j] - a) <= EXACT for j, a in expected.items())
        errors_before = ik.counters["stream_error:unreachable"]
        second = FootTargets(stamp_ns=2_000, feet_in_base_m={**feet, "left_front": (0.1016, 0.1038, -2.0)})
        zenoh_client.put(f"mulebot/{ROBOT}/cmd/feet", second.model_dump_json())
        held = commands.get(timeout=WAIT_S)
        assert held.stamp_ns == 2_000
        assert held.position_rad["left_front_hip"] == command.position_rad["left_front_hip"]
        assert ik.counters["stream_error:unreachable"] == errors_before + 1
    finally:
        subscriber.undeclare()  # type: ignore[no-untyped-call]


@pytest.mark.integration
def test_ik_module_runs_as_a_process(
    ik: ServiceContext, router: str, tokens: TokenWatch, zenoh_client: zenoh.Session
) -> None:
    """python -m mulebot.services.ik becomes ready (liveliness) and answers a leg query."""
    with service_process("ik", router, tokens, robot="ikproc"):
        tokens.wait("mulebot/ikproc/alive/ik")
        request = json.dumps({"leg": "left_rear", "foot": [-0.1, 0.1038, -0.15]})
        no_merge = zenoh.ConsolidationMode.NONE
        replies = list(zenoh_client.get(IK_LEG, payload=request, consolidation=no_merge, timeout=WAIT_S))
    assert len(replies) == 2 and all(r.ok is not None for r in replies)  # the process and the in-process fixture


def test_foot_stream_core_never_invents_angles() -> None:
    """FootStream (pure): a leg with no good angles yet is left out; with none at all there is no command."""
    stream = FootStream()
    unreachable = FootTargets(stamp_ns=1, feet_in_base_m={"left_front": (0.1016, 0.1038, -2.0)})
    command, failures = stream.step(unreachable)
    assert command is None and [f.error["error"] for f in failures] == ["unreachable"]
    good = foot_in_base_m("right_front", 0.0, 0.5)
    mixed = FootTargets(stamp_ns=2, feet_in_base_m={"left_front": (0.1016, 0.1038, -2.0), "right_front": good})
    command, failures = stream.step(mixed)
    assert command is not None and set(command.position_rad) == {"right_front_hip", "right_front_knee"}
    assert [f.leg for f in failures] == ["left_front"]
