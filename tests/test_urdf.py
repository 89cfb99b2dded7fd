"""The URDF: generated from the spec, committed in sync, clean on stdout, loadable by two URDF tools."""

from __future__ import annotations

import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from mulebot.robot.kinematics import frames_in_base
from mulebot.robot.names import ALL_JOINTS, FOOT_FRAMES, TOOL_FRAMES
from mulebot.robot.urdf import committed_urdf_path, urdf_text
from mulebot.sim.fk_check import PybulletKinematics, position_error_m, quaternion_error


def test_committed_copy_in_sync() -> None:
    """robot/mulebot.urdf equals the generated text (regenerate: mulebot urdf > robot/mulebot.urdf)."""
    assert committed_urdf_path().read_text() == urdf_text()


def test_cli_stdout_is_exactly_the_urdf() -> None:
    """`mulebot urdf` writes the URDF and nothing else to stdout: no pybullet banner."""
    result = subprocess.run([sys.executable, "-m", "mulebot.cli", "urdf"], capture_output=True, text=True, check=True)
    assert result.stdout == urdf_text()
    ET.fromstring(result.stdout)


def test_names_are_the_contract() -> None:
    """Every public joint and frame name is in the URDF, with the right joint types."""
    root = ET.fromstring(urdf_text())
    joints = {j.get("name"): j.get("type") for j in root.iter("joint")}
    links = {link.get("name") for link in root.iter("link")}
    for name in ALL_JOINTS:
        assert joints[name] == ("prismatic" if name.endswith("gripper") else "revolute")
    assert set(FOOT_FRAMES) | set(TOOL_FRAMES) | {"base_link"} <= links


@pytest.mark.sim
def test_fk_matches_pybullet_on_10000_configurations() -> None:
    """Our FK equals pybullet's link world positions from the same URDF within 1e-9 m, 10,000 configurations."""
    rng = np.random.default_rng(2026)
    worst_position = worst_rotation = 0.0
    with PybulletKinematics() as pb:
        for _ in range(10_000):
            joints = {
                n: float(rng.uniform(-0.04 if "gripper" in n else -2.7, 0.04 if "gripper" in n else 2.7))
                for n in ALL_JOINTS
            }
            pb.set_joints(joints)
            for frame, (position, quat) in frames_in_base(joints).items():
                theirs_position, theirs_quat = pb.frame_pose(frame)
                worst_position = max(worst_position, position_error_m(position, theirs_position))
                worst_rotation = max(worst_rotation, quaternion_error(quat, theirs_quat))
    assert worst_position <= 1e-9
    assert worst_rotation <= 1e-9


def test_fk_matches_yourdfpy() -> None:
    """A second URDF tool (yourdfpy) parses the file and its FK agrees with ours."""
    yourdfpy = pytest.importorskip("yourdfpy")
    model = yourdfpy.URDF.load(str(committed_urdf_path()), build_scene_graph=True, load_meshes=False)
    rng = np.random.default_rng(3)
    for _ in range(50):
        joints = {n: float(rng.uniform(-2.0, 2.0)) if "gripper" not in n else 0.0 for n in ALL_JOINTS}
        model.update_cfg(joints)
        for frame, (position, _) in frames_in_base(joints).items():
            transform = model.get_transform(frame, "base_link")
            np.testing.assert_allclose(transform[:3, 3], position, atol=1e-12)


def test_robot_doc_in_sync() -> None:
    """docs/robot.md equals the page rendered from the spec (python -m mulebot.robot.docs > docs/robot.md)."""
    from pathlib import Path

    from mulebot.robot.docs import render

    assert (Path(__file__).parent.parent / "docs" / "robot.md").read_text() == render()
