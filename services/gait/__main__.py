"""``python -m mulebot.services.gait``: run the gait scheduler service."""

import argparse
import sys

from mulebot.services.gait.node import configure, run

parser = argparse.ArgumentParser(prog="python -m mulebot.services.gait", description="the gait scheduler service")
configure(parser)
sys.exit(run(parser.parse_args()))
