"""Every message mulebot exchanges, as strict pydantic models, and the key-expression registry.

Models are importable from here; the registry is :mod:`mulebot.schemas.registry` (key patterns, ``key_for``,
``spec_for_key``), the JSON-schema export :mod:`mulebot.schemas.export`, Foxglove's messages
:mod:`mulebot.schemas.foxglove`. Conventions are in :mod:`mulebot.schemas.base`: SI units, radians, integer nanoseconds,
REP-103 frames, frame and unit in every field name.
"""

from mulebot.schemas.base import FramePoses, JointPositions, Pose, Quat, RobotId, StampNs, StrictModel, Vec3
from mulebot.schemas.commands import (
    BodyPoseCommand,
    FootTargets,
    GaitCommand,
    GaitName,
    JointCommand,
    LegBranch,
    VelocityCommand,
)
from mulebot.schemas.error_reply import ErrorReply, parse_request
from mulebot.schemas.foxglove import FrameTransforms, SceneUpdate
from mulebot.schemas.health import SERVICES, ServiceHealth, ServiceName
from mulebot.schemas.kinematics import (
    ArmBranch,
    BatchFailure,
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
from mulebot.schemas.mission import MissionStage
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.schemas.sim import SimControlReply, SimControlRequest, SimMode
from mulebot.schemas.state import BaseState, FootContact, FootContacts, FrameStates, JointState, SimClock

__all__ = [
    "SERVICES",
    "ArmBranch",
    "BaseState",
    "BatchFailure",
    "BodyPoseCommand",
    "ErrorReply",
    "FkReply",
    "FkRequest",
    "FootContact",
    "FootContacts",
    "FootTargets",
    "FramePoses",
    "FrameStates",
    "FrameTransforms",
    "GaitCommand",
    "GaitName",
    "IkArmBatchReply",
    "IkArmBatchRequest",
    "IkArmReply",
    "IkArmRequest",
    "IkLegBatchReply",
    "IkLegBatchRequest",
    "IkLegReply",
    "IkLegRequest",
    "JointCommand",
    "JointPositions",
    "JointState",
    "LegBranch",
    "MissionStage",
    "Pose",
    "Quat",
    "RecorderControlRequest",
    "RecorderStatus",
    "RobotId",
    "SceneUpdate",
    "ServiceHealth",
    "ServiceName",
    "SimClock",
    "SimControlReply",
    "SimControlRequest",
    "SimMode",
    "StampNs",
    "StrictModel",
    "Vec3",
    "VelocityCommand",
    "parse_request",
]
