"""The lifecycle of a service: session, setup, liveliness token, wait for stop, clean close.

A node builds a :class:`Service` from its flags (its name, setup and whether it follows the sim clock);
``python -m`` runs it with :meth:`Service.run`, and a test runs the very same in-process with
:meth:`Service.started`.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import queue
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass
from types import FrameType

import zenoh

from mulebot import __version__
from mulebot.bus.config import open_session
from mulebot.bus.context import JSON, ServiceContext
from mulebot.bus.log import ServiceLogger
from mulebot.bus.priority import Priority, take_priority
from mulebot.schemas.catalog import SERVICE_BY_NAME, SUPERVISOR_PID_ENV
from mulebot.schemas.health import ServiceHealth, ServiceName
from mulebot.schemas.registry import ALIVE

Setup = Callable[[ServiceContext], None]


def _declare_alive(ctx: ServiceContext) -> None:
    """Declare the liveliness token ``mulebot/<robot>/alive/<service>`` and a queryable answering ServiceHealth."""
    key = ctx.key(ALIVE, service=ctx.service)
    fields = {"service": ctx.service, "robot": ctx.robot, "pid": os.getpid(), "started_ns": time.time_ns()}
    health = ServiceHealth.model_validate({**fields, "version": __version__}).model_dump_json()

    def on_query(query: zenoh.Query) -> None:
        query.reply(key, health, encoding=JSON)

    ctx.declare_queryable(key, on_query)
    ctx.declare_token(key)


@contextmanager
def started_service(
    name: str, args: argparse.Namespace, setup: Setup, *, follow_clock: bool = True, log: ServiceLogger | None = None
) -> Iterator[ServiceContext]:
    """A running service: session open, ``setup(ctx)`` done, liveliness token declared; all undone on exit.

    ``follow_clock`` subscribes the sim clock first so that ``ctx.now_ns()`` follows it (the sim passes False).
    ``log`` defaults to a new JSON-lines logger on stderr, closed on exit.
    """
    own_log = log is None
    logger = ServiceLogger(name, args.robot, args.log_level) if log is None else log
    try:
        with open_session(args) as session:
            ctx = ServiceContext(session, name, args.robot, logger)
            try:
                if follow_clock:
                    ctx.follow_sim_clock()
                setup(ctx)
                _declare_alive(ctx)
                logger.info("ready", pid=os.getpid())
                yield ctx
            finally:
                ctx.stop.set()
                ctx.close()
    finally:
        if own_log:
            logger.close()


STOP_POLL_S = 0.5
"""How often a process waiting to be stopped looks at its signals (see :func:`wait_for_stop`)."""


STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class SignalStop:
    """Calls ``on_stop(signum)`` for each of ``signals``, on a thread of its own, until :meth:`restore`.

    Python runs a signal handler on the main thread between two of its bytecodes, and that may be inside the
    lock of the very Event the handler would set: ``Event.wait`` holds its lock while it looks at the flag, so an
    ``Event.set()`` in the handler then waits for itself, and the process never stops (a killed supervisor's
    child did). The handler here only puts the signal's number in a ``queue.SimpleQueue``, whose put is
    reentrant, and the thread does the rest. After :meth:`restore` the thread stays blocked on the empty queue, a
    daemon never woken again: woken at the process's exit, it would race the interpreter's shutdown (glibc
    aborted a replay that way, "exception not rethrown").
    """

    def __init__(self, on_stop: Callable[[int], None], signals: tuple[signal.Signals, ...] = STOP_SIGNALS) -> None:
        self._on_stop = on_stop
        self._queue: queue.SimpleQueue[int] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="signal-stop", daemon=True)
        self._thread.start()
        self._previous = {s: signal.signal(s, self._handle) for s in signals}

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        self._queue.put_nowait(signum)

    def _run(self) -> None:
        while True:
            self._on_stop(self._queue.get())

    def restore(self) -> None:
        """Put the previous handlers back."""
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)


def wait_for_stop(stop: threading.Event) -> None:
    """Return once ``stop`` is set, waking every :data:`STOP_POLL_S`. The kernel may deliver SIGTERM to any
    thread, most often one of Zenoh's; Python's handler then only marks it pending, and the main thread runs it
    when it next runs Python. Blocked in a wait without a timeout it never does, and the process outlives a
    killed supervisor."""
    while not stop.wait(STOP_POLL_S):
        pass


CLEANUP_S = 5.0
"""How long a stopping process may take to close its servers and session (within compose's grace period)."""


def bound_cleanup(log: ServiceLogger, exit_code: int) -> None:
    """Once stopped, give the cleanup that follows :data:`CLEANUP_S`: then end the process with ``exit_code``,
    logged, whatever is still closing (a server or a session waiting on a peer that is itself going away), so
    that a stop never ends in a kill after the grace period."""

    def give_up() -> None:
        log.warning("cleanup did not finish: exiting without it", after_s=CLEANUP_S)
        os._exit(exit_code)

    timer = threading.Timer(CLEANUP_S, give_up)
    timer.daemon = True
    timer.start()


PR_SET_PDEATHSIG = 1
"""Linux's ``prctl`` option: the signal this process gets when its parent dies."""


def _stop_with_supervisor() -> None:
    """Under ``mulebot up`` (its pid in :data:`SUPERVISOR_PID_ENV`), have the kernel send this process SIGTERM
    when the supervisor dies, and stop now if it already has (it did before the ``prctl``): a killed supervisor
    leaves no service running. Linux only; elsewhere the supervisor's own stop is all there is."""
    supervisor = os.environ.get(SUPERVISOR_PID_ENV)
    if not supervisor or not sys.platform.startswith("linux"):
        return
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    if str(os.getppid()) != supervisor:
        os.kill(os.getpid(), signal.SIGTERM)


def run_service(
    name: str, args: argparse.Namespace, setup: Setup, *, follow_clock: bool = True, priority: Priority | None = None
) -> int:
    """Run service ``name`` until SIGINT or SIGTERM (or ``ctx.shutdown``); return its exit code. The cleanup after
    the stop is bounded (:func:`bound_cleanup`): a session closing towards peers that are themselves going away
    (a killed supervisor's router and siblings) must not keep the process alive.

    Any exception in opening the session or in ``setup`` is logged and gives exit code 1. ``priority`` is what
    the process took at start (:func:`mulebot.bus.priority.take_priority`), logged once; a refused real-time
    policy is a warning.
    """
    stop_requested: list[int] = []
    contexts: list[ServiceContext] = []

    def on_signal(signum: int) -> None:
        stop_requested.append(signum)
        for ctx in contexts:
            ctx.stop.set()

    signals = SignalStop(on_signal)
    _stop_with_supervisor()
    log = ServiceLogger(name, args.robot, args.log_level)
    if priority is not None and priority.refused:
        log.warning("real-time policy refused: running under the normal one", asked_priority=priority.asked,
                    reason=priority.refused, niceness=priority.niceness)  # fmt: skip
    elif priority is not None:
        log.info("cpu priority", policy=priority.policy, niceness=priority.niceness)
    try:
        with started_service(name, args, setup, follow_clock=follow_clock, log=log) as ctx:
            contexts.append(ctx)
            if stop_requested:
                ctx.stop.set()
            wait_for_stop(ctx.stop)
            log.info("stopping", signal=stop_requested[0] if stop_requested else None, exit_code=ctx.exit_code)
            bound_cleanup(log, ctx.exit_code)
            return ctx.exit_code
    except Exception as exc:
        log.exception("service failed", error=getattr(exc, "code", type(exc).__name__))
        return 1
    finally:
        signals.restore()
        log.close()


@dataclass(frozen=True)
class Service:
    """A service as its node builds it from the parsed flags ``args``: what :func:`run_service` runs."""

    name: ServiceName
    args: argparse.Namespace
    setup: Setup
    follow_clock: bool = True
    """Whether ``ctx.now_ns()`` follows the sim clock (a clock subscriber); False for a service that stamps with
    its inputs' stamps or the wall clock, and for the sim, which publishes the clock."""

    def run(self) -> int:
        """Run until SIGINT or SIGTERM (or ``ctx.shutdown``); the exit code (see :func:`run_service`).

        This is the service's own process (``python -m``, ``mulebot <service>``), so it first takes the catalog's
        CPU priority (:mod:`mulebot.bus.priority`): an observer yields the CPU to the control loop, and the
        control loop takes the real-time policy where it may. :func:`run_service` called directly (a test, in its
        own process) leaves the caller's priority alone."""
        info = SERVICE_BY_NAME.get(self.name)
        priority = None if info is None else take_priority(info)
        return run_service(self.name, self.args, self.setup, follow_clock=self.follow_clock, priority=priority)

    def started(self) -> AbstractContextManager[ServiceContext]:
        """The same service running in-process, without signal handling (see :func:`started_service`)."""
        return started_service(self.name, self.args, self.setup, follow_clock=self.follow_clock)
