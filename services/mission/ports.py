"""What the delivery needs from a robot, as two interfaces: the arms and the world they work in.

The stages (:mod:`.run`, :mod:`.handling`) are written once against these. Two backends implement them: the
mission service's, over the bus (:mod:`.remote`: arm goals to the arms service, gait commands to the gait
service, the scene through ``sim/control``, the senses from ``state/*``), and the in-process one on the sim
core (``mulebot.apps.delivery``, lock-step). Positions are world-frame metres unless a name says
``in_base``; times are sim seconds.
"""

from __future__ import annotations

from typing import Protocol

from mulebot.services.arms.grasp import Parcel
from mulebot.services.arms.transfer import TransferPlan
from mulebot.services.mission.route import WalkPlan, WalkResult

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]
GRIPPER_SETTLE_S = 0.4
"""Sim time given to the grippers to close on a parcel or open."""
CENTRE_RAMP_S = 0.4
"""Sim time over which both pads move together to the centring openings (2 cm at most: peak speed under the
gripper's speed limit)."""
CENTRE_HOLD_S = 0.1
"""Sim time the pads hold the centring openings, so the pushed parcel comes to rest."""
PARCEL_NAME = "parcel_0"
"""The delivered parcel's name in ``state/objects`` (the sim names its parcels ``parcel_<n>`` from a reset)."""


class MissionArms(Protocol):
    """Both arms and their grippers. Every call returns when the move is over, or raises a MulebotError."""

    @property
    def holding(self) -> bool:
        """True while the pads clamp a parcel."""
        ...

    def follow(self, plan: TransferPlan, before: str, after: str, payload_kg: float) -> None:
        """Move between two consecutive waypoints of ``plan``, carrying ``payload_kg``."""

    def move_joints(self, goal_rad: dict[str, float], payload_kg: float = 0.0) -> None:
        """A joint move of both arms to ``goal_rad``."""

    def centre(self, contact_m: float, centre_y_m: float = 0.0) -> dict[str, float]:
        """Both pads together to the openings that put a parcel at base y ``centre_y_m``; the openings reached."""
        ...

    def close(self, contact_m: float) -> dict[str, float]:
        """Centre the parcel, clamp it (checked: each pad stopped on it); the openings at the clamp."""
        ...

    def release(self) -> None:
        """Open both pads and forget the clamp."""

    def openings_m(self) -> dict[str, float]:
        """Each gripper's measured opening, m."""
        ...

    def hold(self, duration_s: float) -> None:
        """Hold the arms where they are for ``duration_s``."""


class MissionWorld(Protocol):
    """The robot in its world: senses, the legs' stand and walk, the scene."""

    @property
    def arms(self) -> MissionArms:
        """The arms."""
        ...

    def time_s(self) -> float:
        """Sim time now."""
        ...

    def settle(self, duration_s: float) -> None:
        """Let ``duration_s`` pass, standing."""

    def spawn_parcel(self, parcel: Parcel, centre_m: Vec3, yaw_rad: float) -> None:
        """Put the parcel (:data:`PARCEL_NAME`) in the world."""

    def add_doorstep(self, height_m: float, near_edge_x_m: float) -> None:
        """Lay the doorstep: a step ``height_m`` tall whose near edge is at world x ``near_edge_x_m``."""

    def parcel_pose(self) -> tuple[Vec3, Quat]:
        """The parcel's centre and orientation (x, y, z, w)."""
        ...

    def base_pose(self) -> tuple[Vec3, Quat]:
        """The base's origin and orientation (x, y, z, w)."""
        ...

    def joint_positions(self) -> dict[str, float]:
        """The measured joint positions, rad (m for the grippers)."""
        ...

    def stand(self) -> None:
        """Stop walking and stand (the safe stance's legs)."""

    def walk(self, plan: WalkPlan) -> WalkResult:
        """Walk the plan's route, stand, and turn to its last heading."""
        ...
