"""``python -m services.replay``: the same as ``mulebot replay``."""

import argparse
import sys

from services.replay.node import configure, run

parser = argparse.ArgumentParser(prog="python -m services.replay", description="Replay an MCAP recording.")
configure(parser)
sys.exit(run(parser.parse_args()))
