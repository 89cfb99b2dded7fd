"""The package's shape: one top-level import package in the wheel, and import-linter's layer contracts
(``.importlinter``), which pass on this tree and fail on a copy whose gait core imports the sim."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.zenoh_fixtures import REPO

LINT_IMPORTS = Path(sys.executable).parent / "lint-imports"


def _lint(root: Path) -> subprocess.CompletedProcess[str]:
    command = [str(LINT_IMPORTS), "--config", str(REPO / ".importlinter"), "--no-cache"]
    env = {"PATH": str(LINT_IMPORTS.parent), "PYTHONPATH": str(root)}
    return subprocess.run(command, cwd=root, env=env, capture_output=True, text=True, timeout=300)


def _copy_package(tmp_path: Path) -> Path:
    """The ``mulebot`` package as the wheel lays it out (links followed), without byte code."""
    shutil.copytree(REPO / "mulebot", tmp_path / "mulebot", ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def test_the_layer_contracts_hold() -> None:
    """Every contract is kept on the tree as it is."""
    done = _lint(REPO)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "0 broken" in done.stdout


def test_a_gait_core_that_imports_the_sim_breaks_them(tmp_path: Path) -> None:
    """One added line, ``import mulebot.sim.world`` in the gait planner, breaks the contracts that keep the
    cores pure and the sim behind the bus."""
    root = _copy_package(tmp_path)
    planner = root / "mulebot" / "services" / "gait" / "planner.py"
    planner.write_text(planner.read_text() + "\nimport mulebot.sim.world  # noqa: E402\n")
    done = _lint(root)
    assert done.returncode != 0
    assert "No service but the sim node imports the sim core" in done.stdout
    assert "mulebot.services.gait.planner -> mulebot.sim.world" in done.stdout


@pytest.mark.slow  # the build itself takes a while
def test_the_wheel_installs_only_the_mulebot_package(tmp_path: Path) -> None:
    """``pip wheel .``: every file of the wheel is under ``mulebot/`` or its dist-info, URDF and JSON Schemas
    included."""
    tracked = subprocess.run(["git", "ls-files"], cwd=REPO, check=True, capture_output=True, text=True).stdout
    source = tmp_path / "src"
    for name in tracked.split():  # a clean checkout's files, so the build leaves this one untouched
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        if (REPO / name).is_symlink():
            (source / name).symlink_to((REPO / name).readlink())
        else:
            shutil.copy2(REPO / name, source / name)
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(tmp_path), str(source)]
    subprocess.run(command, check=True, capture_output=True, timeout=600)
    (wheel,) = tmp_path.glob("mulebot-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert {name.split("/")[0] for name in names} == {"mulebot", wheel.name.split("-py3")[0] + ".dist-info"}
    assert "mulebot/robot/mulebot.urdf" in names and "mulebot/sim/world.py" in names
    assert any(name.startswith("mulebot/schemas/foxglove_jsonschema/") for name in names)


def test_nothing_imports_a_folder_by_its_bare_name() -> None:
    """Every import of the project's code goes through ``mulebot.``: the bare top-level names are not installed."""
    tracked = subprocess.run(["git", "ls-files", "*.py"], cwd=REPO, check=True, capture_output=True, text=True).stdout
    bare = {"robot", "schemas", "services", "sim"}
    found = []
    for name in tracked.split():
        for node in ast.walk(ast.parse((REPO / name).read_text(), name)):
            modules = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules = [node.module]
            found += [f"{name}:{getattr(node, 'lineno', 0)} {m}" for m in modules if m.split(".")[0] in bare]
    assert found == []
