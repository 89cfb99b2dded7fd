"""The robot as a pybullet body: the generated URDF loaded with its own inertias, joints mapped by name."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Final

from mulebot.errors import ConfigError
from mulebot.robot.names import ALL_JOINTS, LEGS, LegName, foot_frame
from mulebot.robot.rotations import Quat, Vec3
from mulebot.robot.spec import RobotSpec
from mulebot.robot.urdf import urdf_text

FOOT_LATERAL_FRICTION: Final = 1.0
"""Lateral friction coefficient of the foot spheres (the other links keep pybullet's 0.5). The feet also
get Bullet's friction anchors (positional friction correction): without them a standing robot that is
yawed off the world axes creeps and its accelerometer jitters (docs/decisions/foot-friction-anchors.md)."""


@dataclass(frozen=True)
class RobotBody:
    """A loaded robot: its body id; per actuated joint (URDF name, ``ALL_JOINTS`` order) its index, its
    (lower, upper) limits and its effort limit (the spec's, through the URDF); its foot links."""

    body_id: int
    joint_index: dict[str, int]
    limits: dict[str, tuple[float, float]]
    max_force: dict[str, float]
    foot_links: dict[int, LegName]


def load_robot(p: ModuleType, client: int, spec: RobotSpec, position_m: Vec3, orientation_xyzw: Quat) -> RobotBody:
    """Load ``urdf_text(spec)`` with ``URDF_USE_INERTIA_FROM_FILE`` (self-collision off) at the given base pose."""
    with tempfile.TemporaryDirectory(prefix="mulebot-sim-") as folder:
        path = Path(folder) / "mulebot.urdf"
        path.write_text(urdf_text(spec))
        body = p.loadURDF(
            str(path),
            basePosition=position_m,
            baseOrientation=orientation_xyzw,
            flags=p.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
    joints: dict[str, tuple[int, float, float, float]] = {}
    links: dict[str, int] = {}
    for index in range(p.getNumJoints(body, physicsClientId=client)):
        info = p.getJointInfo(body, index, physicsClientId=client)
        joints[info[1].decode()] = (index, float(info[8]), float(info[9]), float(info[10]))
        links[info[12].decode()] = index
    missing = [name for name in ALL_JOINTS if name not in joints]
    if missing:
        raise ConfigError(f"the URDF lacks joints {missing}", missing=missing)
    inertial_position, inertial_orientation = p.getDynamicsInfo(body, -1, physicsClientId=client)[3:5]
    if any(abs(c) > 1e-12 for c in inertial_position) or abs(inertial_orientation[3]) < 1.0 - 1e-12:
        # pybullet reports the base's inertial frame; readouts assume it is base_link's own frame.
        raise ConfigError("base_link's centre of mass must sit at its origin, unrotated", com=list(inertial_position))
    foot_links = {links[foot_frame(leg)]: leg for leg in LEGS}
    for link in foot_links:
        p.changeDynamics(
            body,
            link,
            lateralFriction=FOOT_LATERAL_FRICTION,
            frictionAnchor=1,
            contactStiffness=spec.leg.foot_contact_stiffness_n_m,
            contactDamping=spec.leg.foot_contact_damping_n_s_m,
            physicsClientId=client,
        )
    return RobotBody(
        body_id=body,
        joint_index={name: joints[name][0] for name in ALL_JOINTS},
        limits={name: joints[name][1:3] for name in ALL_JOINTS},
        max_force={name: joints[name][3] for name in ALL_JOINTS},
        foot_links=foot_links,
    )
