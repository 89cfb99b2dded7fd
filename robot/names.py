"""The public names of the robot: limbs, joints and frames. These are the contract of every message.

Legs are listed in the report's numbering (1 left front, 2 right front, 3 right rear, 4 left rear), so
``LEGS[i]`` is the report's leg ``i + 1``.
"""

from __future__ import annotations

from typing import Final, Literal, get_args

LegName = Literal["left_front", "right_front", "right_rear", "left_rear"]
ArmName = Literal["left", "right"]
JointGroup = Literal["legs", "arms", "grippers"]

LEGS: Final[tuple[LegName, ...]] = get_args(LegName)
ARMS: Final[tuple[ArmName, ...]] = get_args(ArmName)
JOINT_GROUPS: Final[tuple[JointGroup, ...]] = get_args(JointGroup)


def hip_joint(leg: LegName) -> str:
    """The hip pitch joint of ``leg``."""
    return f"{leg}_hip"


def knee_joint(leg: LegName) -> str:
    """The knee pitch joint of ``leg``."""
    return f"{leg}_knee"


def leg_joints(leg: LegName) -> tuple[str, str]:
    """The (hip, knee) joints of ``leg``."""
    return hip_joint(leg), knee_joint(leg)


def arm_joints(arm: ArmName) -> tuple[str, str, str]:
    """The (shoulder, elbow, wrist) pitch joints of ``arm``."""
    return f"{arm}_arm_shoulder", f"{arm}_arm_elbow", f"{arm}_arm_wrist"


def gripper_joint(arm: ArmName) -> str:
    """The prismatic finger joint of ``arm``'s gripper."""
    return f"{arm}_arm_gripper"


def foot_frame(leg: LegName) -> str:
    """The frame at the centre of ``leg``'s spherical foot."""
    return f"{leg}_foot"


def tool_frame(arm: ArmName) -> str:
    """The tool frame at the tip of ``arm``'s wrist link."""
    return f"{arm}_arm_tool"


LEG_JOINTS: Final[tuple[str, ...]] = tuple(j for leg in LEGS for j in leg_joints(leg))
ARM_JOINTS: Final[tuple[str, ...]] = tuple(j for arm in ARMS for j in arm_joints(arm))
GRIPPER_JOINTS: Final[tuple[str, ...]] = tuple(gripper_joint(arm) for arm in ARMS)
ALL_JOINTS: Final[tuple[str, ...]] = LEG_JOINTS + ARM_JOINTS + GRIPPER_JOINTS
FOOT_FRAMES: Final[tuple[str, ...]] = tuple(foot_frame(leg) for leg in LEGS)
TOOL_FRAMES: Final[tuple[str, ...]] = tuple(tool_frame(arm) for arm in ARMS)

GROUP_JOINTS: Final[dict[JointGroup, tuple[str, ...]]] = {
    "legs": LEG_JOINTS,
    "arms": ARM_JOINTS,
    "grippers": GRIPPER_JOINTS,
}
