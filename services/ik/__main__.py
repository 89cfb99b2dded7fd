"""``python -m mulebot.services.ik``: run the IK service."""

import argparse
import sys

from mulebot.services.ik.node import configure, run

parser = argparse.ArgumentParser(prog="python -m mulebot.services.ik", description="The mulebot IK service.")
configure(parser)
sys.exit(run(parser.parse_args()))
