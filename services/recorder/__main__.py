"""``python -m mulebot.services.recorder``: the same as ``mulebot record``."""

import argparse
import sys

from mulebot.services.recorder.node import configure, run

parser = argparse.ArgumentParser(prog="python -m mulebot.services.recorder", description="The mulebot MCAP recorder.")
configure(parser)
sys.exit(run(parser.parse_args()))
