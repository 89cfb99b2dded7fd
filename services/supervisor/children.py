"""Child processes of the supervisor: start one service, and stop them all by pid (TERM, then KILL)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from mulebot.schemas.catalog import SUPERVISOR_PID_ENV
from mulebot.services.supervisor.catalog import ServiceEntry
from mulebot.services.supervisor.policy import ChildState, ChildStatus

STOP_GRACE_S = 5.0
"""How long a child may take to exit after SIGTERM before it gets SIGKILL."""

_ROOT = str(Path(__file__).resolve().parents[2])  # the directory holding the services package


def child_env() -> dict[str, str]:
    """The supervisor's environment with the packages' root first on PYTHONPATH, and its pid, so that each child
    stops when the supervisor dies (:data:`~mulebot.schemas.catalog.SUPERVISOR_PID_ENV`)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (_ROOT, env.get("PYTHONPATH", "")) if p)
    env[SUPERVISOR_PID_ENV] = str(os.getpid())
    return env


class Child:
    """One supervised service process and its status."""

    def __init__(self, entry: ServiceEntry, flags: list[str]) -> None:
        self.entry = entry
        self.command = [sys.executable, "-m", entry.module, *flags, *entry.extra_args]
        self.status = ChildStatus(entry.name)
        self.process: subprocess.Popen[bytes] | None = None

    def start(self, now_s: float) -> None:
        """Start (or restart) the process; stderr and stdout are the supervisor's."""
        self.process = subprocess.Popen(self.command, env=child_env(), stdin=subprocess.DEVNULL)
        self.status.started(self.process.pid, now_s)

    def exit_code(self) -> int | None:
        """The exit code if the process has ended since it was started, else None."""
        if self.process is None or self.status.state in (ChildState.BACKOFF, ChildState.STOPPED):
            return None
        return self.process.poll()


def stop_process(process: subprocess.Popen[bytes], grace_s: float = STOP_GRACE_S) -> int:
    """SIGTERM ``process`` by its pid, SIGKILL it after ``grace_s``; its exit code."""
    if process.poll() is None:
        os.kill(process.pid, signal.SIGTERM)
        try:
            return process.wait(grace_s)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
    return process.wait()


def stop_all(children: list[Child], grace_s: float = STOP_GRACE_S) -> None:
    """SIGTERM every running child by pid, wait up to ``grace_s`` in total, then SIGKILL the rest."""
    running = [c.process for c in children if c.process is not None and c.process.poll() is None]
    for process in running:
        os.kill(process.pid, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    for process in running:
        try:
            process.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
            process.wait()
    for child in children:
        child.status.state = ChildState.STOPPED
