"""The one topology of mulebot: each key-expression pattern with its messages, publishers and subscribers.

This module is data; lookups and the generated table are in :mod:`mulebot.schemas.registry`. What the nodes
really declare is checked against it, both ways (:mod:`mulebot.bus.declarations`, tests/test_topology_nodes.py):
a service listed on a key declares it in that role, and a service declares nothing it is not listed for.
The recorder subscribes ``mulebot/**``, so it is listed as a subscriber of every ``pub`` key. The clock's
subscribers are the services that follow it (``Service.follow_clock``), and the recorder.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Final, Literal

from mulebot.errors import ConfigError
from mulebot.robot.names import JointGroup
from mulebot.schemas.arms import ArmGoal, ArmStatus
from mulebot.schemas.base import StrictModel
from mulebot.schemas.commands import BodyPoseCommand, FootTargets, GaitCommand, JointCommand, VelocityCommand
from mulebot.schemas.error_reply import ErrorReply
from mulebot.schemas.foxglove import FrameTransforms, SceneUpdate
from mulebot.schemas.health import SERVICES, ServiceHealth, ServiceName
from mulebot.schemas.kinematics import (
    FkReply,
    FkRequest,
    IkArmBatchReply,
    IkArmBatchRequest,
    IkArmReply,
    IkArmRequest,
    IkLegBatchReply,
    IkLegBatchRequest,
    IkLegReply,
    IkLegRequest,
)
from mulebot.schemas.mission import (
    DeliverReply,
    DeliverRequest,
    MissionCancel,
    MissionResult,
    MissionStage,
    MissionStatus,
    MissionStatusRequest,
)
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.schemas.sim import SimControlReply, SimControlRequest
from mulebot.schemas.state import (
    BaseState,
    FootContacts,
    FrameStates,
    JointState,
    ObjectStates,
    SimClock,
    StateSnapshot,
)

Kind = Literal["pub", "query", "liveliness"]
PLACEHOLDERS: Final[tuple[str, ...]] = ("<robot>", "<service>")
_PLACEHOLDER = re.compile(r"<[^>]*>")


@dataclass(frozen=True)
class KeySpec:
    """One key-expression pattern: what travels on it, who publishes (or serves) and who listens (or asks)."""

    pattern: str
    model: type[StrictModel]
    kind: Kind
    publishers: tuple[ServiceName, ...]
    subscribers: tuple[ServiceName, ...]
    description: str
    reply_model: type[StrictModel] | None = None
    error_model: type[StrictModel] | None = field(init=False)

    def __post_init__(self) -> None:
        unknown = [p for p in _PLACEHOLDER.findall(self.pattern) if p not in PLACEHOLDERS]
        bad = [s for s in self.publishers + self.subscribers if s not in SERVICES]
        if unknown or bad or not self.pattern.startswith("mulebot/"):
            raise ConfigError(f"bad key spec {self.pattern!r}", placeholders=unknown, services=bad)
        if (self.kind == "query") != (self.reply_model is not None):
            raise ConfigError(f"{self.pattern!r}: a query, and only a query, has a reply_model")
        object.__setattr__(self, "error_model", ErrorReply if self.kind == "query" else None)

    @property
    def schema_name(self) -> str:
        """The recorded schema name of ``model``: ``mulebot.<Model>`` or ``foxglove.<Message>``."""
        return self.model.schema_name()


STATE_JOINTS: Final = "mulebot/<robot>/state/joints"
STATE_BASE: Final = "mulebot/<robot>/state/base"
STATE_CONTACTS: Final = "mulebot/<robot>/state/contacts"
STATE_FRAMES: Final = "mulebot/<robot>/state/frames"
STATE_OBJECTS: Final = "mulebot/<robot>/state/objects"
STATE_SNAPSHOT: Final = "mulebot/<robot>/state/snapshot"
CLOCK: Final = "mulebot/<robot>/clock"
CMD_JOINTS: Final[dict[JointGroup, str]] = {
    "legs": "mulebot/<robot>/cmd/joints/legs",
    "arms": "mulebot/<robot>/cmd/joints/arms",
    "grippers": "mulebot/<robot>/cmd/joints/grippers",
}
CMD_FEET: Final = "mulebot/<robot>/cmd/feet"
CMD_ARM_GOAL: Final = "mulebot/<robot>/cmd/arms/goal"
STATE_ARM_STATUS: Final = "mulebot/<robot>/state/arms/status"
CMD_VELOCITY: Final = "mulebot/<robot>/cmd/velocity"
CMD_BODY: Final = "mulebot/<robot>/cmd/body"
CMD_GAIT: Final = "mulebot/<robot>/cmd/gait"
MISSION_STAGE: Final = "mulebot/<robot>/mission/stage"
MISSION_RESULT: Final = "mulebot/<robot>/mission/result"
MISSION_DELIVER: Final = "mulebot/<robot>/mission/deliver"
MISSION_CANCEL: Final = "mulebot/<robot>/mission/cancel"
MISSION_STATUS: Final = "mulebot/<robot>/mission/status"
SIM_CONTROL: Final = "mulebot/<robot>/sim/control"
RECORDER_CONTROL: Final = "mulebot/<robot>/recorder/control"
IK_LEG: Final = "mulebot/ik/leg"
IK_LEG_BATCH: Final = "mulebot/ik/leg/batch"
IK_ARM: Final = "mulebot/ik/arm"
IK_ARM_BATCH: Final = "mulebot/ik/arm/batch"
FK: Final = "mulebot/fk"
VIZ_TF: Final = "mulebot/<robot>/viz/tf"
VIZ_SCENE: Final = "mulebot/<robot>/viz/scene"
ALIVE: Final = "mulebot/<robot>/alive/<service>"

REPLAYERS: Final[tuple[ServiceName, ...]] = ("replay",)
"""Services that put recorded samples back on the keys they were recorded on. They stand in for each ``pub`` key's
publishers and no key lists them as one: which keys they put is the recording's, and the secured deploy lets them
put nothing (a replay onto a live robot bus would forge its state and commands)."""

_DEPLOYED: tuple[ServiceName, ...] = tuple(s for s in SERVICES if s != "client")
_OPERATORS: tuple[ServiceName, ...] = ("client", "mission")

# fmt: off
SPECS: Final[tuple[KeySpec, ...]] = (
    KeySpec(STATE_JOINTS, JointState, "pub", ("sim",), ("arms", "mission", "recorder"),
            "Measured joint positions, velocities and efforts."),
    KeySpec(STATE_BASE, BaseState, "pub", ("sim",), ("gait", "mission", "recorder"),
            "Base pose and velocity in the world frame, IMU-like rates and specific force."),
    KeySpec(STATE_CONTACTS, FootContacts, "pub", ("sim",), ("gait", "recorder"),
            "Contact flag and normal force of each foot."),
    KeySpec(STATE_OBJECTS, ObjectStates, "pub", ("sim",), ("mission", "recorder"),
            "Free objects the sim tracks (parcels): size and pose in the world."),
    KeySpec(STATE_SNAPSHOT, StateSnapshot, "pub", ("sim",), ("fk", "viz", "recorder"),
            "Base, joints, contacts and objects at one stamp, at the observers' rate (the sim's --snapshot-hz), "
            "while subscribed."),
    KeySpec(STATE_FRAMES, FrameStates, "pub", ("fk",), ("recorder",),
            "Foot and tool frames in the base frame, from FK of the measured joints."),
    KeySpec(CLOCK, SimClock, "pub", ("sim",), ("arms", "recorder"),
            "Sim time; the services that follow it take their time from here, never from the wall clock "
            "(ik, fk, gait and viz stamp with their inputs' stamps)."),
    KeySpec(CMD_JOINTS["legs"], JointCommand, "pub", ("ik",), ("sim", "recorder"),
            "Leg joint targets (group 'legs')."),
    KeySpec(CMD_JOINTS["arms"], JointCommand, "pub", ("arms",), ("sim", "recorder"),
            "Arm joint targets (group 'arms')."),
    KeySpec(CMD_JOINTS["grippers"], JointCommand, "pub", ("arms",), ("sim", "recorder"),
            "Gripper finger targets (group 'grippers')."),
    KeySpec(CMD_FEET, FootTargets, "pub", ("gait",), ("ik", "recorder"),
            "Foot-centre targets in the base frame, for IK."),
    KeySpec(CMD_ARM_GOAL, ArmGoal, "pub", _OPERATORS, ("arms", "recorder"),
            "Cartesian tool goals for one or both arms (and gripper targets), planned by the arms service."),
    KeySpec(STATE_ARM_STATUS, ArmStatus, "pub", ("arms",), ("mission", "client", "recorder"),
            "Progress, completion or failure of the current arm goal."),
    KeySpec(CMD_VELOCITY, VelocityCommand, "pub", _OPERATORS, ("gait", "recorder"),
            "Desired forward speed and yaw rate."),
    KeySpec(CMD_BODY, BodyPoseCommand, "pub", _OPERATORS, ("gait", "recorder"),
            "Desired base height and pitch."),
    KeySpec(CMD_GAIT, GaitCommand, "pub", _OPERATORS, ("gait", "recorder"),
            "Which gait to run."),
    KeySpec(MISSION_STAGE, MissionStage, "pub", ("mission",), ("client", "recorder"),
            "Delivery mission stage transitions: a stage starts, or ends ok, failed or skipped."),
    KeySpec(MISSION_RESULT, MissionResult, "pub", ("mission",), ("client", "recorder"),
            "How a delivery ended: done, failed or cancelled, with every stage's measurements."),
    KeySpec(MISSION_DELIVER, DeliverRequest, "query", ("mission",), ("client",),
            "Start a delivery: accepted with a mission id, or busy, invalid_request or unreachable.", DeliverReply),
    KeySpec(MISSION_CANCEL, MissionCancel, "query", ("mission",), ("client",),
            "Cancel the running delivery: the robot stands, the arms set the parcel down or hold it.", MissionStatus),
    KeySpec(MISSION_STATUS, MissionStatusRequest, "query", ("mission",), ("client",),
            "Where the mission service is: idle, running (and its stage), or how the last delivery ended.",
            MissionStatus),
    KeySpec(SIM_CONTROL, SimControlRequest, "query", ("sim",), _OPERATORS,
            "Status, reset, pause, resume, step and mode of the simulator; spawn a parcel, add a doorstep.",
            SimControlReply),
    KeySpec(RECORDER_CONTROL, RecorderControlRequest, "query", ("recorder",), _OPERATORS,
            "Start, stop, split or inspect the MCAP recording.", RecorderStatus),
    KeySpec(IK_LEG, IkLegRequest, "query", ("ik",), _OPERATORS,
            "IK of one leg: hip and knee for a foot centre.", IkLegReply),
    KeySpec(IK_LEG_BATCH, IkLegBatchRequest, "query", ("ik",), _OPERATORS,
            "IK of one leg for up to 1,000,000 foot centres.", IkLegBatchReply),
    KeySpec(IK_ARM, IkArmRequest, "query", ("ik",), _OPERATORS,
            "IK of one arm: shoulder, elbow and wrist for a tool position and pitch.", IkArmReply),
    KeySpec(IK_ARM_BATCH, IkArmBatchRequest, "query", ("ik",), _OPERATORS,
            "IK of one arm for up to 1,000,000 tool positions.", IkArmBatchReply),
    KeySpec(FK, FkRequest, "query", ("fk",), _OPERATORS,
            "FK: foot and tool frames in the base frame for given joints.", FkReply),
    KeySpec(VIZ_TF, FrameTransforms, "pub", ("viz",), ("recorder",),
            "Transforms world -> base -> feet and tools, for Foxglove."),
    KeySpec(VIZ_SCENE, SceneUpdate, "pub", ("viz",), ("recorder",),
            "Terrain boxes, parcels and the support polygon, for Foxglove."),
    KeySpec(ALIVE, ServiceHealth, "liveliness", _DEPLOYED, _OPERATORS,
            "Liveliness token of each running service (readiness); a get answers ServiceHealth."),
)
# fmt: on
"""Every key-expression pattern, in the order of the generated table."""
