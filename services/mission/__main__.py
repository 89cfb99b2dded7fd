"""``python -m services.mission``: the same as ``mulebot deliver``."""

import argparse
import sys

from services.mission.deliver import configure, run

parser = argparse.ArgumentParser(prog="python -m services.mission", description="one delivery in the pybullet sim")
configure(parser)
sys.exit(run(parser.parse_args()))
