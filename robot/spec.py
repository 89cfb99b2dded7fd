"""The one typed spec of the robot. The URDF, FK, IK, simulator and docs all derive from it.

Dimensions the report gives (its tables 1-3, inches converted exactly at 0.0254 m/in):

* leg links 5 in and 3.5 in: thigh 0.127 m, shank 0.0889 m;
* body 10 x 7 in: 0.254 m long (x) by 0.1778 m wide (y);
* arm links 5, 5 and 3.5 in: 0.127, 0.127 and 0.0889 m;
* platform 7 x 6 in: 0.1778 m long (x) by 0.1524 m wide (y).

Everything else is a choice, listed in :data:`CHOICES` with its reason (rendered into docs/robot.md).
Frames follow REP-103: x forward, y left, z up; ``base_link`` sits at the body's geometric centre.
Every joint is a pitch joint about +y, so each limb moves in an x-z plane at a fixed y.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

from mulebot.robot.names import ArmName, LegName

INCH_M: Final = 0.0254

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class JointLimit:
    """Range, effort and speed of one joint: radians (or metres for the prismatic gripper), N·m (or N), rad/s."""

    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass(frozen=True)
class LegSpec:
    """Geometry, masses and limits shared by the four legs."""

    thigh_length_m: float = 5.0 * INCH_M
    shank_length_m: float = 3.5 * INCH_M
    link_width_m: float = 0.02
    thigh_mass_kg: float = 0.10
    shank_mass_kg: float = 0.05
    foot_radius_m: float = 0.012
    foot_mass_kg: float = 0.01
    foot_contact_stiffness_n_m: float = 1.0e4
    foot_contact_damping_n_s_m: float = 50.0
    hip_x_m: float = 4.0 * INCH_M
    hip_lateral_offset_m: float = 0.0149
    hip_z_m: float = 0.0
    hip_limit: JointLimit = JointLimit(-2.0944, 2.0944, 4.0, 12.0)
    knee_limit: JointLimit = JointLimit(-2.618, 2.618, 4.0, 12.0)


@dataclass(frozen=True)
class ArmSpec:
    """Geometry, masses and limits shared by the two arms and their paddle grippers."""

    upper_length_m: float = 5.0 * INCH_M
    forearm_length_m: float = 5.0 * INCH_M
    hand_length_m: float = 3.5 * INCH_M
    link_width_m: float = 0.02
    upper_mass_kg: float = 0.06
    forearm_mass_kg: float = 0.05
    hand_mass_kg: float = 0.03
    shoulder_x_m: float = 0.11
    shoulder_y_m: float = 0.125
    shoulder_z_m: float = 0.03
    shoulder_limit: JointLimit = JointLimit(-2.8, 2.8, 3.0, 6.0)
    elbow_limit: JointLimit = JointLimit(-2.8, 2.8, 2.0, 6.0)
    wrist_limit: JointLimit = JointLimit(-2.8, 2.8, 1.0, 6.0)
    default_tool_pitch_rad: float = 1.5707963267948966
    pad_length_m: float = 0.04
    pad_height_m: float = 0.04
    pad_thickness_m: float = 0.01
    pad_mass_kg: float = 0.02
    gripper_limit: JointLimit = JointLimit(0.0, 0.04, 30.0, 0.1)


@dataclass(frozen=True)
class BodySpec:
    """The body box and the platform tray on its top."""

    length_m: float = 10.0 * INCH_M
    width_m: float = 7.0 * INCH_M
    height_m: float = 0.06
    mass_kg: float = 1.0
    platform_length_m: float = 7.0 * INCH_M
    platform_width_m: float = 6.0 * INCH_M
    platform_thickness_m: float = 0.006
    platform_rim_height_m: float = 0.015
    platform_rim_thickness_m: float = 0.004
    platform_mass_kg: float = 0.15


@dataclass(frozen=True)
class StanceSpec:
    """The nominal stand: every foot centre straight below its hip."""

    foot_z_in_base_m: float = -0.16


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """The whole robot. ``DEFAULT_SPEC`` is the one every part of the stack uses.

    Compared and hashed by identity (``eq=False``): caches keyed on a spec then cost nothing per call.
    """

    name: str = "mulebot"
    body: BodySpec = field(default_factory=BodySpec)
    leg: LegSpec = field(default_factory=LegSpec)
    arm: ArmSpec = field(default_factory=ArmSpec)
    stance: StanceSpec = field(default_factory=StanceSpec)

    def hip_in_base_m(self, leg: LegName) -> Vec3:
        """The hip joint's origin in the base frame: front legs at +x, left legs at +y."""
        sx = 1.0 if leg.endswith("front") else -1.0
        sy = 1.0 if leg.startswith("left") else -1.0
        y = 0.5 * self.body.width_m + self.leg.hip_lateral_offset_m
        return (sx * self.leg.hip_x_m, sy * y, self.leg.hip_z_m)

    def shoulder_in_base_m(self, arm: ArmName) -> Vec3:
        """The shoulder joint's origin in the base frame: left arm at +y."""
        sy = 1.0 if arm == "left" else -1.0
        return (self.arm.shoulder_x_m, sy * self.arm.shoulder_y_m, self.arm.shoulder_z_m)

    @property
    def platform_top_z_m(self) -> float:
        """Height of the platform's upper surface in the base frame."""
        return 0.5 * self.body.height_m + self.body.platform_thickness_m

    @property
    def stand_height_m(self) -> float:
        """Height of ``base_link`` above flat ground in the nominal stand."""
        return -self.stance.foot_z_in_base_m + self.leg.foot_radius_m

    @property
    def total_mass_kg(self) -> float:
        """Mass of the whole robot."""
        leg = self.leg.thigh_mass_kg + self.leg.shank_mass_kg + self.leg.foot_mass_kg
        arm = self.arm.upper_mass_kg + self.arm.forearm_mass_kg + self.arm.hand_mass_kg + self.arm.pad_mass_kg
        return self.body.mass_kg + self.body.platform_mass_kg + 4 * leg + 2 * (arm + TOOL_MASS_KG)


TOOL_MASS_KG: Final = 0.001
"""The tool frame is a link of its own (so URDF tools and pybullet expose it); it carries a token mass."""

DEFAULT_SPEC: Final = RobotSpec()

CHOICES: Final[tuple[tuple[str, str, str], ...]] = (
    (
        "Body height",
        "0.06 m",
        "The report gives no height; 6 cm holds a battery and servo drivers and keeps the CoM low.",
    ),
    (
        "Hip position",
        "x = ±0.1016 m (±4 in), z = 0",
        "The report's URDF puts the hip origins 4 in fore and aft of the centre; we keep that, at mid-height.",
    ),
    (
        "Legs' lateral offset",
        "0.0149 m outside the body side (hip y = ±0.1038 m)",
        "The report's first DH offset d1 = 0.01491 m; the thigh (2 cm wide) then clears the body.",
    ),
    (
        "Joint zero",
        "legs straight down, arms straight forward",
        "Unambiguous and easy to check; positive angles pitch about +y (REP-103).",
    ),
    (
        "Leg joint limits",
        "hip ±120°, knee ±150°",
        "Both knee branches stay available; the shank cannot fold flat onto the thigh.",
    ),
    (
        "Leg effort and speed",
        "4 N·m, 12 rad/s",
        "A strong smart-servo class; ~3x the static stance torque of a 2.1 kg robot, fast enough for a 2 Hz trot.",
    ),
    (
        "Foot",
        "sphere of radius 0.012 m, 0.01 kg",
        "The report's 'dummy link' foot, made a real contact: a sphere gives a clean point contact.",
    ),
    (
        "Masses",
        "body 1.0 kg, platform 0.15 kg, thigh 0.10, shank 0.05, arm 0.06/0.05/0.03 kg",
        "Aluminium-and-servo estimates for this size; total about 2.1 kg. Inertias are solid boxes and spheres.",
    ),
    (
        "Arm mount",
        "shoulders at x = 0.11 m, y = ±0.125 m, z = 0.03 m",
        "At the body's front upper corners, outboard of the legs: each arm reaches the ground in front of the "
        "front feet and the platform behind it, and the two parallel arm planes bracket a parcel.",
    ),
    (
        "Arm joint limits",
        "±2.8 rad on shoulder, elbow and wrist; 3, 2 and 1 N·m; 6 rad/s",
        "The shoulder must swing from the ground in front to over the platform.",
    ),
    (
        "Default tool pitch",
        "π/2 (tool pointing straight down)",
        "Used when an arm IK request gives no pitch: the pose for pressing a pad against a parcel's side.",
    ),
    (
        "Gripper",
        "a paddle on each hand: a prismatic pad that moves inward (towards y = 0) by up to 0.04 m, 30 N",
        "The two pads squeeze a parcel between the parallel arms: a bimanual clamp for parcels too large for one.",
    ),
    (
        "Platform",
        "tray 0.1778 x 0.1524 m on the body top, rims fore and aft only",
        "Open sides let the arms lower a parcel wider than the tray onto it.",
    ),
    (
        "Nominal stand",
        "foot centres 0.16 m below the hips, straight under them; base 0.172 m above ground",
        "Close to the report's stance (hip -39.5°, knee 88.2°), with the knee ahead of the hip.",
    ),
)
