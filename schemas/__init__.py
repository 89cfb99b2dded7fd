"""Every message mulebot exchanges, as strict pydantic models, and the key-expression registry.

Models are importable from here; the registry is :mod:`schemas.registry` (key patterns, ``key_for``,
``spec_for_key``), the JSON-schema export :mod:`schemas.export`, Foxglove's messages
:mod:`schemas.foxglove`. Conventions are in :mod:`schemas.base`: SI units, radians, integer nanoseconds,
REP-103 frames, frame and unit in every field name.
"""

from schemas.base import FramePoses, JointPositions, Pose, Quat, RobotId, StampNs, StrictModel, Vec3
from schemas.commands import (
    BodyPoseCommand,
    FootTargets,
    GaitCommand,
    GaitName,
    JointCommand,
    LegBranch,
    VelocityCommand,
)
from schemas.error_reply import ErrorReply, parse_request
from schemas.foxglove import FrameTransforms, SceneUpdate
from schemas.health import SERVICES, ServiceHealth, ServiceName
from schemas.kinematics import (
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
from schemas.mission import MissionStage
from schemas.recorder import RecorderControlRequest, RecorderStatus
from schemas.sim import SimControlReply, SimControlRequest, SimMode
from schemas.state import BaseState, FootContact, FootContacts, FrameStates, JointState, SimClock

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
