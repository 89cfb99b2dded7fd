"""The arm-control node on a real Zenoh router: a goal becomes streamed joint commands and a done status;
an unreachable goal fails at once with its code; a slipping clamp fails with grasp_slipped."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest
import zenoh
from pydantic import BaseModel

from mulebot.bus import ServiceContext, started_service
from mulebot.robot.kinematics import BranchChoice, arm_ik
from mulebot.robot.names import ARM_JOINTS, GRIPPER_JOINTS
from mulebot.schemas.arms import ArmGoal, ArmStatus, ToolTarget
from mulebot.schemas.commands import JointCommand
from mulebot.schemas.registry import CMD_ARM_GOAL, STATE_ARM_STATUS, key_for
from mulebot.schemas.state import JointState
from mulebot.services.arms.node import NAME, setup_with
from tests.zenoh_fixtures import TokenWatch, service_args, service_process

pytestmark = pytest.mark.integration
ROBOT = "armtest"
WAIT_S = 20.0


class Inbox:
    """Collects validated samples of one key and lets a test wait for one that matches."""

    def __init__(self, session: zenoh.Session, key: str, model: type[BaseModel]) -> None:
        self.items: list[BaseModel] = []
        self.changed = threading.Condition()
        self.model = model
        self.subscriber = session.declare_subscriber(key, self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        item = self.model.model_validate_json(sample.payload.to_bytes())
        with self.changed:
            self.items.append(item)
            self.changed.notify_all()

    def wait_for(self, predicate, timeout_s: float = WAIT_S):  # type: ignore[no-untyped-def]
        with self.changed:
            assert self.changed.wait_for(lambda: any(predicate(i) for i in self.items), timeout_s), self.items[-3:]
            return next(i for i in self.items if predicate(i))


@pytest.fixture(scope="module")
def arms(router: str, tokens: TokenWatch) -> Iterator[ServiceContext]:
    args = service_args(router, "--robot", ROBOT)
    with started_service(NAME, args, setup_with(200.0, 10), follow_clock=False) as ctx:
        tokens.wait(f"mulebot/{ROBOT}/alive/{NAME}")
        yield ctx


def publish_joints(session: zenoh.Session, positions: dict[str, float]) -> None:
    state = JointState(stamp_ns=0, position_rad=positions)
    session.put(f"mulebot/{ROBOT}/state/joints", state.model_dump_json())


def goal(goal_id: str, x: float, z: float, **extra: object) -> str:
    tools = {arm: ToolTarget(tool_in_base_m=(x, 0.125 if arm == "left" else -0.125, z)) for arm in ("left", "right")}
    return ArmGoal(stamp_ns=0, goal_id=goal_id, tools=tools, speed_fraction=1.0, **extra).model_dump_json()  # type: ignore[arg-type]


def first_planned_status(
    session: zenoh.Session, statuses: Inbox, name: str, x: float, z: float, **extra: object
) -> ArmStatus:
    """Send the goal until the node has joint states to plan from (a goal before them fails as 'no measured angle')."""
    for attempt in range(50):
        goal_id = f"{name}{attempt}"
        session.put(key_for(CMD_ARM_GOAL, robot=ROBOT), goal(goal_id, x, z, **extra))
        status: ArmStatus = statuses.wait_for(lambda s, g=goal_id: s.goal_id == g)
        if "no measured angle" not in status.message:
            return status
    raise AssertionError("the node never received the joint states")


def test_goal_streams_joint_commands_to_the_ik_answer(arms: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """The last arm command equals the IK of the tool targets, and the status ends done at progress 1."""
    commands = Inbox(zenoh_client, f"mulebot/{ROBOT}/cmd/joints/arms", JointCommand)
    statuses = Inbox(zenoh_client, key_for(STATE_ARM_STATUS, robot=ROBOT), ArmStatus)
    publish_joints(zenoh_client, dict.fromkeys(ARM_JOINTS, 0.3))
    start = {n: 0.3 for n in ARM_JOINTS}
    expected = arm_ik(
        "left", (0.25, 0.125, -0.05), choice=BranchChoice(current_rad={n: start[n] for n in ARM_JOINTS[:3]})
    ).joints()
    first = first_planned_status(zenoh_client, statuses, "reach", 0.25, -0.05)
    assert first.state == "moving" and first.duration_s > 0.0
    done = statuses.wait_for(lambda s: s.goal_id == first.goal_id and s.state != "moving")
    assert done.state == "done" and done.progress == 1.0
    final = commands.wait_for(lambda c: all(abs(c.position_rad[n] - v) < 1e-9 for n, v in expected.items()))
    assert final.group == "arms" and final.source == "arms"
    assert {n: final.position_rad[n] for n in expected} == pytest.approx(expected)
    commands.subscriber.undeclare()  # type: ignore[no-untyped-call]
    statuses.subscriber.undeclare()  # type: ignore[no-untyped-call]


def test_unreachable_goal_fails_with_its_code(arms: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """A tool target 0.6 m out is refused at once: failed, error 'unreachable', a message that says how far."""
    statuses = Inbox(zenoh_client, key_for(STATE_ARM_STATUS, robot=ROBOT), ArmStatus)
    publish_joints(zenoh_client, dict.fromkeys(ARM_JOINTS, 0.3))
    status = first_planned_status(zenoh_client, statuses, "far", 0.7, 0.0)
    assert status.state == "failed" and status.error == "unreachable"
    assert "outside the reach" in status.message
    statuses.subscriber.undeclare()  # type: ignore[no-untyped-call]


def test_slipping_clamp_fails_with_grasp_slipped(arms: ServiceContext, zenoh_client: zenoh.Session) -> None:
    """With a 0.20 m clamp declared and both pads measured fully closed, the moving goal fails as grasp_slipped."""
    statuses = Inbox(zenoh_client, key_for(STATE_ARM_STATUS, robot=ROBOT), ArmStatus)
    publish_joints(zenoh_client, {**dict.fromkeys(ARM_JOINTS, 0.3), **dict.fromkeys(GRIPPER_JOINTS, 0.04)})
    first = first_planned_status(zenoh_client, statuses, "slip", 0.2, 0.0, clamp_width_m=0.2, payload_kg=0.5)
    assert first.state == "moving", first
    failed = statuses.wait_for(lambda s: s.goal_id == first.goal_id and s.state != "moving")
    assert failed.state == "failed" and failed.error == "grasp_slipped" and failed.progress < 1.0
    statuses.subscriber.undeclare()  # type: ignore[no-untyped-call]


def test_documented_command_starts_the_node(router: str, tokens: TokenWatch) -> None:
    """``python -m mulebot.services.arms`` comes up with its liveliness token and stops cleanly on SIGTERM."""
    with service_process(NAME, router, tokens, robot="armcli") as process:
        assert process.poll() is None
    tokens.wait_gone("mulebot/armcli/alive/arms")
