"""``python -m mulebot.services.arms``: run the arm-control node."""

import argparse
import sys

from mulebot.services.arms.node import configure, run

parser = argparse.ArgumentParser(prog="python -m mulebot.services.arms", description="the arm-control node")
configure(parser)
sys.exit(run(parser.parse_args()))
