"""Benchmarks. Each ``bench/bench_<name>.py`` has ``main(argv: list[str] | None) -> int`` and measures its
subject against an anchor in the same run (speed lives here, never in timed tests).

``python -m bench`` lists them; ``python -m bench <name> [args]`` runs one.
"""
