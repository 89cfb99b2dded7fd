"""What each node's real setup declares on the bus, against schemas/topology.py, both ways (as ``dora validate``).

Each service of the catalog (the six ``mulebot up`` runs, the recorder and replay) is started in-process with
the ``Service`` its node's ``run`` runs, on a real router, with its default flags; the context records every
subscriber, publisher, queryable and liveliness token it declares (``ctx.declarations``), and
``check_declarations`` compares the record with the topology: every declaration is listed for that service in
that role, and everything the topology lists it for is declared. The recorder's ``mulebot/**`` subscriber
stands for every ``pub`` key; replay's publishers are the recording's keys, which it stands in for.
"""

from __future__ import annotations

import argparse
import importlib
import threading
from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import pytest
import zenoh

from mulebot.bus import Declaration, Service, ServiceContext, TopologyMismatchError, check_declarations, query_json
from mulebot.bus.declarations import topology_mismatches
from mulebot.robot.names import ARMS, ArmName
from mulebot.schemas.arms import ArmGoal, ToolTarget
from mulebot.schemas.catalog import SERVICE_BY_NAME, SERVICE_CATALOG
from mulebot.schemas.commands import VelocityCommand
from mulebot.schemas.health import ServiceName
from mulebot.schemas.registry import (
    ALIVE,
    CLOCK,
    CMD_ARM_GOAL,
    CMD_JOINTS,
    CMD_VELOCITY,
    MISSION_CANCEL,
    MISSION_DELIVER,
    MISSION_STAGE,
    SIM_CONTROL,
    STATE_FRAMES,
    STATE_JOINTS,
    all_specs,
    key_for,
)
from mulebot.schemas.sim import SimControlReply
from mulebot.schemas.state import FrameStates, JointState, SimClock
from mulebot.services.recorder.provenance import provenance
from mulebot.services.recorder.writer import RecordingWriter
from tests.zenoh_fixtures import TokenWatch

UP: tuple[ServiceName, ...] = ("sim", "ik", "fk", "gait", "arms", "viz", "mission")
"""The services ``mulebot up`` runs."""
WAIT_S = 30.0
ATTEMPTS = 200
"""Sim step requests the live run may take before every publisher has carried a sample."""


def _args(name: ServiceName, router: str, robot: str, *extra: str) -> argparse.Namespace:
    """The flags of ``name``'s node, parsed by its own configure(), connecting to ``router`` as ``robot``."""
    parser = argparse.ArgumentParser(exit_on_error=False)
    importlib.import_module(f"{SERVICE_BY_NAME[name].module}.node").configure(parser)
    return parser.parse_args(["--connect", router, "--robot", robot, *extra])


def _service(name: ServiceName, args: argparse.Namespace) -> Service:
    """The Service that ``run(args)`` of ``name``'s node runs."""
    node: Any = importlib.import_module(f"{SERVICE_BY_NAME[name].module}.node")
    if name == "recorder":  # its run() keeps the node, to finish the file in a finally of its own
        service: Service = node.service(args, node.RecorderNode(args))
    else:
        service = node.service(args)
    return service


def _recording(path: Path, robot: str) -> Path:
    """A finished recording of a joint state and a clock sample on ``robot``'s keys."""
    writer = RecordingWriter(path, provenance(["test"], robot), 0)
    joints = JointState(stamp_ns=0, position_rad={"left_front_hip": 0.1})
    writer.write(key_for(STATE_JOINTS, robot=robot), joints.model_dump_json().encode(), 0, 0)
    clock = SimClock(stamp_ns=1_000_000, step=1, real_time_factor=1.0)
    writer.write(key_for(CLOCK, robot=robot), clock.model_dump_json().encode(), 1_000_000, 1_000_000)
    writer.close()
    return path


def _extra_flags(name: ServiceName, robot: str, tmp_path: Path) -> tuple[str, ...]:
    """What a node needs beyond the defaults: the sim idle in lock-step, the recorder a file, replay a recording."""
    if name == "sim":
        return ("--sim-mode", "lockstep")
    if name == "recorder":
        return ("--out", str(tmp_path / "topology.mcap"))
    if name == "replay":
        return (str(_recording(tmp_path / "replayed.mcap", robot)),)
    return ()


def _declared_at_readiness(service: Service, tokens: TokenWatch) -> tuple[Declaration, ...]:
    """Start ``service``, wait for its liveliness token on the router, and return what it had declared."""
    with service.started() as ctx:
        tokens.wait(key_for(ALIVE, robot=ctx.robot, service=service.name))
        return ctx.declarations


def test_the_catalog_is_covered() -> None:
    """The nodes checked here are every catalogued service: the seven of ``mulebot up``, the recorder and replay."""
    assert {info.name for info in SERVICE_CATALOG if info.in_up} == set(UP)
    assert {info.name for info in SERVICE_CATALOG} == {*UP, "recorder", "replay"}


@pytest.mark.integration
@pytest.mark.parametrize(
    "name",
    [pytest.param(info.name, marks=[pytest.mark.sim] if info.name == "sim" else []) for info in SERVICE_CATALOG],
)
def test_node_declares_what_the_topology_lists(
    name: ServiceName, router: str, tokens: TokenWatch, tmp_path: Path
) -> None:
    """The node's real setup (and the frame's clock and liveliness) declares exactly what the topology lists it for."""
    robot = f"topo-{name}"
    service = _service(name, _args(name, router, robot, *_extra_flags(name, robot, tmp_path)))
    declared = _declared_at_readiness(service, tokens)
    assert Declaration("liveliness", key_for(ALIVE, robot=robot, service=name)) in declared
    check_declarations(name, robot, declared)


@pytest.mark.integration
def test_a_node_subscribing_an_unlisted_key_fails_the_check(router: str, tokens: TokenWatch) -> None:
    """The gait node with one more subscriber, on state/frames (listed for the recorder only): the check names the
    node, the key and the role."""
    robot = "topo-extra"
    gait = _service("gait", _args("gait", router, robot))

    def setup(ctx: ServiceContext) -> None:
        gait.setup(ctx)
        ctx.subscribe(STATE_FRAMES, FrameStates, lambda _frames: None)

    declared = _declared_at_readiness(Service(gait.name, gait.args, setup, gait.follow_clock), tokens)
    with pytest.raises(TopologyMismatchError) as caught:
        check_declarations("gait", robot, declared)
    problem = (
        "gait declares a subscriber on mulebot/topo-extra/state/frames, but mulebot/<robot>/state/frames does not "
        "list it in its subscribers"
    )
    assert str(caught.value) == f"gait and the topology disagree: {problem}"
    assert caught.value.details["service"] == "gait"
    assert caught.value.details["mismatches"] == [
        {
            "role": "subscriber",
            "key_expr": "mulebot/topo-extra/state/frames",
            "pattern": STATE_FRAMES,
            "problem": problem,
        }
    ]


# The comparison itself, on records written out (no bus).

R = "r1"


def _alive(service: ServiceName) -> list[Declaration]:
    key = key_for(ALIVE, robot=R, service=service)
    return [Declaration("queryable", key), Declaration("liveliness", key)]


FK_RECORD = [
    Declaration("queryable", "mulebot/fk"),
    Declaration("publisher", "mulebot/r1/state/frames"),
    Declaration("subscriber", "mulebot/r1/state/snapshot"),
    *_alive("fk"),
]


def test_a_complete_record_passes() -> None:
    """fk's record (its queryable, its frames, its snapshots and its liveliness) matches the topology."""
    assert topology_mismatches("fk", R, FK_RECORD) == []


def test_a_missing_declaration_fails_naming_the_service_and_key() -> None:
    """A listed publisher that is not declared is a mismatch in the other direction."""
    record = [d for d in FK_RECORD if d.role != "publisher"]
    with pytest.raises(TopologyMismatchError) as caught:
        check_declarations("fk", R, record)
    assert caught.value.code == "topology_mismatch"
    assert [m["key_expr"] for m in caught.value.details["mismatches"]] == ["mulebot/r1/state/frames"]
    assert "lists fk in its publishers, but it declares no publisher on mulebot/r1/state/frames" in str(caught.value)


def test_a_key_of_another_robot_or_name_is_not_the_services() -> None:
    """fk subscribing another robot's snapshots, or a token under another service's name, matches nothing of fk's."""
    other_robot = [*FK_RECORD, Declaration("subscriber", "mulebot/r2/state/snapshot")]
    assert [m.key_expr for m in topology_mismatches("fk", R, other_robot)] == ["mulebot/r2/state/snapshot"]
    assert topology_mismatches("fk", R, other_robot)[0].pattern is None
    other_name = [*FK_RECORD, Declaration("liveliness", key_for(ALIVE, robot=R, service="sim"))]
    assert [m.key_expr for m in topology_mismatches("fk", R, other_name)] == ["mulebot/r1/alive/sim"]


def test_a_wildcard_subscriber_stands_for_every_key_it_covers() -> None:
    """The recorder's mulebot/** covers every pub key (it is listed on each); a narrower one misses the others,
    and fk subscribing mulebot/** is a mismatch on every key it is not listed for."""
    recorder = [
        Declaration("subscriber", "mulebot/**"),
        Declaration("queryable", "mulebot/r1/recorder/control"),
        *_alive("recorder"),
    ]
    assert topology_mismatches("recorder", R, recorder) == []
    narrow = [Declaration("subscriber", "mulebot/r1/state/**"), *recorder[1:]]
    missed = {m.pattern for m in topology_mismatches("recorder", R, narrow)}
    pubs = {s.pattern for s in all_specs() if s.kind == "pub"}
    assert missed == {p for p in pubs if "/state/" not in p}
    greedy = {m.pattern for m in topology_mismatches("fk", R, [*FK_RECORD, Declaration("subscriber", "mulebot/**")])}
    assert greedy == pubs - {s.pattern for s in all_specs() if "fk" in s.subscribers}


def test_a_replayer_publishes_registered_keys_of_any_robot() -> None:
    """Replay may put any pub key of any robot (remapped), but not a key outside the topology; no other
    service may put a key it is not listed for."""
    replay = [*_alive("replay"), Declaration("publisher", "mulebot/r9/state/joints")]
    assert topology_mismatches("replay", R, [*replay, Declaration("publisher", "mulebot/r9/viz/tf")]) == []
    unknown = topology_mismatches("replay", R, [*replay, Declaration("publisher", "mulebot/r1/made/up")])
    assert [(m.key_expr, m.pattern) for m in unknown] == [("mulebot/r1/made/up", None)]
    assert unknown[0].problem.endswith("a publisher on mulebot/r1/made/up, which matches no key of the topology")
    fk_putting_state = topology_mismatches("fk", R, [*FK_RECORD, Declaration("publisher", "mulebot/r1/state/joints")])
    assert [m.pattern for m in fk_putting_state] == [STATE_JOINTS]


# The record at readiness is the whole record: driven until every publisher has carried a sample, the nodes of
# ``mulebot up`` declare nothing more.


class Seen:
    """The keys on which a sample arrived, under one robot."""

    def __init__(self, session: zenoh.Session, robot: str) -> None:
        self.keys: set[str] = set()
        self._lock = threading.Lock()
        self._subscriber = session.declare_subscriber(f"mulebot/{robot}/**", self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        with self._lock:
            self.keys.add(str(sample.key_expr))

    def snapshot(self) -> set[str]:
        with self._lock:
            return set(self.keys)

    def close(self) -> None:
        self._subscriber.undeclare()  # type: ignore[no-untyped-call]


@pytest.fixture
def up_stack(router: str, tokens: TokenWatch, tmp_path: Path) -> Iterator[dict[str, ServiceContext]]:
    """The six services of ``mulebot up`` in-process on one robot, each ready (its token is up)."""
    robot = "topo-live"
    with ExitStack() as stack:
        contexts: dict[str, ServiceContext] = {}
        for name in UP:
            service = _service(name, _args(name, router, robot, *_extra_flags(name, robot, tmp_path)))
            contexts[name] = stack.enter_context(service.started())
            tokens.wait(key_for(ALIVE, robot=robot, service=name))
        yield contexts


@pytest.mark.integration
@pytest.mark.sim
def test_the_stack_declares_nothing_after_readiness(
    up_stack: dict[str, ServiceContext], zenoh_client: zenoh.Session
) -> None:
    """The sim stepped in lock-step with a parcel, a walk command, an arm goal and a cancelled delivery, until every
    declared publisher of the seven nodes has carried a sample; each node's record is then what it was at
    readiness."""
    robot = up_stack["sim"].robot
    at_ready = {name: ctx.declarations for name, ctx in up_stack.items()}
    published = {d.key_expr for record in at_ready.values() for d in record if d.role == "publisher"}
    seen = Seen(zenoh_client, robot)
    control_key = key_for(SIM_CONTROL, robot=robot)
    try:
        spawn = {"op": "spawn_parcel", "parcel_size_m": [0.1, 0.2, 0.12], "parcel_mass_kg": 0.5}
        query_json(zenoh_client, control_key, {**spawn, "parcel_position_m": [0.5, 0.0, 0.1]}, WAIT_S)
        mission = _CancelledMission(zenoh_client, robot)
        walk = VelocityCommand(stamp_ns=0, vx_m_s=0.1, yaw_rate_rad_s=0.0).model_dump_json()
        for attempt in range(ATTEMPTS):
            if published <= seen.snapshot():
                break
            mission.advance(attempt, seen.snapshot())
            zenoh_client.put(key_for(CMD_VELOCITY, robot=robot), walk)
            if attempt == 0:  # one goal: later ones would preempt the mission's
                zenoh_client.put(key_for(CMD_ARM_GOAL, robot=robot), _arm_goal("g0"))
            reply = query_json(zenoh_client, control_key, {"op": "step", "steps": 20}, WAIT_S)
            assert isinstance(reply, SimControlReply) and reply.ok
        assert published <= seen.snapshot(), sorted(published - seen.snapshot())
    finally:
        seen.close()
    assert {name: ctx.declarations for name, ctx in up_stack.items()} == at_ready


class _CancelledMission:
    """A delivery in place, asked for once the test's arm goal has moved the grippers (so the mission's own arm
    goals, which preempt it, cannot come before the arms service has ticked it) and the sim has stepped (the
    mission needs a state/base), and cancelled once its first stage started: the mission stands, reports its
    stages and its end."""

    def __init__(self, client: zenoh.Session, robot: str) -> None:
        self.client, self.robot = client, robot
        self.requested = False
        self.cancelled = False

    def advance(self, attempt: int, seen: set[str]) -> None:
        if attempt >= 1 and not self.requested and key_for(CMD_JOINTS["grippers"], robot=self.robot) in seen:
            self.requested = True
            request = {"reset": False, "gait": None}
            reply = query_json(self.client, key_for(MISSION_DELIVER, robot=self.robot), request, WAIT_S)
            assert reply.accepted, reply  # type: ignore[attr-defined]
        if not self.cancelled and key_for(MISSION_STAGE, robot=self.robot) in seen:
            query_json(self.client, key_for(MISSION_CANCEL, robot=self.robot), {}, WAIT_S)
            self.cancelled = True


def _arm_goal(goal_id: str) -> str:
    """Both tools a little forward and down, grippers half closed."""
    tools: dict[ArmName, ToolTarget] = {
        arm: ToolTarget(tool_in_base_m=(0.25, 0.125 if arm == "left" else -0.125, -0.05)) for arm in ARMS
    }
    goal = ArmGoal(stamp_ns=0, goal_id=goal_id, tools=tools, gripper_m={"left": 0.02, "right": 0.02})
    return goal.model_dump_json()
