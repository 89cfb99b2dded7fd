"""``python -m mulebot.services.mission``: run the mission service."""

import argparse
import sys

from mulebot.services.mission.node import configure, run

parser = argparse.ArgumentParser(prog="python -m mulebot.services.mission", description="The mulebot mission service.")
configure(parser)
sys.exit(run(parser.parse_args()))
