"""``python -m services.fk``: run the FK service."""

import argparse
import sys

from services.fk.node import configure, run

parser = argparse.ArgumentParser(prog="python -m services.fk", description="The mulebot FK service.")
configure(parser)
sys.exit(run(parser.parse_args()))
