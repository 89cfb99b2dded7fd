"""Smoke runs of the documented non-service commands, as a user types them."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from mulebot.apps import stack_walk
from mulebot.cli import COMMANDS


def _mulebot(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "mulebot.cli", *args], capture_output=True, text=True, timeout=300)


def test_help_lists_every_command() -> None:
    """`mulebot --help` names every subcommand and exits 0."""
    result = _mulebot("--help")
    assert result.returncode == 0
    for name in COMMANDS:
        assert name in result.stdout


def test_every_command_module_exists() -> None:
    """Every subcommand listed by --help has a module with configure() and run(): no stubs."""
    import importlib

    for name, (module_name, _) in COMMANDS.items():
        module = importlib.import_module(module_name)
        assert callable(module.configure) and callable(module.run), name


@pytest.mark.sim
def test_validate_json_meets_tolerance() -> None:
    """`mulebot validate --json` reports FK and IK errors below 1e-9 m and exits 0."""
    result = _mulebot("validate", "--random", "200", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["max_fk_error_m"] <= 1e-9
    assert summary["max_ik_error_m"] <= 1e-9
    assert len(summary["report_cases"]) == 8 * 4 + 2


@pytest.mark.sim
def test_validate_table_shows_largest_errors() -> None:
    """`mulebot validate` prints a table per limb and the largest errors."""
    result = _mulebot("validate", "--random", "20")
    assert result.returncode == 0, result.stderr
    assert "== left_front ==" in result.stdout and "== right_arm ==" in result.stdout
    assert "Largest errors" in result.stdout
    assert "pybullet build time" not in result.stdout


def test_schemas_export(tmp_path: Path) -> None:
    """`mulebot schemas DIR` writes one JSON Schema per message, each valid JSON."""
    result = _mulebot("schemas", str(tmp_path))
    assert result.returncode == 0, result.stderr
    files = sorted(tmp_path.glob("*.json"))
    assert len(files) >= 20
    for path in files:
        json.loads(path.read_text())


def test_crawl_is_another_name_for_the_reports_walk() -> None:
    """`mulebot walk --gait crawl` walks the report's walk gait; an unknown gait is a usage error."""
    parser = argparse.ArgumentParser()
    stack_walk.configure(parser)
    assert parser.parse_args(["--gait", "crawl"]).gait == "walk"
    assert parser.parse_args(["--gait", "walk"]).gait == "walk"
    with pytest.raises(SystemExit):
        parser.parse_args(["--gait", "run"])
