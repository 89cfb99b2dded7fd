"""The robot's kinematic tree (links, joints, shapes, inertias), built from the spec.

The URDF writer and the Foxglove transform publisher both read this tree; the analytic kinematics
read the same spec. Link frames sit at their joint, with no rotation at zero angles, so every
joint's origin is a pure translation and every moving joint turns about +y (the gripper slides
inward along ±y).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

from mulebot.robot.names import ARMS, LEGS, arm_joints, foot_frame, gripper_joint, leg_joints, tool_frame
from mulebot.robot.spec import DEFAULT_SPEC, TOOL_MASS_KG, JointLimit, RobotSpec, Vec3

ShapeKind = Literal["box", "sphere"]


@dataclass(frozen=True)
class Shape:
    """A box (size x, y, z in m) or sphere (radius in m) at ``origin_m`` in its link's frame."""

    kind: ShapeKind
    origin_m: Vec3
    size_m: tuple[float, ...]
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class Link:
    """A rigid link: mass (kg), centre of mass and principal inertia (kg·m²) in its own frame, shapes."""

    name: str
    mass_kg: float
    com_m: Vec3
    inertia_kg_m2: Vec3
    shapes: tuple[Shape, ...]


@dataclass(frozen=True)
class Joint:
    """A joint: its child's frame sits at ``origin_m`` in the parent's frame at zero."""

    name: str
    kind: Literal["revolute", "prismatic", "fixed"]
    parent: str
    child: str
    origin_m: Vec3
    axis: Vec3 = (0.0, 1.0, 0.0)
    limit: JointLimit | None = None


@dataclass(frozen=True)
class RobotModel:
    """The tree: links and joints, root ``base_link``."""

    name: str
    links: tuple[Link, ...]
    joints: tuple[Joint, ...]


BODY_RGBA = (0.85, 0.55, 0.15, 1.0)
LIMB_RGBA = (0.25, 0.25, 0.28, 1.0)
FOOT_RGBA = (0.1, 0.1, 0.1, 1.0)
PAD_RGBA = (0.2, 0.5, 0.9, 1.0)


def box_inertia_kg_m2(mass_kg: float, size_m: Vec3) -> Vec3:
    """Principal inertia of a solid box about its centre."""
    x, y, z = size_m
    k = mass_kg / 12.0
    return (k * (y * y + z * z), k * (x * x + z * z), k * (x * x + y * y))


def sphere_inertia_kg_m2(mass_kg: float, radius_m: float) -> Vec3:
    """Principal inertia of a solid sphere about its centre."""
    i = 0.4 * mass_kg * radius_m * radius_m
    return (i, i, i)


def _box_link(name: str, mass_kg: float, centre_m: Vec3, size_m: Vec3, rgba: tuple[float, float, float, float]) -> Link:
    return Link(name, mass_kg, centre_m, box_inertia_kg_m2(mass_kg, size_m), (Shape("box", centre_m, size_m, rgba),))


@lru_cache(maxsize=8)
def build_model(spec: RobotSpec = DEFAULT_SPEC) -> RobotModel:
    """The kinematic tree of ``spec``."""
    b, lg, a = spec.body, spec.leg, spec.arm
    body_size = (b.length_m, b.width_m, b.height_m)
    links: list[Link] = [_box_link("base_link", b.mass_kg, (0.0, 0.0, 0.0), body_size, BODY_RGBA)]
    joints: list[Joint] = []

    plate_z = 0.5 * b.height_m + 0.5 * b.platform_thickness_m
    rim_z = spec.platform_top_z_m + 0.5 * b.platform_rim_height_m
    rim_x = 0.5 * (b.platform_length_m - b.platform_rim_thickness_m)
    rim_size = (b.platform_rim_thickness_m, b.platform_width_m, b.platform_rim_height_m)
    plate = Shape(
        "box",
        (0.0, 0.0, plate_z),
        (b.platform_length_m, b.platform_width_m, b.platform_thickness_m),
        BODY_RGBA,
    )
    rims = tuple(Shape("box", (sx * rim_x, 0.0, rim_z), rim_size, BODY_RGBA) for sx in (1.0, -1.0))
    plate_size = (b.platform_length_m, b.platform_width_m, b.platform_thickness_m)
    links.append(
        Link(
            "platform",
            b.platform_mass_kg,
            (0.0, 0.0, plate_z),
            box_inertia_kg_m2(b.platform_mass_kg, plate_size),
            (plate, *rims),
        )
    )
    joints.append(Joint("platform_joint", "fixed", "base_link", "platform", (0.0, 0.0, 0.0)))

    w = lg.link_width_m
    for leg in LEGS:
        hip, knee = leg_joints(leg)
        thigh, shank = f"{leg}_thigh", f"{leg}_shank"
        links.append(
            _box_link(
                thigh,
                lg.thigh_mass_kg,
                (0.0, 0.0, -0.5 * lg.thigh_length_m),
                (w, w, lg.thigh_length_m),
                LIMB_RGBA,
            )
        )
        links.append(
            _box_link(
                shank,
                lg.shank_mass_kg,
                (0.0, 0.0, -0.5 * lg.shank_length_m),
                (w, w, lg.shank_length_m),
                LIMB_RGBA,
            )
        )
        foot = foot_frame(leg)
        links.append(
            Link(
                foot,
                lg.foot_mass_kg,
                (0.0, 0.0, 0.0),
                sphere_inertia_kg_m2(lg.foot_mass_kg, lg.foot_radius_m),
                (Shape("sphere", (0.0, 0.0, 0.0), (lg.foot_radius_m,), FOOT_RGBA),),
            )
        )
        joints += [
            Joint(hip, "revolute", "base_link", thigh, spec.hip_in_base_m(leg), limit=lg.hip_limit),
            Joint(knee, "revolute", thigh, shank, (0.0, 0.0, -lg.thigh_length_m), limit=lg.knee_limit),
            Joint(f"{foot}_joint", "fixed", shank, foot, (0.0, 0.0, -lg.shank_length_m)),
        ]

    w = a.link_width_m
    for arm in ARMS:
        shoulder, elbow, wrist = arm_joints(arm)
        upper, forearm, hand = f"{arm}_arm_upper", f"{arm}_arm_forearm", f"{arm}_arm_hand"
        tool, pad = tool_frame(arm), f"{arm}_arm_pad"
        inward = -1.0 if arm == "left" else 1.0
        links += [
            _box_link(
                upper,
                a.upper_mass_kg,
                (0.5 * a.upper_length_m, 0.0, 0.0),
                (a.upper_length_m, w, w),
                LIMB_RGBA,
            ),
            _box_link(
                forearm,
                a.forearm_mass_kg,
                (0.5 * a.forearm_length_m, 0.0, 0.0),
                (a.forearm_length_m, w, w),
                LIMB_RGBA,
            ),
            _box_link(hand, a.hand_mass_kg, (0.5 * a.hand_length_m, 0.0, 0.0), (a.hand_length_m, w, w), LIMB_RGBA),
            Link(tool, TOOL_MASS_KG, (0.0, 0.0, 0.0), sphere_inertia_kg_m2(TOOL_MASS_KG, 0.005), ()),
            _box_link(
                pad,
                a.pad_mass_kg,
                (-0.5 * a.pad_length_m, 0.0, 0.0),
                (a.pad_length_m, a.pad_thickness_m, a.pad_height_m),
                PAD_RGBA,
            ),
        ]
        joints += [
            Joint(shoulder, "revolute", "base_link", upper, spec.shoulder_in_base_m(arm), limit=a.shoulder_limit),
            Joint(elbow, "revolute", upper, forearm, (a.upper_length_m, 0.0, 0.0), limit=a.elbow_limit),
            Joint(wrist, "revolute", forearm, hand, (a.forearm_length_m, 0.0, 0.0), limit=a.wrist_limit),
            Joint(f"{tool}_joint", "fixed", hand, tool, (a.hand_length_m, 0.0, 0.0)),
            Joint(
                gripper_joint(arm),
                "prismatic",
                tool,
                pad,
                (0.0, 0.0, 0.0),
                axis=(0.0, inward, 0.0),
                limit=a.gripper_limit,
            ),
        ]
    return RobotModel(spec.name, tuple(links), tuple(joints))
