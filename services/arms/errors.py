"""Typed errors of arm planning and grasping, in the one hierarchy of :mod:`mulebot.errors`."""

from __future__ import annotations

from mulebot.errors import MulebotError


class TrajectoryError(MulebotError):
    """A trajectory that cannot be planned: unreachable waypoint, joint limit, singular or discontinuous path."""

    code = "trajectory_error"


class GraspError(MulebotError):
    """A grasp that cannot be planned (parcel too wide, too narrow, too heavy, out of reach) or that failed."""

    code = "grasp_error"


class GraspSlipError(GraspError):
    """The clamped parcel slipped out: a pad closed past the parcel's side (``closed_past_m`` says by how much)."""

    code = "grasp_slipped"
