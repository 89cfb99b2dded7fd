"""Render the robot as the simulator holds it: ``python docs/images/render.py [--out docs/images/robot.png]``.

The picture is the project's own: the sim core (:class:`mulebot.sim.world.SimWorld`) loads the URDF generated
from ``robot/spec.py`` on flat ground, lets the robot settle into its stand with the arms stowed (the pose the
sim starts in), and pybullet's software renderer (``ER_TINY_RENDERER``, no display needed) takes the picture.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image

from mulebot.sim.world import SimWorld

SETTLE_STEPS = 250
"""Physics steps before the picture (1 s at the sim's 250 Hz): the legs take the weight, the body comes to rest."""


def render(out: Path, width_px: int = 960, height_px: int = 600, yaw_deg: float = 40.0) -> Path:
    """Write the robot, seen from the front left and a little above, to ``out`` (PNG)."""
    with SimWorld("flat") as world:
        world.step(SETTLE_STEPS)
        p, client = world.pybullet, world.client
        x, y, z = world.base_state().position_m
        view = p.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=(x, y, z - 0.02),
            distance=0.8,
            yaw=yaw_deg + 90.0,  # pybullet's yaw 90° looks along -x, at the robot's front
            pitch=-30.0,
            roll=0.0,
            upAxisIndex=2,
            physicsClientId=client,
        )
        projection = p.computeProjectionMatrixFOV(
            fov=40.0, aspect=width_px / height_px, nearVal=0.05, farVal=5.0, physicsClientId=client
        )
        _, _, rgba, _, _ = p.getCameraImage(
            width_px,
            height_px,
            viewMatrix=view,
            projectionMatrix=projection,
            renderer=p.ER_TINY_RENDERER,
            shadow=1,
            lightDirection=(1.0, 1.0, 2.0),
            physicsClientId=client,
        )
    pixels = np.asarray(rgba, dtype=np.uint8).reshape(height_px, width_px, 4)[:, :, :3]
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(pixels).save(out, optimize=True)
    return out


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("robot.png"), help="PNG file")
    print(render(parser.parse_args().out))
