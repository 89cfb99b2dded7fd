"""``python -m sim``: run the simulator service (the same as ``mulebot sim``)."""

import argparse
import sys

from sim.node import configure, run

parser = argparse.ArgumentParser(prog="python -m sim", description="The mulebot pybullet simulator service.")
configure(parser)
sys.exit(run(parser.parse_args()))
