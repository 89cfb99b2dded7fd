"""The tree FK (every link) agrees with the analytic limb FK and with pybullet's centre of mass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mulebot.robot.kinematics import frames_in_base
from mulebot.robot.mass import com_in_base_m
from mulebot.robot.model import build_model
from mulebot.robot.names import ALL_JOINTS
from mulebot.robot.rotations import axis_angle, quat_conjugate, quat_multiply, rotate
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.robot.tree import link_poses_in_base
from mulebot.sim.fk_check import PybulletKinematics


def _random_joints(rng: np.random.Generator) -> dict[str, float]:
    return {n: float(rng.uniform(0.0, 0.04) if "gripper" in n else rng.uniform(-2.5, 2.5)) for n in ALL_JOINTS}


def test_tree_matches_limb_kinematics() -> None:
    """Foot and tool frames from the tree walk equal the analytic FK to 1e-12."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        joints = _random_joints(rng)
        poses = link_poses_in_base(joints)
        for frame, (position, quat) in frames_in_base(joints).items():
            np.testing.assert_allclose(poses[frame][0], position, atol=1e-12)
            np.testing.assert_allclose(np.abs(np.dot(poses[frame][1], quat)), 1.0, atol=1e-12)


@pytest.mark.sim
def test_com_matches_pybullet() -> None:
    """The whole-robot CoM equals the mass-weighted pybullet link COMs; pybullet loaded the model's masses."""
    rng = np.random.default_rng(5)
    with PybulletKinematics() as pb:
        for _ in range(20):
            joints = _random_joints(rng)
            pb.set_joints(joints)
            masses = {link.name: link.mass_kg for link in build_model().links}
            loaded = pb.link_masses()
            assert all(math.isclose(loaded[n], m) for n, m in masses.items() if n != "base_link")
            total, weighted = 0.0, np.zeros(3)
            for link, mass in masses.items():
                weighted += mass * np.asarray(pb.link_com(link))
                total += mass
            assert math.isclose(total, DEFAULT_SPEC.total_mass_kg, rel_tol=1e-12)
            np.testing.assert_allclose(com_in_base_m(joints), weighted / total, atol=1e-12)


def test_quaternion_helpers() -> None:
    """rotate() agrees with q v q*, and a rotation composed with its inverse is the identity."""
    q = axis_angle((0.0, 1.0, 0.0), 0.7)
    v = (0.3, -0.2, 0.5)
    pure = quat_multiply(quat_multiply(q, (*v, 0.0)), quat_conjugate(q))
    np.testing.assert_allclose(rotate(q, v), pure[:3], atol=1e-15)
    np.testing.assert_allclose(quat_multiply(q, quat_conjugate(q)), (0, 0, 0, 1), atol=1e-15)
