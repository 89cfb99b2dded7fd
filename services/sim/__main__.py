"""``python -m mulebot.services.sim``: run the simulator service (the same as ``mulebot sim``)."""

import argparse
import sys

from mulebot.services.sim.node import configure, run

parser = argparse.ArgumentParser(
    prog="python -m mulebot.services.sim", description="The mulebot pybullet simulator service."
)
configure(parser)
sys.exit(run(parser.parse_args()))
