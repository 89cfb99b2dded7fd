"""Our analytic FK against pybullet's link positions from the same URDF: used by ``mulebot validate`` and tests.

pybullet's ``worldLinkFramePosition`` is rounded to float32, while ``linkWorldPosition`` (the link's centre
of mass) is computed in double. Foot and tool links carry their centre of mass at their frame origin, so
the COM position *is* the frame position, and the comparison is exact to double rounding.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

from mulebot.robot.names import ALL_JOINTS
from mulebot.robot.urdf import urdf_text
from mulebot.sim.pybullet_quiet import import_pybullet

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class PybulletKinematics:
    """A fixed-base copy of the robot in a DIRECT pybullet client, for kinematic comparisons only."""

    def __init__(self) -> None:
        self._pb: Any = import_pybullet()
        self._dir = tempfile.TemporaryDirectory(prefix="mulebot-fk-")
        path = Path(self._dir.name) / "mulebot.urdf"
        path.write_text(urdf_text())
        self._client = self._pb.connect(self._pb.DIRECT)
        self.body = self._pb.loadURDF(
            str(path), useFixedBase=True, physicsClientId=self._client, flags=self._pb.URDF_USE_INERTIA_FROM_FILE
        )
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        for i in range(self._pb.getNumJoints(self.body, physicsClientId=self._client)):
            info = self._pb.getJointInfo(self.body, i, physicsClientId=self._client)
            self.joint_index[info[1].decode()] = i
            self.link_index[info[12].decode()] = i

    def __enter__(self) -> PybulletKinematics:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """Disconnect and remove the temporary URDF."""
        self._pb.disconnect(physicsClientId=self._client)
        self._dir.cleanup()

    def set_joints(self, joints_rad: Mapping[str, float]) -> None:
        """Reset the given joints to the given angles (rad, or m for the grippers)."""
        for name, value in joints_rad.items():
            self._pb.resetJointState(self.body, self.joint_index[name], value, physicsClientId=self._client)

    def frame_pose(self, frame: str) -> tuple[Vec3, Quat]:
        """World (= base, the base is fixed at the origin) pose of a foot or tool frame."""
        state = self._pb.getLinkState(
            self.body, self.link_index[frame], computeForwardKinematics=True, physicsClientId=self._client
        )
        return tuple(state[0]), tuple(state[1])

    def link_masses(self) -> dict[str, float]:
        """Mass (kg) of every link as pybullet loaded them (with a fixed base, pybullet reports the base as 0)."""
        masses = {"base_link": self._pb.getDynamicsInfo(self.body, -1, physicsClientId=self._client)[0]}
        for name, index in self.link_index.items():
            masses[name] = self._pb.getDynamicsInfo(self.body, index, physicsClientId=self._client)[0]
        return masses

    def link_com(self, link: str) -> Vec3:
        """World position of a link's centre of mass (the base sits at the origin)."""
        if link == "base_link":
            return tuple(self._pb.getBasePositionAndOrientation(self.body, physicsClientId=self._client)[0])
        state = self._pb.getLinkState(
            self.body, self.link_index[link], computeForwardKinematics=True, physicsClientId=self._client
        )
        return tuple(state[0])

    def inverse_kinematics(self, frame: str, target_m: Vec3, damping: float = 1e-3) -> dict[str, float]:
        """pybullet's own damped-least-squares IK for one frame, as {joint name: angle}."""
        movable = [n for n in self.joint_index if n in ALL_JOINTS]
        solution = self._pb.calculateInverseKinematics(
            self.body,
            self.link_index[frame],
            target_m,
            jointDamping=[damping] * len(movable),
            physicsClientId=self._client,
        )
        order = sorted(movable, key=self.joint_index.__getitem__)
        return dict(zip(order, solution, strict=True))


def position_error_m(a: Vec3, b: Vec3) -> float:
    """Euclidean distance between two points."""
    return math.dist(a, b)


def quaternion_error(a: Quat, b: Quat) -> float:
    """Largest component difference between two unit quaternions, up to sign."""
    return min(max(abs(x - y) for x, y in zip(a, b, strict=True)), max(abs(x + y) for x, y in zip(a, b, strict=True)))
