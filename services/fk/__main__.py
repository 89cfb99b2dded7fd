"""``python -m mulebot.services.fk``: run the FK service."""

import argparse
import sys

from mulebot.services.fk.node import configure, run

parser = argparse.ArgumentParser(prog="python -m mulebot.services.fk", description="The mulebot FK service.")
configure(parser)
sys.exit(run(parser.parse_args()))
