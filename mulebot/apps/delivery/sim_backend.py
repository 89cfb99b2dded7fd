"""The direct in-process :class:`~mulebot.services.mission.ports.MissionWorld`: the delivery's stages on a
:class:`~mulebot.sim.world.SimWorld`, lock-step (each call steps the physics until its move is over). Only
``mulebot deliver --in-process --record`` and ``--grip constraint`` use it (it records itself, and welds); the
plain in-process delivery is the nodes on the in-memory bus (:mod:`.lockstep`).

The arms are :class:`.sim_arms.SimArms`; the walk is :func:`.walker.walk_waypoints`, the gait's chain in this
process. The same stages run in the mission service against the running stack.
"""

from __future__ import annotations

from mulebot.apps.delivery.sim_arms import SimArms
from mulebot.apps.delivery.walker import Sink, walk_waypoints
from mulebot.errors import MulebotError
from mulebot.robot.pose import stand_leg_targets
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.services.arms.grasp import Parcel
from mulebot.services.mission.ports import PARCEL_NAME, Quat, Vec3
from mulebot.services.mission.route import WalkPlan, WalkResult
from mulebot.sim.scene import GripMode, add_doorstep, add_parcel, parcel_pose
from mulebot.sim.world import SimWorld


class SimMissionWorld:
    """The mission's world on one sim world; ``sink`` (if given) gets the walk's command messages."""

    def __init__(
        self, world: SimWorld, grip: GripMode = "friction", sink: Sink | None = None, robot: str = DEFAULT_ROBOT
    ) -> None:
        self.world = world
        self.arms = SimArms(world, grip)
        self.sink = sink
        self.robot = robot

    def time_s(self) -> float:
        """Sim time now."""
        return self.world.time_ns / 1e9

    def settle(self, duration_s: float) -> None:
        """Step the physics for ``duration_s``."""
        self.world.step(round(duration_s * self.world.physics_hz))

    def spawn_parcel(self, parcel: Parcel, centre_m: Vec3, yaw_rad: float) -> None:
        """Add the parcel and track it as :data:`PARCEL_NAME`."""
        size = (parcel.length_m, parcel.width_m, parcel.height_m)
        body = add_parcel(self.world, size, parcel.mass_kg, centre_m, yaw_rad)
        self.world.track_object(PARCEL_NAME, body.body_id, body.size_m)
        self.arms.parcel = body

    def add_doorstep(self, height_m: float, near_edge_x_m: float) -> None:
        """Lay the static step."""
        add_doorstep(self.world, height_m, near_edge_x_m)

    def parcel_pose(self) -> tuple[Vec3, Quat]:
        """The parcel's true pose from the physics."""
        if self.arms.parcel is None:
            raise MulebotError("no parcel in the world")
        return parcel_pose(self.world, self.arms.parcel)

    def base_pose(self) -> tuple[Vec3, Quat]:
        """The base's true pose from the physics."""
        base = self.world.base_state()
        return base.position_m, base.orientation_xyzw

    def joint_positions(self) -> dict[str, float]:
        """The measured joint positions."""
        return dict(self.world.joint_state().position_rad)

    def stand(self) -> None:
        """Leg targets to the stand."""
        self.world.set_joint_targets(stand_leg_targets())

    def walk(self, plan: WalkPlan) -> WalkResult:
        """The walk through the gait's chain in this process."""
        return walk_waypoints(self.world, plan, self.sink, self.robot)
