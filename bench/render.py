"""The docs' result tables, rendered from ``bench/results/*.json``: no measured number is typed into a doc.

Each rendered region of a doc sits between two comment lines::

    <!-- BEGIN results:<region> (python -m bench.render; do not edit) -->
    ...
    <!-- END results:<region> -->

``python -m bench.render`` rewrites every region of every doc in :data:`REGIONS` from the results files;
``python -m bench.render --check`` exits 1 if a committed doc differs (``tests/test_results_docs.py`` does the
same). A region whose results file is missing says which command makes it.

A region's source lines say where its numbers come from (file, command, machine, pacing, whether the machine
was busy) but not the commit or the date: those stay in the results file, so a doc never reads as a dated run
(``tests/test_doc_hygiene.py``).
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from bench.results import RESULTS_DIR, ROOT, load
from mulebot.services.gait.gaits import GAITS

Results = dict[str, Any]
Loader = Callable[[str], Results | None]

BEGIN = "<!-- BEGIN results:{region} (python -m bench.render; do not edit) -->"
END = "<!-- END results:{region} -->"
LONG_FLOAT = re.compile(r"-?\d+\.\d{4,}")
"""A float printed at full precision in a check's failure message (shown to three significant digits)."""


def loader(directory: Path = RESULTS_DIR) -> Loader:
    """A function from a results name to its file's contents (None when there is no such file)."""

    def get(name: str) -> Results | None:
        return load(name, directory) if (directory / f"{name}.json").is_file() else None

    return get


# --- formatting -------------------------------------------------------------------------------------------


def _span(values: Iterable[float], fmt: str, unit: str = "") -> str:
    """``a`` or ``a–b`` (min–max) in ``fmt``, then the unit."""
    vs = [v for v in values if v is not None and math.isfinite(v)]
    if not vs:
        return "–"
    lo, hi = format(min(vs), fmt), format(max(vs), fmt)
    return (lo if lo == hi else f"{lo}–{hi}") + unit


def _deg(rad: float) -> float:
    return math.degrees(rad)


PACING_WORDS = {
    "lockstep": "runs lock-step, in process",
    "realtime": "runs in true real time",
    "free": "runs free",
    "realtime with command sync": "runs in real time with command sync",
}
"""How a results file's ``pacing.mode`` reads in a doc."""


def _missing(command: str) -> str:
    return f"_not measured: run `{command}`_"


def busy(r: Results) -> bool:
    """Whether the machine was busy: its 1-minute load average above its core count at the run's start or end."""
    m = r["machine"]
    return bool(max(m["load_avg_1m"], m["load_avg_1m_end"]) > m["cpu_count"])


def source(r: Results) -> str:
    """Where a table's numbers come from: the file, the command, the machine, the pacing, and whether the machine
    was busy.

    No commit and no date: they stay in the file, where they belong to the numbers. Printed in a doc they would
    make it a dated log that reads as stale after the next run (``tests/test_doc_hygiene.py`` refuses both).
    """
    m = r["machine"]
    dirty = "; from a tree with uncommitted changes" if r["commit"]["dirty"] else ""
    pacing = r["pacing"]
    if pacing["mode"] == "no sim":
        paced = "no sim"
    else:
        paced = f"the sim {PACING_WORDS.get(pacing['mode'], pacing['mode'])}"
        if pacing["lockstep"] and "lock-step" not in paced:
            paced += " (lock-step)"
    cores = f"{m['cpu_count']} cores"
    load = (
        f"the machine busy (load average above its {cores})"
        if busy(r)
        else f"the machine not busy (load average within its {cores})"
    )
    notes = "; more in the file's notes" if r["notes"] else ""
    return (
        f"`bench/results/{r['_name']}.json`: `{r['command']}`; {m['cpu_count']} × {m['cpu_model']}, Python "
        f"{m['python']}; {paced}; {load}; {r['wall_s']:.0f} s of wall time{dirty}{notes}."
    )


IN_THE_FILE = "Each results file also holds the commit it ran on, its UTC date and time, and the load averages."
"""Said once under each region's sources, in place of the commit and date that the lines leave out."""


def _sources(lines: Iterable[str]) -> list[str]:
    """A region's source lines as a list, then :data:`IN_THE_FILE` (nothing when there are none)."""
    items = [f"* {line}" for line in lines]
    return [*items, "", IN_THE_FILE] if items else []


def _table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows]


def _met(ok: bool) -> str:
    return "met" if ok else "**not met**"


def _get(results: Loader, name: str) -> Results | None:
    r = results(name)
    if r is not None:
        r["_name"] = name
    return r


# --- services.md: the services' speed ---------------------------------------------------------------------


def _ik_rows(r: Results) -> list[list[str]]:
    rt, local = r["figures"]["round_trip"], r["figures"]["local"]
    aim = rt["aim_ratio_ik_echo"]
    rows = [
        [
            "IK query round trip, `mulebot/ik/leg`",
            "a bare echo queryable (child process, same router, same payload)",
            f"{rt['ik_median_s'] * 1e6:.0f} µs vs {rt['echo_median_s'] * 1e6:.0f} µs: **{rt['ratio_ik_echo']:.2f}×** "
            f"(per run {_span(rt['per_run_ratio_ik_echo'], '.2f', '×')}; {rt['runs']} runs of "
            f"{rt['queries_per_run']})",
            f"≤ {aim:.2f}×: {_met(rt['ratio_ik_echo'] <= aim)}",
        ],
        [
            "an echo that validates the request with its pydantic model",
            "the bare echo",
            f"{rt['validating_echo_median_s'] * 1e6:.0f} µs: {rt['ratio_validating_echo_echo']:.2f}×",
            "–",
        ],
    ]
    for b in r["figures"]["batches"]:
        aim_b = b["aim_wire_per_s"]
        rows.append(
            [
                f"batch leg IK through Zenoh, {b['feet']:,} feet",
                "–",
                f"{b['wire_per_s'] / 1e3:,.0f} k solutions/s request → reply bytes; {b['end_to_end_per_s'] / 1e3:,.0f}"
                f" k/s end to end (the client's JSON encoding and reply validation included); medians of "
                f"{b['repeats']}",
                f"≥ {aim_b / 1e3:,.0f} k/s: {_met(b['wire_per_s'] >= aim_b)}",
            ]
        )
    rows += [
        [
            "local leg IK (`leg_ik`)",
            "pybullet's `calculateInverseKinematics` on the same URDF",
            f"{local['leg_ik_per_call_median_s'] * 1e6:.1f} µs vs {local['pybullet_per_call_median_s'] * 1e6:.1f} µs "
            f"a call ({local['ratio_pybullet_local']:.0f}×); position error ours ≤ {local['leg_ik_max_error_m']:.0e} m,"
            f" pybullet's median {local['pybullet_error_median_m']:.0e} m, max {local['pybullet_error_max_m']:.0e} m",
            "–",
        ],
        [
            f"local batch leg IK (`leg_ik_batch`), {local['batch_feet']:,} feet",
            "–",
            f"{local['leg_ik_batch_per_s'] / 1e6:.1f} M solutions/s",
            "–",
        ],
    ]
    return rows


def _sim_rows(r: Results) -> list[list[str]]:
    f = r["figures"]
    aim = f["aim_ratio_service_bare"]
    return [
        [
            "sim service, free-running, over Zenoh",
            "bare pybullet stepping the same scene",
            f"**{f['ratio_service_bare']:.2f}×** ({f['service_steps_per_s']:,.0f} vs {f['bare_steps_per_s']:,.0f} "
            f"steps/s; per run {_span(f['per_run_ratio_service_bare'], '.2f', '×')}; medians of {f['runs']})",
            f"≥ {aim:.2f}×: {_met(f['ratio_service_bare'] >= aim)}",
        ],
        [
            "sim core with its readouts and messages, no Zenoh",
            "the same",
            f"{f['ratio_core_bare']:.2f}× ({f['core_steps_per_s']:,.0f} steps/s)",
            "–",
        ],
    ]


def _recorder_rows(r: Results) -> list[list[str]]:
    w, z = r["figures"]["writer"], r["figures"]["zenoh"]
    aim_w, aim_z, normal = w["aim_ratio_recorder_raw"], z["aim_times_normal"], z["normal_msg_per_s"]
    flat = [run for run in z["runs"] if run["target_msg_per_s"] is None]
    paced = [run for run in z["runs"] if run["target_msg_per_s"] is not None]
    rows = [
        [
            "recorder writer (no Zenoh)",
            "the bare mcap `Writer`, same messages, zstd, same chunk size",
            f"**{w['ratio_recorder_raw']:.2f}×** ({w['recorder_msg_per_s'] / 1e3:,.0f} k vs "
            f"{w['raw_msg_per_s'] / 1e3:,.0f} k msg/s; per run {_span(w['per_run_ratio_recorder_raw'], '.2f', '×')}; "
            f"medians of {w['runs']})",
            f"≥ {aim_w:.1f}×: {_met(w['ratio_recorder_raw'] >= aim_w)}",
        ]
    ]
    if paced:
        lost = sum(run["lost"] for run in paced)
        targets = ", ".join(f"{run['target_msg_per_s'] / 1e3:g} k" for run in paced)
        rows.append(
            [
                "recorder through Zenoh, paced",
                f"the stack's load, {normal:,.0f} msg/s",
                f"at {targets} msg/s ({z['seconds_per_rate']:g} s each): {lost} lost of "
                f"{sum(run['messages'] for run in paced):,}",
                "none lost: " + _met(lost == 0),
            ]
        )
    for run in flat:
        rows.append(
            [
                "recorder through Zenoh, flat out",
                f"the stack's load, {normal:,.0f} msg/s",
                f"{run['recorded_msg_per_s'] / 1e3:,.0f} k msg/s recorded ({run['times_normal']:.0f}× the stack's), "
                f"{run['lost']} lost of {run['messages']:,}; one run",
                f"≥ {aim_z:.0f}×, none lost: {_met(run['times_normal'] >= aim_z and run['lost'] == 0)}",
            ]
        )
    return rows


def render_services_speed(results: Loader) -> list[str]:
    """The speed table of docs/services.md: IK, sim and recorder beside their anchors."""
    rows: list[list[str]] = []
    sources = []
    for name, make in (("ik_service", _ik_rows), ("sim", _sim_rows), ("recorder", _recorder_rows)):
        r = _get(results, name)
        if r is None:
            rows.append([f"`python -m bench {name}`", "–", _missing(f"python -m bench {name}"), "–"])
        else:
            rows += make(r)
            sources.append(source(r))
    return [*_table(["what", "anchor", "result", "aim"], rows), "", *_sources(sources)]


def render_services_realtime(results: Loader) -> list[str]:
    """The real-time table of docs/services.md: the whole stack in true real time beside its anchors, each against
    its bar, then each process's CPU and each key's traffic."""
    r = _get(results, "realtime")
    if r is None:
        return [_missing("python -m bench realtime")]
    f = r["figures"]
    stack, ratios, bars, met = f["stack"], f["ratios"], f["bars"], f["met"]
    cpu, bare = stack["cpu_s_per_sim_s"], f["bare_physics_cpu_s_per_sim_s"]
    lat, chain = stack["latency_ms"], f["chain_rtt_ms"]
    quantiles = ", ".join(f"{q} {lat[q]:.1f} vs {chain[q]:.1f} ms" for q in ("p50", "p90", "max"))
    misses = stack["deadline_miss_fraction"]
    missed = "–" if misses is None else f"{100 * misses:.1f} %"
    rows = [
        [
            "real time",
            f"real-time factor **{stack['real_time_factor']:.2f}** ({stack['sim_s']:.1f} s of sim time in "
            f"{stack['wall_s']:.1f} s of wall time); {stack['deadline_misses']:,} of {stack['ticks']:,} ticks "
            f"without their leg command ({missed}){_acted_late(stack)}",
            f"factor ≥ {bars['real_time_factor']:.2f}, < {100 * bars['deadline_miss_fraction']:g} % of ticks "
            f"missed: {_met(met['real_time'])}",
        ],
        [
            "CPU of the whole stack / the bare physics",
            f"**{ratios['cpu_over_bare']:.2f}×** ({sum(cpu.values()):.2f} vs {bare:.2f} CPU s per sim s)",
            f"≤ {bars['cpu_over_bare']:.1f}×: {_met(met['cpu'])}",
        ],
        *(
            [
                [
                    "CPU of a Python process that Zenoh wakes every tick, doing no work (the bare chain's echoes)",
                    f"{f['chain_hop_cpu_s_per_s']:.3f} CPU s per s: the floor under each process of the stack that a "
                    "250 Hz stream wakes",
                    "–",
                ]
            ]
            if "chain_hop_cpu_s_per_s" in f
            else []
        ),
        [
            "CPU of gait + IK / the bare physics",
            f"**{ratios['control_over_bare']:.2f}×**",
            f"≤ {bars['control_over_bare']:.1f}×: {_met(met['control'])}",
        ],
        [
            "sense → act latency / the bare chain's round trip",
            f"p99 **{ratios['latency_p99_over_chain']:.2f}×** ({lat['p99']:.1f} vs {chain['p99']:.1f} ms); {quantiles}",
            f"≤ {bars['latency_p99_over_chain']:.1f}× and ≤ {bars['latency_p99_ms']:g} ms: {_met(met['latency'])}",
        ],
    ]
    total = sum(cpu.values())
    processes = [
        [name, f"{value:.3f}", f"{100 * value / total:.0f} %"]
        for name, value in sorted(cpu.items(), key=lambda kv: -kv[1])
    ]
    keys = [
        [f"`{key}`", f"{rate['msg_per_s']:,.1f}", f"{rate['kB_per_s']:,.1f}"] for key, rate in stack["keys"].items()
    ]
    runs = f.get("runs", [])
    repeated = []
    if len(runs) > 1:
        shares = ", ".join(f"{100 * (one['deadline_miss_fraction'] or 0.0):.1f} %" for one in runs)
        factors = ", ".join(f"{one['real_time_factor']:.3f}" for one in runs)
        p99s = ", ".join(f"{one['latency_p99_ms']:.1f} ms" for one in runs)
        repeated = [
            f"The median of {len(runs)} runs, one after another, by the share of ticks missed. Each run's share, in "
            f"order: {shares}; real-time factors {factors}; sense → act p99 {p99s}.",
            "",
        ]
    return [
        *_table(["what", "result", "bar"], rows),
        "",
        *repeated,
        *_table(["process", "CPU s per sim s", "share of the stack's CPU"], processes),
        "",
        *_table(["key (as recorded)", "messages/s (wall clock)", "kB/s"], keys),
        "",
        *_sources([source(r)]),
    ]


# --- live.md: what watching costs -------------------------------------------------------------------------


def render_live_cost(results: Loader) -> list[str]:
    """The cost table of docs/live.md: the walk's CPU with the bridge and the console watched, against the same
    walk without them, each process's median, and the added fraction against its bar."""
    r = _get(results, "live")
    if r is None:
        return [_missing("python -m bench live")]
    f = r["figures"]
    anchor, live = f["median"]["anchor"], f["median"]["live"]
    rows = [
        [
            name,
            "–" if name not in anchor["cpu_s_per_sim_s"] else f"{anchor['cpu_s_per_sim_s'][name]:.3f}",
            f"{value:.3f}",
        ]
        for name, value in sorted(live["cpu_s_per_sim_s"].items(), key=lambda kv: -kv[1])
    ]
    rows.append(["**all**", f"**{anchor['total_cpu_s_per_sim_s']:.3f}**", f"**{live['total_cpu_s_per_sim_s']:.3f}**"])
    rows.append(["real-time factor", f"{anchor['real_time_factor']:.2f}", f"{live['real_time_factor']:.2f}"])
    paired = _span([100 * x for x in f["added_fraction_paired"]], ".1f", " %")
    verdict = [
        f"Added by the bridge and the console, watched: **{100 * f['added_fraction']:.1f} %** of the walk's CPU "
        f"(medians of {f['repeats']} windows each; each repeat's pair: {paired}); "
        f"the two servers' own CPU is {100 * f['servers_over_anchor']:.1f} % of it, and the stack's processes "
        f"{100 * (f['added_fraction'] - f['servers_over_anchor']):+.1f} %. "
        f"Bar: ≤ {100 * f['bar_added_fraction']:.0f} %: {_met(f['met'])}.",
    ]
    header = ["process", "the walk alone (CPU s per sim s, median)", "bridge and console watched"]
    return [*_table(header, rows), "", *verdict, "", *_sources([source(r)])]


# --- walking.md: the acceptance scenarios -----------------------------------------------------------------


def _pass(runs: list[Results]) -> str:
    passed = sum(run["pass"] for run in runs)
    word = "pass" if passed == len(runs) else "FAIL" if passed == 0 else "partly"
    return f"**{word}** {passed}/{len(runs)}"


def _attitude(ss: list[Results]) -> str:
    roll = _span((_deg(s["max_roll_rad"]) for s in ss), ".1f", "°")
    pitch = _span((_deg(s["max_pitch_rad"]) for s in ss), ".1f", "°")
    return f"roll {roll}, pitch {pitch}"


def _trot_figures(ss: list[Results]) -> list[str]:
    speed = _span((s["mean_speed_m_s"] for s in ss), ".3f", " m/s")
    bl = _span((s["mean_speed_body_lengths_s"] for s in ss), ".2f")
    drift = _span(((s["lateral_drift_fraction"] or math.nan) * 100 for s in ss), ".1f", " %")
    return [f"{speed} ({bl} body lengths/s)", f"drift {drift}", _attitude(ss)]


def _crawl_figures(ss: list[Results]) -> list[str]:
    speed = _span((s["mean_speed_m_s"] for s in ss), ".3f", " m/s")
    feet = _span((s["min_feet_down"] for s in ss), "d")
    under = _span((s["under_three_feet_s"] for s in ss), ".3f", " s")
    margin = _span(((s["min_stability_margin_m"] or math.nan) * 1e3 for s in ss), ".1f", " mm")
    return [speed, f"fewest feet down {feet} (under three for {under})", f"margin {margin}", _attitude(ss)]


def _turn_figures(ss: list[Results]) -> list[str]:
    path = _span((s["path_length_m"] / s["duration_s"] for s in ss if s["duration_s"]), ".3f", " m/s")
    return [f"yaw rate {_span((s['mean_yaw_rate_rad_s'] for s in ss), '.2f', ' rad/s')}", f"along its path {path}"]


def _terrain_figures(ss: list[Results]) -> list[str]:
    distance = _span((s["distance_m"] for s in ss), ".2f", " m")
    drift = _span((s["lateral_drift_m"] for s in ss), "+.2f", " m")
    return [distance, f"drift {drift}", _attitude(ss)]


def _pattern_figures(ss: list[Results]) -> list[str]:
    speed = _span((s["mean_speed_m_s"] for s in ss), ".3f", " m/s")
    planned = GAITS[ss[0]["gait"]].period_s
    cycle = _span((s["period_s"] for s in ss), ".3f", f" s (planned {planned:g})")
    worst = _span((max(s["offset_errors_cycles"].values(), default=math.nan) for s in ss), ".3f")
    heading = _span((abs(s["heading_error_rad"]) for s in ss), ".2f", " rad")
    drift = _span((s["lateral_drift_m"] for s in ss), "+.2f", " m")
    return [f"cycle {cycle}", f"offsets within {worst} cycle", speed, f"drift {drift}", f"heading off {heading}"]


FIGURES_BY_SCENARIO: dict[str, Callable[[list[Results]], list[str]]] = {
    "trot_flat": _trot_figures,
    "trot_fast": _trot_figures,
    "crawl_flat": _crawl_figures,
    "trot_turn": _turn_figures,
    "trot_slope10": _terrain_figures,
    "trot_steps2cm": _terrain_figures,
    "trot_rough1cm": _terrain_figures,
}
"""What each scenario's cell shows: the figures its check is about; the footfall patterns by default."""


def _acted_late(stack: Results) -> str:
    """The share of ticks whose answer came after their physics had started, where the results have it."""
    late = stack.get("acted_next_tick_fraction")
    return "" if late is None else f"; the answer acting a tick late in {100 * late:.1f} %"


def _walk_cell(name: str, runs: list[Results]) -> str:
    """One scenario's runs: pass count, then the figures its check is about (ranges over the runs)."""
    ss = [run["summary"] for run in runs]
    figures = FIGURES_BY_SCENARIO.get(name, _pattern_figures)(ss)
    paced = [s["pacing"] for s in ss if s.get("pacing")]
    if paced:
        misses = _span((100 * p["deadline_misses"] / max(p["ticks"], 1) for p in paced), ".0f", " %")
        p99 = _span((p["latency_p99_ms"] for p in paced), ".0f", " ms")
        rtf = _span((p["real_time_factor"] for p in paced), ".2f")
        late = ""
        if all("acted_next_tick" in p for p in paced) and any(p["real_time"] for p in paced):
            acted = _span((100 * p["acted_next_tick"] / max(p["ticks"], 1) for p in paced), ".0f", " %")
            late = f", answers acting a tick late {acted} of ticks"
        figures.append(f"late leg commands {misses} of ticks{late}, latency p99 {p99}, real-time factor {rtf}")
    falls = [s["fall_time_s"] for s in ss if s["fell"]]
    if falls:
        figures.append(f"fell at {_span(falls, '.1f', ' s')}")
    failures = sorted({LONG_FLOAT.sub(lambda m: f"{float(m.group()):.3g}", f) for run in runs for f in run["failures"]})
    failed = f"; failed: {'; '.join(failures)}" if failures else ""
    return f"{_pass(runs)}: " + ", ".join(figures) + failed


def _scenario_label(name: str, sc: Results) -> str:
    turn = f", {sc['yaw_rate_rad_s']:g} rad/s" if sc["yaw_rate_rad_s"] else ""
    terrain = "" if sc["terrain"] == "flat" else f", `{sc['terrain']}`"
    return f"`{name}`: {sc['gait']} {sc['speed_m_s']:g} m/s{turn}, {sc['duration_s']:g} s{terrain}"


def _runs_by_scenario(r: Results | None) -> dict[str, list[Results]]:
    out: dict[str, list[Results]] = {}
    for run in [] if r is None else r["figures"]["runs"]:
        out.setdefault(run["scenario"], []).append(run)
    return out


def _walk_header(r: Results | None, what: str) -> str:
    if r is None:
        return what
    f = r["figures"]
    if f["stack"]:
        paced = "lock-step" if r["pacing"]["lockstep"] else "true real time"
        return f"{what}, {paced}, {f['repeats']} run{'s' if f['repeats'] > 1 else ''} each"
    starts = ", ".join(f"{s:g}" for s in f["starts_s"])
    return f"{what}, start{'s' if len(f['starts_s']) > 1 else ''} {starts} s"


WALK_COLUMNS = (
    ("walk", "in process, lock-step", "python -m bench walk", True),
    ("walk_stack", "through the stack (`mulebot walk`)", "python -m bench walk --stack", True),
    ("walk_stack_sync", "through the stack with `--sync-wait-ms`", "python -m bench walk --stack --sync-wait-ms MS "
     "--results bench/results/walk_stack_sync.json", False),
)  # fmt: skip
"""The walking table's columns: results name, heading, the command that makes it, and whether the column is
shown (saying how to fill it) while its file is missing."""


def render_walking_results(results: Loader) -> list[str]:
    """The acceptance table of docs/walking.md: each scenario in process and through the stack."""
    columns = [(name, _get(results, name), what, command, always) for name, what, command, always in WALK_COLUMNS]
    columns = [c for c in columns if c[1] is not None or c[4]]
    scenarios: dict[str, Results] = {}
    for _, r, *_rest in columns:
        if r is not None:
            scenarios.update(r["figures"]["scenarios"])
    if not scenarios:
        return [_missing("python -m bench walk")]
    header = ["scenario (bench name: gait, command)", "bar", *(_walk_header(r, what) for _, r, what, _, _ in columns)]
    rows = []
    for name, sc in scenarios.items():
        cells = []
        for _, r, _, command, _ in columns:
            runs = _runs_by_scenario(r)
            cells.append(_walk_cell(name, runs[name]) if name in runs else _missing(f"{command} --only {name}"))
        rows.append([_scenario_label(name, sc), sc["bar"], *cells])
    sources = [source(r) if r is not None else f"{what}: {_missing(command)}" for _, r, what, command, _ in columns]
    return [*_table(header, rows), "", *_sources(sources)]


# --- arms.md: the delivery trials and the payload ride -----------------------------------------------------


def _mm(m: float | None) -> str:
    return "–" if m is None else f"{m * 1e3:.1f} mm"


DELIVER_VARIANTS = (
    "deliver",
    "deliver_stack",
    "deliver_trot",
    "deliver_constraint",
    "deliver_none",
    "deliver_first10",
)
"""The delivery results files, the plain one first; a variant's row appears once its file exists."""


def _through_stack(figures: dict[str, Any]) -> str:
    factor = figures.get("real_time_factor_median")
    return "through the stack, real time" + ("" if factor is None else f", real-time factor {factor:.2f}")


def render_arms_deliver(results: Loader) -> list[str]:
    """The delivery table of docs/arms.md, one row per results file, then the per-seed errors of the first."""
    rows, sources, failed = [], [], []
    first: Results | None = None
    for name in DELIVER_VARIANTS:
        r = _get(results, name)
        if r is None:
            if name == "deliver":
                rows.append([_missing("python -m bench deliver --seeds 10"), "–", "–", "–", "–"])
            continue
        first = first or r
        f = r["figures"]
        n = len(f["seeds"])
        seeds = f"seeds {f['seeds'][0]}–{f['seeds'][-1]}" if n > 1 else f"seed {f['seeds'][0]}"
        missions = "walk skipped" if f["gait"] == "none" else f"**{f['missions']}/{n}**"
        how = "in process, lock-step" if r["pacing"]["lockstep"] else _through_stack(f)
        rows.append(
            [
                f"`{r['command']}` ({how}; {f['gait']}, {seeds})",
                f"{f['grasps_lifted']}/{f['grasps_attempted']}",
                f"{f['platform_within_3cm_upright']}/{n} (median {_mm(f['platform_error_median_m'])}, "
                f"max {_mm(f['platform_error_max_m'])})",
                f"{f['doorstep_within_3cm_upright']}/{n} (median {_mm(f['doorstep_error_median_m'])}, "
                f"max {_mm(f['doorstep_error_max_m'])})",
                missions,
            ]
        )
        sources.append(source(r))
        failed.extend(_failed_missions(r))
    header = ["command", "grasps lifted clear", "platform ≤ 3 cm, upright", "doorstep ≤ 3 cm, upright", "missions"]
    lines = [*_table(header, rows), ""]
    if first is not None:
        lines += _per_seed(first)
    if failed:
        header = ["failed mission", "stage", "its message", "real-time factor"]
        lines += ["Each failed mission:", "", *_table(header, failed), ""]
    return lines + _sources(sources)


def _per_seed(first: Results) -> list[str]:
    """The per-seed errors, centring and times of one delivery results file."""
    per_seed = []
    for s in first["figures"]["per_seed"]:
        stages = {st["stage"]: st for st in s["stages"]}
        walk = stages.get("walk", {})
        down = stages.get("set_down", {})
        per_seed.append(
            [
                str(s["seed"]),
                _mm(stages.get("place_on_platform", {}).get("error_m")),
                _mm(down.get("error_m")),
                f"{_deg(s['parcel_final']['tilt_rad']):.1f}°" if "parcel_final" in s else "–",
                _mm(down.get("carried_y_m")),
                f"{_mm(down.get('centre_goal_y_m'))} → {_mm(down.get('centred_y_m'))}",
                f"{walk.get('duration_s', math.nan):.1f} s",
                f"{sum(st['duration_s'] for st in s['stages']):.1f} s",
                f"{s['wall_s']:.1f} s",
                "ok" if s["success"] else next((st["stage"] for st in s["stages"] if not st["success"]), "failed"),
            ]
        )
    header = ["seed", "platform error", "doorstep error", "final tilt", "doorstep carry: y in the pads"]
    header += ["centring asked → reached (y)", "walk (sim)", "mission (sim)", "wall", "outcome"]
    return [f"Per seed, `{first['command']}`:", "", *_table(header, per_seed), ""]


def _failed_missions(r: Results) -> list[list[str]]:
    """A table row per failed seed of a delivery results file: the stage that failed, its message, the pacing."""
    rows = []
    for s in r["figures"]["per_seed"]:
        if s["success"]:
            continue
        stage = next((st for st in s["stages"] if not st["success"]), None)
        if stage is None:
            where, message = "–", f"status {s['status']}, no stage failed"
        else:
            where, message = f"`{stage['stage']}`", stage["message"] if "message" in stage else stage["error"]
        factor = "lock-step" if r["pacing"]["lockstep"] else f"{s['real_time_factor']:.2f}"
        rows.append([f"`{r['_name']}`, seed {s['seed']}", where, message, factor])
    return rows


def render_arms_payload(results: Loader) -> list[str]:
    """The payload ride of docs/arms.md."""
    r = _get(results, "payload")
    if r is None:
        return [_missing("python -m bench payload")]
    f = r["figures"]
    rows = [
        [
            f"{f['mass_kg']:g} kg, trot {f['speed_m_s']:g} m/s, {f['distance_target_m']:g} m",
            f"{f['covered_m']:.2f} m in {f['duration_s']:.1f} s ({f['mean_speed_m_s']:.3f} m/s)",
            f"{'fell' if f['fell'] else 'no fall'}, roll ≤ {_deg(f['max_roll_rad']):.1f}°, "
            f"pitch ≤ {_deg(f['max_pitch_rad']):.1f}°, drift {f['lateral_drift_m'] * 1e3:+.0f} mm",
            f"{f['max_slide_m'] * 1e3:.1f} mm of ±{f['tray_room_fore_aft_m'] * 1e3:.0f} mm",
            "stayed on the tray" if f["stayed_on_tray"] else "**fell off the tray**",
        ]
    ]
    header = ["ride", "covered", "robot", "parcel's largest slide on the tray", "parcel"]
    return [*_table(header, rows), "", *_sources([source(r)])]


# --- README.md: where it stands ---------------------------------------------------------------------------


def _walk_summary(r: Results | None, names: Sequence[str], key: str, fmt: str, unit: str) -> str:
    if r is None:
        return "not run"
    runs = [run for run in r["figures"]["runs"] if run["scenario"] in names]
    if not runs:
        return "not run"
    passed = sum(run["pass"] for run in runs)
    scale = 1e3 if unit == " mm" else 1.0
    values = ((run["summary"][key] or math.nan) * scale for run in runs)
    return f"{passed}/{len(runs)} pass, {_span(values, fmt, unit)}"


def _readme_ik_rows(ik: Results) -> list[list[str]]:
    rt, local = ik["figures"]["round_trip"], ik["figures"]["local"]
    big = max(ik["figures"]["batches"], key=lambda b: b["feet"])
    return [
        [
            "local leg IK",
            f"{local['leg_ik_per_call_median_s'] * 1e6:.1f} µs a call ({local['ratio_pybullet_local']:.0f}× "
            f"faster than pybullet's IK), {local['leg_ik_batch_per_s'] / 1e6:.1f} M/s batched",
            "[services.md](docs/services.md)",
        ],
        [
            "IK query round trip over Zenoh",
            f"{rt['ratio_ik_echo']:.2f}× a bare echo's (aim ≤ {rt['aim_ratio_ik_echo']:.2f}×: "
            f"{_met(rt['ratio_ik_echo'] <= rt['aim_ratio_ik_echo'])}; an echo that only validates the request: "
            f"{rt['ratio_validating_echo_echo']:.2f}×)",
            "[services.md](docs/services.md)",
        ],
        [
            f"batch IK through Zenoh, {big['feet']:,} feet",
            f"{big['wire_per_s'] / 1e3:,.0f} k leg solutions/s request → reply (aim ≥ "
            f"{big['aim_wire_per_s'] / 1e3:,.0f} k/s: {_met(big['wire_per_s'] >= big['aim_wire_per_s'])}); "
            f"{big['end_to_end_per_s'] / 1e3:,.0f} k/s end to end with the client's JSON",
            "[services.md](docs/services.md)",
        ],
    ]


def _readme_sim_row(sim: Results) -> list[str]:
    f = sim["figures"]
    aim = f["aim_ratio_service_bare"]
    return [
        "sim service vs bare pybullet",
        f"{f['ratio_service_bare']:.2f}× the bare step rate (aim ≥ {aim:.1f}×: {_met(f['ratio_service_bare'] >= aim)})",
        "[services.md](docs/services.md)",
    ]


def _readme_recorder_row(rec: Results) -> list[str]:
    w = rec["figures"]["writer"]
    flat = [run for run in rec["figures"]["zenoh"]["runs"] if run["target_msg_per_s"] is None]
    through = "".join(
        f"; {run['recorded_msg_per_s'] / 1e3:,.0f} k msg/s through Zenoh flat out, {run['lost']} lost "
        f"({run['times_normal']:.0f}× the stack's rate)"
        for run in flat
    )
    return [
        "recorder",
        f"{w['ratio_recorder_raw']:.2f}× the raw mcap writer{through}",
        "[services.md](docs/services.md)",
    ]


README_WALKS = (
    ("trot, flat, 60 s: speed", ("trot_flat",), "mean_speed_m_s", ".3f", " m/s"),
    ("trot commanded 0.45 m/s (aim 1.5 body lengths/s)", ("trot_fast",), "mean_speed_body_lengths_s", ".2f",
     " body lengths/s"),
    ("crawl: static margin (aim ≥ 10 mm)", ("crawl_flat",), "min_stability_margin_m", ".1f", " mm"),
    ("trot turning (aim ≥ 0.5 rad/s)", ("trot_turn",), "mean_yaw_rate_rad_s", ".2f", " rad/s"),
    ("trot up a 10° slope, 2 cm steps, ±1 cm rough: distance", ("trot_slope10", "trot_steps2cm", "trot_rough1cm"),
     "distance_m", ".2f", " m"),
    ("pace, bound, canter, gallop: speed", ("pace", "bound", "canter", "gallop"), "mean_speed_m_s", ".3f", " m/s"),
)  # fmt: skip
"""README's walking rows: label, scenarios, the summary figure shown, its format and unit."""


def _readme_walk_rows(walk: Results | None, stack: Results | None, synced: Results | None) -> list[list[str]]:
    rows = []
    for label, names, key, fmt, unit in README_WALKS:
        result = (
            f"in process (lock-step): {_walk_summary(walk, names, key, fmt, unit)}; "
            f"through the stack in real time: {_walk_summary(stack, names, key, fmt, unit)}"
        )
        if synced is not None:
            result += f"; through the stack with command sync: {_walk_summary(synced, names, key, fmt, unit)}"
        rows.append([label, result, "[walking.md](docs/walking.md)"])
    return rows


def _readme_deliver_row(deliver: Results, stack: Results | None) -> list[str]:
    def missions(r: Results) -> str:
        f = r["figures"]
        n = len(f["seeds"])
        return f"{f['missions']}/{n} missions, doorstep error ≤ {_mm(f['doorstep_error_max_m'])}"

    result = f"in process (lock-step): {missions(deliver)}"
    if stack is not None:
        result += f"; {_through_stack(stack['figures'])}: {missions(stack)}"
    return [f"delivery, {len(deliver['figures']['seeds'])} seeds", result, "[arms.md](docs/arms.md)"]


def _readme_payload_row(payload: Results) -> list[str]:
    f = payload["figures"]
    return [
        f"{f['mass_kg']:g} kg parcel on the platform, {f['distance_target_m']:g} m of trot",
        f"{'stays on' if f['stayed_on_tray'] else 'falls off'} (slides ≤ {f['max_slide_m'] * 1e3:.1f} mm of the "
        f"tray's ±{f['tray_room_fore_aft_m'] * 1e3:.0f} mm), {'fell' if f['fell'] else 'no fall'}",
        "[arms.md](docs/arms.md)",
    ]


def _readme_note(files: list[Results]) -> str:
    if not files:
        return _missing("python -m bench NAME")
    lockstep = ", ".join(f"`{r['_name']}`" for r in files if r["pacing"]["lockstep"]) or "none"
    loaded = ", ".join(f"`{r['_name']}`" for r in files if busy(r))
    busy_note = f"; run while the machine was busy (load average above its core count): {loaded}" if loaded else ""
    return (
        f"From `bench/results/` ({len(files)} files, each with its command, commit, UTC date and time, machine "
        f"and load averages); lock-step runs: {lockstep}{busy_note}."
    )


def render_readme_results(results: Loader) -> list[str]:
    """README's results table: one line per target, each from a results file (details in the docs)."""
    ik, sim, rec = _get(results, "ik_service"), _get(results, "sim"), _get(results, "recorder")
    walk, stack, synced = _get(results, "walk"), _get(results, "walk_stack"), _get(results, "walk_stack_sync")
    deliver, payload = _get(results, "deliver"), _get(results, "payload")
    deliver_stack = _get(results, "deliver_stack")
    rows: list[list[str]] = []
    rows += [] if ik is None else _readme_ik_rows(ik)
    rows += [] if sim is None else [_readme_sim_row(sim)]
    rows += [] if rec is None else [_readme_recorder_row(rec)]
    rows += _readme_walk_rows(walk, stack, synced)
    rows += [] if deliver is None else [_readme_deliver_row(deliver, deliver_stack)]
    rows += [] if payload is None else [_readme_payload_row(payload)]
    files = [r for r in (ik, sim, rec, walk, stack, synced, deliver, deliver_stack, payload) if r is not None]
    return [*_table(["what", "result", "details"], rows), "", _readme_note(files)]


# --- the docs and their regions ---------------------------------------------------------------------------

Renderer = Callable[[Loader], list[str]]
REGIONS: dict[str, dict[str, Renderer]] = {
    "docs/services.md": {"services-speed": render_services_speed, "services-realtime": render_services_realtime},
    "docs/walking.md": {"walking-results": render_walking_results},
    "docs/arms.md": {"arms-deliver": render_arms_deliver, "arms-payload": render_arms_payload},
    "docs/live.md": {"live-cost": render_live_cost},
    "README.md": {"readme-results": render_readme_results},
}
"""Each doc (path from the repository root) with its rendered regions."""


class MarkerError(ValueError):
    """A doc lacks a region's begin or end marker, or has it twice."""


def render_doc(text: str, regions: dict[str, Renderer], results: Loader) -> str:
    """``text`` with every region's lines between its markers replaced by what ``results`` render."""
    for region, render in regions.items():
        begin, end = BEGIN.format(region=region), END.format(region=region)
        if text.count(begin) != 1 or text.count(end) != 1:
            raise MarkerError(f"need one {begin!r} and one {end!r}")
        start, stop = text.index(begin) + len(begin), text.index(end)
        if stop < start:
            raise MarkerError(f"{end!r} comes before {begin!r}")
        text = text[:start] + "\n" + "\n".join(render(results)) + "\n" + text[stop:]
    return text


def stale_docs(root: Path = ROOT, directory: Path = RESULTS_DIR) -> list[str]:
    """The docs whose committed regions differ from what the results files render."""
    results = loader(directory)
    return [
        doc
        for doc, regions in REGIONS.items()
        if (root / doc).read_text("utf-8") != render_doc((root / doc).read_text("utf-8"), regions, results)
    ]


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite the regions (or, with ``--check``, report the stale docs and exit 1)."""
    parser = argparse.ArgumentParser(prog="python -m bench.render", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="change nothing; exit 1 if a doc is stale")
    args = parser.parse_args(argv)
    if args.check:
        stale = stale_docs()
        for doc in stale:
            print(f"{doc}: its result tables differ from bench/results; run python -m bench.render", file=sys.stderr)
        return 1 if stale else 0
    results = loader()
    for doc, regions in REGIONS.items():
        path = ROOT / doc
        text = path.read_text("utf-8")
        rendered = render_doc(text, regions, results)
        if rendered != text:
            path.write_text(rendered, "utf-8")
            print(f"rendered {doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
