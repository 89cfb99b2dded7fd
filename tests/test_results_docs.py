"""The docs' result tables are what ``bench/results/*.json`` render, and every results file says where it came from.

The same pattern as docs/keyexprs.md (tests/test_registry.py) and docs/robot.md (tests/test_urdf.py): a
committed doc that differs from its source fails, with the command that regenerates it.
"""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from bench import render
from bench.results import RESULTS_DIR, ROOT, load

REGENERATE = "python -m bench.render"
RESULTS = sorted(RESULTS_DIR.glob("*.json"))
BENCHES = {p.stem.removeprefix("bench_") for p in (ROOT / "bench").glob("bench_*.py")}


@pytest.mark.parametrize("doc", sorted(render.REGIONS))
def test_doc_tables_are_rendered_from_the_results(doc: str) -> None:
    """Each doc's rendered regions equal what the committed results files render."""
    text = (ROOT / doc).read_text("utf-8")
    assert text == render.render_doc(text, render.REGIONS[doc], render.loader()), f"{doc} is stale; run {REGENERATE}"


def test_a_changed_figure_makes_the_doc_stale(tmp_path: Path) -> None:
    """Editing a figure in a results file changes the rendered README, so the check above can fail."""
    shutil.copytree(RESULTS_DIR, tmp_path, dirs_exist_ok=True)
    path = tmp_path / "sim.json"
    data = json.loads(path.read_text("utf-8"))
    data["figures"]["ratio_service_bare"] = 0.123456
    path.write_text(json.dumps(data), "utf-8")
    text = (ROOT / "README.md").read_text("utf-8")
    rendered = render.render_doc(text, render.REGIONS["README.md"], render.loader(tmp_path))
    assert rendered != text
    assert "0.12× the bare step rate" in rendered


def test_a_missing_marker_is_an_error() -> None:
    """A doc without its region's markers is refused, not silently left as it is."""
    with pytest.raises(render.MarkerError):
        render.render_doc("# a doc\n", render.REGIONS["README.md"], render.loader())


def test_a_missing_results_file_says_which_command_makes_it(tmp_path: Path) -> None:
    """With no results file, a region names the bench to run instead of showing a number."""
    region = "services-speed"
    text = f"{render.BEGIN.format(region=region)}\nstale figure 9.87×\n{render.END.format(region=region)}\n"
    rendered = render.render_doc(text, {region: render.render_services_speed}, render.loader(tmp_path))
    assert "stale figure" not in rendered
    assert "run `python -m bench sim`" in rendered


@pytest.mark.parametrize("path", RESULTS, ids=[p.stem for p in RESULTS])
def test_a_source_line_names_no_commit_and_no_date(path: Path) -> None:
    """A table's source line gives the file, command, machine and pacing, and leaves the commit and date in the file."""
    data = load(path.stem, path.parent) | {"_name": path.stem}
    line = render.source(data)
    assert f"`bench/results/{path.stem}.json`" in line and f"`{data['command']}`" in line
    assert data["machine"]["cpu_model"] in line and data["machine"]["python"] in line
    assert data["commit"]["sha"][:7] not in line
    assert data["date_utc"][:10] not in line and data["date_utc"][11:16] not in line
    assert ("machine busy" in line) is render.busy(data)


def test_a_busy_machine_is_one_loaded_past_its_cores() -> None:
    """Busy means a 1-minute load average above the core count at the run's start or at its end."""
    machine = {"cpu_count": 2, "load_avg_1m": 1.0, "load_avg_1m_end": 2.0}
    assert not render.busy({"machine": machine})
    assert render.busy({"machine": machine | {"load_avg_1m_end": 2.5}})
    assert render.busy({"machine": machine | {"load_avg_1m": 9.7}})


def test_a_missing_realtime_file_says_which_command_makes_it(tmp_path: Path) -> None:
    """Without bench/results/realtime.json the real-time region names its bench instead of showing a number."""
    assert render.render_services_realtime(render.loader(tmp_path)) == [
        "_not measured: run `python -m bench realtime`_"
    ]


def test_the_results_files_exist() -> None:
    """Every bench the docs render from has its committed results file."""
    names = {p.stem for p in RESULTS}
    assert {"ik_service", "sim", "recorder", "payload", "deliver", "walk"} <= names


@pytest.mark.parametrize("path", RESULTS, ids=[p.stem for p in RESULTS])
def test_a_results_file_names_its_commit_machine_date_and_command(path: Path) -> None:
    """Each results file carries the commit, whether the tree was dirty, the machine, the UTC date and the command."""
    data = json.loads(path.read_text("utf-8"))
    assert re.fullmatch(r"[0-9a-f]{40}", data["commit"]["sha"])
    assert isinstance(data["commit"]["dirty"], bool)
    assert data["commit"]["dirty"] == bool(data["commit"]["dirty_paths"])
    machine = data["machine"]
    assert machine["cpu_count"] >= 1 and machine["cpu_model"] and machine["python"] and machine["platform"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", data["date_utc"])
    assert data["command"].startswith(f"python -m bench {data['bench']}")
    assert data["bench"] in BENCHES
    assert isinstance(data["pacing"]["lockstep"], bool) and data["pacing"]["mode"]
    assert data["figures"]


@pytest.mark.parametrize("name", ["walk", "payload", "deliver"])
def test_the_in_process_runs_are_labelled_lock_step(name: str) -> None:
    """The in-process chain steps the sim only once the controller answered: its results say lock-step."""
    data = json.loads((RESULTS_DIR / f"{name}.json").read_text("utf-8"))
    assert data["pacing"]["lockstep"] is True


def test_a_stack_walk_is_labelled_by_how_the_sim_waited() -> None:
    """Through the stack the sim is lock-step exactly when --sync-wait-ms > 0 let it wait for its controller."""
    stack = sorted(RESULTS_DIR.glob("walk_stack*.json"))
    assert stack, "no walk_stack*.json: run python -m bench walk --stack"
    for path in stack:
        data = json.loads(path.read_text("utf-8"))
        wait = re.search(r"--sync-wait-ms[ =]([0-9.]+)", data["command"])
        assert data["figures"]["stack"] is True
        assert data["pacing"]["lockstep"] is (wait is not None and float(wait.group(1)) > 0.0), path.name
