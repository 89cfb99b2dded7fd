"""The FK service's pure core: joint positions to foot and tool poses in the base frame, and the rate at which
joint states become frame states."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from mulebot.errors import ConfigError
from mulebot.robot.kinematics import frames_in_base
from mulebot.schemas.base import Pose
from mulebot.schemas.kinematics import FkReply, FkRequest
from mulebot.schemas.state import FrameStates, JointState

NS_PER_S = 1_000_000_000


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


@dataclass
class FrameRate:
    """Which joint states become frame states: at ``rate_hz`` of message time, the first joint state of each
    ``1 / rate_hz`` slot of stamps (slots counted from stamp 0); every one when ``rate_hz`` is 0.

    Slots, not "a period since the last one", so that the choice depends on the stamps alone: FK fed the
    recorded joint states again picks the same ones as the live FK did, wherever either started.
    """

    rate_hz: float
    _slot_ns: int = field(default=0, repr=False)
    _slot: int | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not (self.rate_hz == 0 or 0 < self.rate_hz <= NS_PER_S):
            raise ConfigError(
                f"the frame rate must be 0 (every joint state) or positive, got {self.rate_hz} Hz", rate_hz=self.rate_hz
            )
        self._slot_ns = round(NS_PER_S / self.rate_hz) if self.rate_hz else 0

    def would(self, stamp_ns: int) -> bool:
        """Whether :meth:`due` would be true for ``stamp_ns`` (remembers nothing)."""
        return not self._slot_ns or stamp_ns // self._slot_ns != self._slot

    def due(self, stamp_ns: int) -> bool:
        """True when the joint state stamped ``stamp_ns`` is the first seen of its slot (then remembered)."""
        if not self.would(stamp_ns):
            return False
        if self._slot_ns:
            self._slot = stamp_ns // self._slot_ns
        return True
