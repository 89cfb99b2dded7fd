"""The bimanual clamp: where the pads touch a parcel, how far the grippers close, and how hard they must squeeze.

Geometry (from the spec; shown for the default): each pad is a plate ``pad_length × pad_thickness ×
pad_height`` (0.04 × 0.01 × 0.04 m) on its tool frame, reaching ``pad_length`` back along the hand from the
tool, centred on the arm plane (y = ±0.125 m). Its inner face is at ``|y| = shoulder_y − thickness/2 −
opening`` (0.12 m open, 0.08 m at the 0.04 m stroke), so a parcel whose width lies strictly between those
bounds (0.16–0.24 m) can be clamped. The pad is square in the tool's x-z plane, so it can hold a side face
at any tool pitch; the pitch chosen at the grasp is kept until the release, and the parcel stays upright.

Grip (friction, by force): the gripper's position target is its full stroke, beyond the parcel's side, so the
pad's motor saturates at its effort limit (30 N) and the pad presses with that force. Holding needs
``2 μ F ≥ m g``; :func:`required_squeeze_n` adds a safety factor. In the sim, Bullet multiplies the two
surfaces' lateral friction coefficients: pads keep pybullet's default 0.5, parcels get
:data:`mulebot.sim.scene.PARCEL_LATERAL_FRICTION` (0.8), so μ = 0.4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mulebot.robot.names import ArmName
from mulebot.robot.spec import DEFAULT_SPEC, RobotSpec
from mulebot.services.arms.errors import GraspError
from mulebot.services.arms.limits import GRAVITY_M_S2

Vec3 = tuple[float, float, float]
GRIP_SAFETY = 2.0
"""Required squeeze = GRIP_SAFETY × the force that just holds the parcel against gravity."""
CONTACT_TOLERANCE_M = 0.004
"""How far past the parcel's side a pad may close before the grip counts as lost (pad and parcel compliance)."""
CENTRING_MARGIN_M = 0.003
"""Room kept between a centred parcel's side and the arm links' inner faces."""


@dataclass(frozen=True)
class Parcel:
    """A box parcel: length along base x, width along y (between the pads), height along z (m); mass (kg)."""

    length_m: float = 0.10
    width_m: float = 0.20
    height_m: float = 0.08
    mass_kg: float = 0.5

    def __post_init__(self) -> None:
        values = (self.length_m, self.width_m, self.height_m, self.mass_kg)
        if not all(math.isfinite(v) and v > 0.0 for v in values):
            raise GraspError("a parcel's size and mass must be finite and positive", size_m=list(values[:3]))


def pad_face_y_m(opening_m: float, spec: RobotSpec = DEFAULT_SPEC) -> float:
    """|y| of a pad's inner face in the base frame when its gripper is at ``opening_m``."""
    return spec.arm.shoulder_y_m - 0.5 * spec.arm.pad_thickness_m - opening_m


def contact_opening_m(parcel: Parcel, spec: RobotSpec = DEFAULT_SPEC) -> float:
    """The gripper position (m) at which each pad touches a parcel centred between the arms.

    Raises :class:`GraspError` when the parcel is too wide for the open pads or too narrow for the stroke.
    """
    opening = pad_face_y_m(0.0, spec) - 0.5 * parcel.width_m
    stroke = spec.arm.gripper_limit.upper
    if not 0.0 < opening < stroke:
        too = "wide" if opening <= 0.0 else "narrow"
        raise GraspError(
            f"a {parcel.width_m:.3f} m wide parcel is too {too} for the clamp: width must lie in "
            f"({2 * pad_face_y_m(stroke, spec):.3f}, {2 * pad_face_y_m(0.0, spec):.3f}) m",
            width_m=parcel.width_m,
            min_width_m=2 * pad_face_y_m(stroke, spec),
            max_width_m=2 * pad_face_y_m(0.0, spec),
        )
    return opening


def required_squeeze_n(parcel: Parcel, friction: float, spec: RobotSpec = DEFAULT_SPEC) -> float:
    """Pad force (N) needed to hold ``parcel`` with friction coefficient ``friction``, times :data:`GRIP_SAFETY`.

    Raises :class:`GraspError` when it exceeds the gripper's effort limit (the parcel is too heavy or slippery).
    """
    if not (math.isfinite(friction) and friction > 0.0):
        raise GraspError(f"friction coefficient must be finite and positive, got {friction!r}", friction=friction)
    need = GRIP_SAFETY * parcel.mass_kg * GRAVITY_M_S2 / (2.0 * friction)
    effort = spec.arm.gripper_limit.effort
    if need > effort:
        raise GraspError(
            f"holding {parcel.mass_kg} kg at μ = {friction} needs {need:.1f} N per pad, more than {effort} N",
            need_n=need,
            effort_n=effort,
        )
    return need


def pad_centre_offset_m(pitch_rad: float, spec: RobotSpec = DEFAULT_SPEC) -> tuple[float, float]:
    """(x, z) of the pad's centre relative to the tool, in the base frame, at tool pitch ``pitch_rad``."""
    back = 0.5 * spec.arm.pad_length_m  # the pad reaches back along the hand from the tool
    return (-back * math.cos(pitch_rad), back * math.sin(pitch_rad))


def tool_for_pad_centre(
    arm: ArmName, pad_xz_m: tuple[float, float], pitch_rad: float, spec: RobotSpec = DEFAULT_SPEC
) -> Vec3:
    """The tool position (base frame, m) putting ``arm``'s pad centre at ``pad_xz_m`` at tool pitch ``pitch_rad``."""
    dx, dz = pad_centre_offset_m(pitch_rad, spec)
    y = spec.shoulder_in_base_m(arm)[1]
    return (pad_xz_m[0] - dx, y, pad_xz_m[1] - dz)


def centring_openings_m(contact_m: float, centre_y_m: float, spec: RobotSpec = DEFAULT_SPEC) -> dict[ArmName, float]:
    """Gripper openings (m) that hold a parcel touched at ``contact_m`` with its centre at base y ``centre_y_m``.

    A pad's face is at ``|y| = shoulder_y − thickness/2 − opening``, so the left opening is ``contact − y`` and
    the right ``contact + y``. Both pads moved together to these openings push the parcel there (the pads
    cannot move the tools sideways, but the parcel can slide between them). Raises :class:`GraspError` when
    either opening falls outside the stroke.
    """
    openings: dict[ArmName, float] = {"left": contact_m - centre_y_m, "right": contact_m + centre_y_m}
    stroke = spec.arm.gripper_limit
    if not all(math.isfinite(o) and stroke.lower <= o <= stroke.upper for o in openings.values()):
        raise GraspError(
            f"no pad openings put the parcel's centre at y = {centre_y_m:.4f} m: {openings} leave the stroke",
            centre_y_m=centre_y_m,
            openings_m=openings,
        )
    return openings


def centring_limit_m(parcel: Parcel, spec: RobotSpec = DEFAULT_SPEC) -> float:
    """The largest |y| (m) to which the pads should push ``parcel``'s centre.

    Its side must stay :data:`CENTRING_MARGIN_M` inside the arm links' inner faces (``|y| = shoulder_y −
    link_width/2``, 0.115 m: a 0.20 m parcel has 1.5 cm either way), or the links rub it as the arms rise
    away, and both openings must stay within the stroke.
    """
    links = spec.arm.shoulder_y_m - 0.5 * spec.arm.link_width_m - 0.5 * parcel.width_m
    contact = contact_opening_m(parcel, spec)
    stroke = min(contact - spec.arm.gripper_limit.lower, spec.arm.gripper_limit.upper - contact)
    return max(0.0, min(links, stroke) - CENTRING_MARGIN_M)


def parcel_centre_y_m(left_opening_m: float, right_opening_m: float) -> float:
    """Base y (m) of a clamped parcel's centre from the two gripper openings (the inverse of the above)."""
    return 0.5 * (right_opening_m - left_opening_m)


def grip_lost_by_m(gripper_m: float, contact_m: float) -> float:
    """How far (m) a pad has closed past the parcel's side; > :data:`CONTACT_TOLERANCE_M` means no parcel held."""
    return gripper_m - contact_m


def check_clamped(openings_m: dict[str, float], contact_m: float) -> None:
    """Raise :class:`GraspError` when the pads closed past the parcel's sides (nothing between them): the
    openings add up to ``2 × contact`` while a parcel sits between the pads, anywhere across."""
    past = sum(openings_m.values()) - 2.0 * contact_m
    if past > 2.0 * CONTACT_TOLERANCE_M:
        raise GraspError(
            f"the pads closed {past:.4f} m past the parcel's sides: nothing clamped",
            openings_m=openings_m,
            contact_m=contact_m,
        )
