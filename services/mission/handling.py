"""The mission's manipulation steps on :class:`.ports.MissionArms`, following a :class:`TransferPlan`.

``grasp_and_lift``: open pads to ``approach`` and ``grasp``, centre and clamp, lift. ``carry_and_release``:
carry to ``place``, let go, centre the parcel on its support, retract and stow. Why the centring: the two
pads push with the same saturated force, so nothing holds the parcel in the middle and it slides sideways
during a carry until it meets an arm link (docs/decisions/delivery-placement.md); the arms move only in
their planes, but once the parcel rests on its support both pads moved together push it to any y within
their stroke.
"""

from __future__ import annotations

import itertools

from mulebot.robot.names import ARM_JOINTS, gripper_joint
from mulebot.robot.pose import stowed_arm_targets
from mulebot.services.arms.grasp import centring_limit_m, contact_opening_m, parcel_centre_y_m
from mulebot.services.arms.transfer import TransferPlan
from mulebot.services.mission.ports import MissionArms

STOW_HOLD_S = 0.5
"""After stowing, the arms hold this long (sim time) so the robot is still before the next stage."""


def parcel_y_from_pads(openings_m: dict[str, float]) -> float:
    """The clamped parcel's base y (m) from the measured gripper openings."""
    return parcel_centre_y_m(openings_m[gripper_joint("left")], openings_m[gripper_joint("right")])


def grasp_and_lift(arms: MissionArms, plan: TransferPlan) -> dict[str, float]:
    """Bring the open pads beside the parcel, clamp it centred between the arms, lift; the openings at the clamp."""
    names = plan.waypoints
    arms.move_joints({n: plan.joints[names[0]][n] for n in ARM_JOINTS})
    grasp = names.index("grasp")
    for before, after in itertools.pairwise(names[: grasp + 1]):
        arms.follow(plan, before, after, 0.0)
    openings = arms.close(contact_opening_m(plan.parcel))
    arms.follow(plan, "grasp", "lift", plan.parcel.mass_kg)
    return openings


def carry_and_release(arms: MissionArms, plan: TransferPlan, centre_y_m: float) -> dict[str, float]:
    """Carry to ``place`` and let go; centre the parcel at base y ``centre_y_m``; retract the arms and stow.

    The centre is clipped to :func:`centring_limit_m` (its side stays off the arm links). After the centring
    the pads open, the tools rise straight back to ``above_place`` (the open pads pass beside the parcel,
    nothing sweeps over it) and the arms stow. Returns the parcel's y as carried and as centred (m, from the
    openings) and the y asked for.
    """
    names = plan.waypoints
    for before, after in itertools.pairwise(names[names.index("lift") :]):
        arms.follow(plan, before, after, plan.parcel.mass_kg)
    carried = parcel_y_from_pads(arms.openings_m())
    arms.release()
    limit = centring_limit_m(plan.parcel)
    target = max(-limit, min(limit, centre_y_m))
    centred = parcel_y_from_pads(arms.centre(contact_opening_m(plan.parcel), target))
    arms.release()
    arms.follow(plan, "place", "above_place", 0.0)
    arms.move_joints(stowed_arm_targets())
    arms.hold(STOW_HOLD_S)
    return {"carried_y_m": round(carried, 4), "centre_goal_y_m": round(centre_y_m, 4), "centred_y_m": round(centred, 4)}
