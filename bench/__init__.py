"""Benchmarks. Each ``bench/bench_<name>.py`` has ``main(argv: list[str] | None) -> int`` and measures its
subject against an anchor in the same run (speed lives here, never in timed tests).

``python -m bench`` lists them; ``python -m bench <name> [args]`` runs one. Every bench writes what it measured
to ``bench/results/<name>.json`` through :mod:`bench.results` (commit, machine, date, command, pacing,
figures), and ``python -m bench.render`` writes the docs' result tables from those files.
"""
