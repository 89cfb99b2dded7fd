"""``python -m mulebot.services.replay``: the same as ``mulebot replay``."""

import argparse
import sys

from mulebot.services.replay.node import configure, run

parser = argparse.ArgumentParser(prog="python -m mulebot.services.replay", description="Replay an MCAP recording.")
configure(parser)
sys.exit(run(parser.parse_args()))
