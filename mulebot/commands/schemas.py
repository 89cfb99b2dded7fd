"""``mulebot schemas DIR``: export the JSON Schema of every registered message into DIR, and of the commands'
JSON outputs (``WalkReport.json`` for ``mulebot walk --json``, ``DriveReport.json`` for ``mulebot drive``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mulebot.schemas.export import export_json_schemas
from mulebot.services.analysis.report import REPORTS


def configure(parser: argparse.ArgumentParser) -> None:
    """One argument: the output directory (created if missing)."""
    parser.add_argument("out_dir", type=Path, metavar="DIR", help="directory to write <Model>.json files into")
    parser.epilog = "WalkReport.json and DriveReport.json describe mulebot walk --json's and mulebot drive's output."


def run(args: argparse.Namespace) -> int:
    """Write the schemas and list them."""
    paths = export_json_schemas(args.out_dir)
    for report in REPORTS:
        path = args.out_dir / f"{report.__name__}.json"
        path.write_text(json.dumps(report.model_json_schema(), indent=2) + "\n", encoding="utf-8")
        paths.append(path)
    for path in paths:
        print(path)
    print(f"{len(paths)} schemas written to {args.out_dir}")
    return 0
