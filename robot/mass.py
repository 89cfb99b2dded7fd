"""Pure: the whole robot's centre of mass in the base frame, from the model's link masses and the tree FK."""

from __future__ import annotations

from collections.abc import Mapping

from mulebot.robot.model import RobotModel, build_model
from mulebot.robot.rotations import Vec3, rotate
from mulebot.robot.tree import link_poses_in_base


def com_in_base_m(joints: Mapping[str, float], model: RobotModel | None = None) -> Vec3:
    """Centre of mass (m) in ``base_link``'s frame; every moving joint must be given."""
    tree = model or build_model()
    poses = link_poses_in_base(joints, tree)
    total_kg = 0.0
    sx = sy = sz = 0.0
    for link in tree.links:
        (px, py, pz), q = poses[link.name]
        cx, cy, cz = rotate(q, link.com_m)
        sx += link.mass_kg * (px + cx)
        sy += link.mass_kg * (py + cy)
        sz += link.mass_kg * (pz + cz)
        total_kg += link.mass_kg
    return (sx / total_kg, sy / total_kg, sz / total_kg)
