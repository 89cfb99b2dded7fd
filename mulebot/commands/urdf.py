"""``mulebot urdf``: print the URDF generated from the spec. Nothing else reaches stdout."""

from __future__ import annotations

import argparse
import sys

from mulebot.robot.urdf import urdf_text


def configure(parser: argparse.ArgumentParser) -> None:
    """No options: the URDF of the default spec."""
    parser.epilog = "Example: mulebot urdf > robot.urdf"


def run(args: argparse.Namespace) -> int:
    """Write the URDF to stdout."""
    sys.stdout.write(urdf_text())
    return 0
