"""The real-time bench's choice among repeated runs: the median run by the share of ticks missed, kept whole
(its figures come from one run), every run's headline beside it."""

from __future__ import annotations

from typing import Any

from bench.bench_realtime import median_run


def _run(missed: float, p99_ms: float) -> dict[str, Any]:
    stack = {"deadline_miss_fraction": missed, "real_time_factor": 1.0, "latency_ms": {"p99": p99_ms}}
    return {"stack": stack, "ratios": {"cpu_over_bare": p99_ms}, "met": {"real_time": missed < 0.01}}


def test_the_median_run_is_kept_whole_with_every_runs_headline() -> None:
    runs = [_run(0.05, 9.0), _run(0.004, 4.0), _run(0.02, 7.0)]
    index, figures = median_run(runs)
    assert index == 2
    assert figures["stack"]["latency_ms"]["p99"] == 7.0 and figures["ratios"]["cpu_over_bare"] == 7.0
    assert [one["deadline_miss_fraction"] for one in figures["runs"]] == [0.05, 0.004, 0.02]
    assert "runs" not in runs[2]


def test_of_two_runs_the_better_one_is_the_median() -> None:
    index, _figures = median_run([_run(0.03, 8.0), _run(0.01, 5.0)])
    assert index == 1
