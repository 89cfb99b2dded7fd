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

from mulebot.robot.names import (
    ARMS,
    LEGS,
    ArmName,
    LegName,
    arm_joints,
    foot_frame,
    gripper_joint,
    leg_joints,
    tool_frame,
)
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


_Parts = tuple[list[Link], list[Joint]]
"""Part of the tree: its links and the joints that attach them, each in tree order."""


@lru_cache(maxsize=8)
def build_model(spec: RobotSpec = DEFAULT_SPEC) -> RobotModel:
    """The kinematic tree of ``spec``: the body and its platform, then each leg, then each arm."""
    parts = [_body_parts(spec), *(_leg_parts(leg, spec) for leg in LEGS), *(_arm_parts(arm, spec) for arm in ARMS)]
    links = tuple(link for part_links, _ in parts for link in part_links)
    joints = tuple(joint for _, part_joints in parts for joint in part_joints)
    return RobotModel(spec.name, links, joints)


def _body_parts(spec: RobotSpec) -> _Parts:
    """The body (``base_link``) and the platform fixed on top of it, a plate with a rim fore and aft."""
    b = spec.body
    body_size = (b.length_m, b.width_m, b.height_m)
    plate_z = 0.5 * b.height_m + 0.5 * b.platform_thickness_m
    rim_z = spec.platform_top_z_m + 0.5 * b.platform_rim_height_m
    rim_x = 0.5 * (b.platform_length_m - b.platform_rim_thickness_m)
    rim_size = (b.platform_rim_thickness_m, b.platform_width_m, b.platform_rim_height_m)
    plate_size = (b.platform_length_m, b.platform_width_m, b.platform_thickness_m)
    plate = Shape("box", (0.0, 0.0, plate_z), plate_size, BODY_RGBA)
    rims = tuple(Shape("box", (sx * rim_x, 0.0, rim_z), rim_size, BODY_RGBA) for sx in (1.0, -1.0))
    platform = Link(
        "platform",
        b.platform_mass_kg,
        (0.0, 0.0, plate_z),
        box_inertia_kg_m2(b.platform_mass_kg, plate_size),
        (plate, *rims),
    )
    base = _box_link("base_link", b.mass_kg, (0.0, 0.0, 0.0), body_size, BODY_RGBA)
    return [base, platform], [Joint("platform_joint", "fixed", "base_link", "platform", (0.0, 0.0, 0.0))]


def _leg_parts(leg: LegName, spec: RobotSpec) -> _Parts:
    """One leg: thigh and shank hanging down from the hip, and the spherical foot at the shank's end."""
    lg = spec.leg
    w = lg.link_width_m
    hip, knee = leg_joints(leg)
    thigh, shank, foot = f"{leg}_thigh", f"{leg}_shank", foot_frame(leg)
    links = [
        _box_link(thigh, lg.thigh_mass_kg, (0.0, 0.0, -0.5 * lg.thigh_length_m), (w, w, lg.thigh_length_m), LIMB_RGBA),
        _box_link(shank, lg.shank_mass_kg, (0.0, 0.0, -0.5 * lg.shank_length_m), (w, w, lg.shank_length_m), LIMB_RGBA),
        Link(
            foot,
            lg.foot_mass_kg,
            (0.0, 0.0, 0.0),
            sphere_inertia_kg_m2(lg.foot_mass_kg, lg.foot_radius_m),
            (Shape("sphere", (0.0, 0.0, 0.0), (lg.foot_radius_m,), FOOT_RGBA),),
        ),
    ]
    joints = [
        Joint(hip, "revolute", "base_link", thigh, spec.hip_in_base_m(leg), limit=lg.hip_limit),
        Joint(knee, "revolute", thigh, shank, (0.0, 0.0, -lg.thigh_length_m), limit=lg.knee_limit),
        Joint(f"{foot}_joint", "fixed", shank, foot, (0.0, 0.0, -lg.shank_length_m)),
    ]
    return links, joints


def _arm_parts(arm: ArmName, spec: RobotSpec) -> _Parts:
    """One arm: upper arm, forearm and hand reaching forward, the tool frame, and the gripper pad sliding inward."""
    a = spec.arm
    w = a.link_width_m
    shoulder, elbow, wrist = arm_joints(arm)
    upper, forearm, hand = f"{arm}_arm_upper", f"{arm}_arm_forearm", f"{arm}_arm_hand"
    tool, pad = tool_frame(arm), f"{arm}_arm_pad"
    inward = -1.0 if arm == "left" else 1.0
    links = [
        _box_link(upper, a.upper_mass_kg, (0.5 * a.upper_length_m, 0.0, 0.0), (a.upper_length_m, w, w), LIMB_RGBA),
        _box_link(
            forearm, a.forearm_mass_kg, (0.5 * a.forearm_length_m, 0.0, 0.0), (a.forearm_length_m, w, w), LIMB_RGBA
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
    joints = [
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
    return links, joints
