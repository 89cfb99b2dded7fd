"""State messages as the sim sends them, for the tests that feed a service by hand."""

from __future__ import annotations

from collections.abc import Mapping

from mulebot.robot.names import LEGS
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.base import Pose
from mulebot.schemas.state import BaseState, FootContact, FootContacts, JointState, StateSnapshot


def snapshot(stamp_ns: int, position_rad: Mapping[str, float]) -> StateSnapshot:
    """The state at ``stamp_ns`` with these joint positions: the base at rest at the stand height over the world's
    origin, every foot down, no objects."""
    pose = Pose(position_m=(0.0, 0.0, DEFAULT_SPEC.stand_height_m), orientation_xyzw=(0.0, 0.0, 0.0, 1.0))
    zero = (0.0, 0.0, 0.0)
    base = BaseState.build(
        stamp_ns=stamp_ns, pose=pose, linear_velocity_m_s=zero, angular_velocity_rad_s=zero,
        linear_acceleration_m_s2=(0.0, 0.0, 9.81),
    )  # fmt: skip
    feet = {leg: FootContact(in_contact=True, normal_force_n=10.0) for leg in LEGS}
    return StateSnapshot(
        stamp_ns=stamp_ns,
        base=base,
        joints=JointState(stamp_ns=stamp_ns, position_rad=dict(position_rad)),
        contacts=FootContacts(stamp_ns=stamp_ns, feet=feet),
    )
