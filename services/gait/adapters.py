"""Conversions between the gait planner's plain types and the bus messages (pydantic models of ``schemas``)."""

from __future__ import annotations

import math

from mulebot.robot.names import LEGS, LegName
from mulebot.schemas.commands import FootTargets
from mulebot.schemas.state import BaseState, FootContacts
from mulebot.services.gait.feedback import BaseEstimate
from mulebot.services.gait.planner import FootPlan


def base_estimate(base: BaseState) -> BaseEstimate:
    """The planner's base estimate: attitude, and the world velocity projected on the heading (m/s)."""
    vx, vy, _ = base.linear_velocity_m_s
    forward = vx * math.cos(base.yaw_rad) + vy * math.sin(base.yaw_rad)
    return BaseEstimate(base.roll_rad, base.pitch_rad, base.yaw_rad, forward)


def contact_flags(contacts: FootContacts) -> dict[LegName, bool]:
    """Leg -> in contact."""
    return {leg: contacts.feet[leg].in_contact for leg in LEGS}


def foot_targets(plan: FootPlan, stamp_ns: int) -> FootTargets:
    """The FootTargets message of a plan; the knee branch is left to IK (nearest the current joints)."""
    return FootTargets(stamp_ns=stamp_ns, feet_in_base_m=plan.feet_in_base_m, swing=plan.swing)
