"""``python -m bench``: list the benchmarks; ``python -m bench <name> [args...]``: run ``bench/bench_<name>.py``."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path


def available() -> list[str]:
    """Names of the benchmark modules (``bench_<name>.py`` beside this file), sorted."""
    return sorted(p.stem.removeprefix("bench_") for p in Path(__file__).parent.glob("bench_*.py"))


def main(argv: list[str]) -> int:
    """List the benchmarks, or run the one named by ``argv[0]`` with the rest as its arguments."""
    names = available()
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: python -m bench NAME [ARGS...]\n\nbenchmarks:\n" + "\n".join(f"  {n}" for n in names))
        return 0
    if argv[0] not in names:
        print(f"python -m bench: no benchmark {argv[0]!r}; available: {', '.join(names)}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"bench.bench_{argv[0]}")
    return int(module.main(argv[1:]))


sys.exit(main(sys.argv[1:]))
