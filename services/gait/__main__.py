"""``python -m services.gait``: run the gait scheduler service."""

import argparse
import sys

from services.gait.node import configure, run

parser = argparse.ArgumentParser(prog="python -m services.gait", description="the gait scheduler service")
configure(parser)
sys.exit(run(parser.parse_args()))
