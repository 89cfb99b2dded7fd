"""Each service process takes the CPU priority the catalog gives it: the control loop's processes keep the
default, the observers yield theirs, so a state's answer is not queued behind the processes it also wakes.
Real processes on a real router; the niceness is the kernel's, read from ``/proc``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from mulebot.schemas.catalog import SERVICE_BY_NAME
from tests.zenoh_fixtures import TokenWatch, service_process

pytestmark = pytest.mark.integration
MAX_NICENESS = 19
"""The kernel's cap: a process niced beyond it runs at it."""


def _niceness(pid: int) -> int:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[16])  # the stat file's 19th field, counted after the pid and the command


@pytest.mark.parametrize("name", ["ik", "fk"])
def test_a_service_runs_at_its_catalogued_priority(name: str, router: str, tokens: TokenWatch) -> None:
    """IK (the control loop's) keeps this process's niceness; FK (an observer) runs that much nicer."""
    with service_process(name, router, tokens) as process:
        assert _niceness(process.pid) == min(MAX_NICENESS, os.nice(0) + SERVICE_BY_NAME[name].niceness)
    assert SERVICE_BY_NAME["ik"].niceness == 0 < SERVICE_BY_NAME["fk"].niceness
