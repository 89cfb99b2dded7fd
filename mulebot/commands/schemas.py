"""``mulebot schemas DIR``: export the JSON Schema of every registered message into DIR."""

from __future__ import annotations

import argparse
from pathlib import Path

from mulebot.schemas.export import export_json_schemas


def configure(parser: argparse.ArgumentParser) -> None:
    """One argument: the output directory (created if missing)."""
    parser.add_argument("out_dir", type=Path, metavar="DIR", help="directory to write <Model>.json files into")


def run(args: argparse.Namespace) -> int:
    """Write the schemas and list them."""
    paths = export_json_schemas(args.out_dir)
    for path in paths:
        print(path)
    print(f"{len(paths)} schemas written to {args.out_dir}")
    return 0
