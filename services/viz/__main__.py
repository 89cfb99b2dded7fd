"""``python -m mulebot.services.viz``: the same as ``mulebot viz``."""

import argparse
import sys

from mulebot.services.viz.node import configure, run

parser = argparse.ArgumentParser(prog="python -m mulebot.services.viz", description="Foxglove transforms and scene.")
configure(parser)
sys.exit(run(parser.parse_args()))
