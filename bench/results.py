"""The one results writer: every bench records what it measured in ``bench/results/<name>.json``.

A results file names the code (``git rev-parse HEAD`` and whether tracked files differed from it, with
which), the machine (cpu count and model, Python, platform, load average before and after), the UTC date,
the exact command line, the wall time, how the sim was paced (``pacing``: lock-step when the sim waits for
its controller), and the bench's own ``figures`` (SI units in the names). The docs' result tables are
rendered from these files (:mod:`bench.render`), so a number in the docs always has a file, a commit and a
machine behind it.

A bench uses it in three calls::

    add_results_flags(parser, "sim")    # --results FILE (default bench/results/sim.json), --no-results
    args = parser.parse_args(argv)
    run = Run("sim", argv, args)        # the commit, machine, date and command, as the bench starts
    ...                                 # measure
    run.write(figures, pacing=FREE_RUNNING)
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import shlex
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
RESULTS_DIR = ROOT / "bench" / "results"
FORMAT = 1
"""Bumped when a key of the file changes meaning."""

Pacing = dict[str, Any]

LOCKSTEP_IN_PROCESS: Pacing = {
    "lockstep": True,
    "mode": "lockstep",
    "note": "in process: the sim steps only after the controller's command for the tick; sim time, no wall clock",
}
REALTIME: Pacing = {
    "lockstep": False,
    "mode": "realtime",
    "note": "true real time: the sim paces to the wall clock and never waits for its controller; a late leg "
    "command is a deadline miss",
}
REALTIME_COMMAND_SYNC: Pacing = {
    "lockstep": True,
    "mode": "realtime with command sync",
    "note": "the sim paces to the wall clock but waits after each tick (up to --sync-wait-ms in all) for the "
    "leg command that answers its last state: lock-step whenever the controller is slower than a tick, "
    "not true real time",
}
FREE_RUNNING: Pacing = {
    "lockstep": False,
    "mode": "free",
    "note": "no controller in the loop: the sim steps as fast as it can",
}
NO_SIM: Pacing = {"lockstep": False, "mode": "no sim", "note": "no simulator in this bench"}


def add_results_flags(parser: argparse.ArgumentParser, name: str) -> None:
    """``--results FILE`` (default ``bench/results/<name>.json``) and ``--no-results``."""
    default = RESULTS_DIR / f"{name}.json"
    parser.add_argument(
        "--results",
        type=Path,
        default=default,
        metavar="FILE",
        help=f"write the results here (default: {default.relative_to(ROOT)})",
    )
    parser.add_argument("--no-results", action="store_true", help="print only; write no results file")


def _git(*args: str) -> str:
    done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True)
    return done.stdout


def commit() -> dict[str, Any]:
    """HEAD's sha and the tracked paths that differed from it (the tree is shared, so say which)."""
    dirty = [line[3:] for line in _git("status", "--porcelain", "--untracked-files=no").splitlines() if line]
    return {"sha": _git("rev-parse", "HEAD").strip(), "dirty": bool(dirty), "dirty_paths": dirty}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict[str, Any]:
    """What ran it: cpu count and model, Python, platform, and the load average (1 min) now."""
    return {
        "cpu_count": os.cpu_count(),
        "cpu_model": _cpu_model(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "load_avg_1m": round(os.getloadavg()[0], 2),
    }


def command_line(name: str, argv: Sequence[str]) -> str:
    """The command as typed: ``python -m bench <name> <argv...>``."""
    return shlex.join(["python", "-m", "bench", name, *argv])


class Run:
    """One bench run: made when the bench starts (code, machine, date, command), written when it ends."""

    def __init__(self, name: str, argv: Sequence[str], args: argparse.Namespace) -> None:
        self.name = name
        self.command = command_line(name, argv)
        self.path: Path | None = None if args.no_results else args.results
        self.commit = commit()
        self.machine = machine()
        self.date_utc = dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        self.started_s = time.monotonic()

    def document(self, figures: dict[str, Any], pacing: Pacing, notes: Sequence[str] = ()) -> dict[str, Any]:
        """The results file's contents: provenance, wall time so far, pacing, notes and ``figures``."""
        return {
            "format": FORMAT,
            "bench": self.name,
            "command": self.command,
            "date_utc": self.date_utc,
            "commit": self.commit,
            "machine": {**self.machine, "load_avg_1m_end": round(os.getloadavg()[0], 2)},
            "wall_s": round(time.monotonic() - self.started_s, 1),
            "pacing": pacing,
            "notes": list(notes),
            "figures": figures,
        }

    def write(self, figures: dict[str, Any], pacing: Pacing, notes: Sequence[str] = ()) -> Path | None:
        """Write the results file (unless ``--no-results``); its path."""
        if self.path is None:
            return None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(self.document(figures, pacing, notes), indent=1, ensure_ascii=False)
        self.path.write_text(text + "\n", encoding="utf-8")
        print(f"results: {self.path}", flush=True)
        return self.path


def load(name: str, directory: Path = RESULTS_DIR) -> dict[str, Any]:
    """The results file ``<directory>/<name>.json``."""
    data: dict[str, Any] = json.loads((directory / f"{name}.json").read_text(encoding="utf-8"))
    return data
