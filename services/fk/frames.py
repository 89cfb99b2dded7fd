"""The FK service's pure core: joint positions to foot and tool poses in the base frame."""

from __future__ import annotations

from collections.abc import Mapping

from mulebot.robot.kinematics import frames_in_base
from mulebot.schemas.base import Pose
from mulebot.schemas.kinematics import FkReply, FkRequest
from mulebot.schemas.state import FrameStates, JointState


def poses_in_base(joints_rad: Mapping[str, float]) -> dict[str, Pose]:
    """The pose of every foot and tool frame whose limb ``joints_rad`` gives in full."""
    return {
        frame: Pose(position_m=position_m, orientation_xyzw=orientation_xyzw)
        for frame, (position_m, orientation_xyzw) in frames_in_base(joints_rad).items()
    }


def solve_fk(request: FkRequest) -> FkReply:
    """The reply of a ``mulebot/fk`` query (an empty ``frames`` if no limb is given whole)."""
    return FkReply(frames=poses_in_base(request.joints))


def frame_states(state: JointState) -> FrameStates | None:
    """The frames of a measured joint state, with its stamp; None when it gives no limb whole."""
    poses = poses_in_base(state.position_rad)
    return FrameStates(stamp_ns=state.stamp_ns, frames=poses) if poses else None
