"""Shared fixtures: a Zenoh router in the test process on a free loopback port, and a client session on it;
and the markers' guard.

More helpers (services in-process or as child processes, liveliness waits) are in ``tests/zenoh_fixtures.py``.

The services that the tests start run under the normal scheduling policy (``MULEBOT_REALTIME_PRIORITY=0``,
unless the environment sets it already): the suite runs several stacks side by side (``pytest -n auto``), and
under the real-time policy their control loops kept the cores from the normal processes of the others (a run
of the mission and walk-transport tests took several times as long, and failed). ``tests/test_priority.py``
asks for the policy where it tests it.

The guard: a test that opens a Zenoh session (or takes the router fixtures) carries ``integration``, and
one that connects pybullet carries ``sim``. It counts the real calls (``zenoh.open``, ``pybullet.connect``)
made in this process during the test, so ``pytest -m "not integration and not sim"`` (``make check``) is
the pure layer, and stays so. A test whose child process opens them is marked by hand.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import zenoh
from hypothesis import settings

from mulebot.bus.priority import REALTIME_PRIORITY_ENV
from mulebot.sim.pybullet_quiet import import_pybullet
from tests.zenoh_fixtures import TokenWatch, client_session, free_endpoint, router_session

os.environ.setdefault(REALTIME_PRIORITY_ENV, "0")
settings.register_profile("mulebot", derandomize=True, deadline=None)
settings.load_profile("mulebot")  # the same examples on every run: CI on a clean clone sees what we saw


@pytest.fixture(scope="module")
def router() -> Iterator[str]:
    """The endpoint (``tcp/127.0.0.1:<free port>``) of a router session open for the test module."""
    endpoint = free_endpoint()
    with router_session(endpoint):
        yield endpoint


@pytest.fixture(scope="module")
def zenoh_client(router: str) -> Iterator[zenoh.Session]:
    """A client session connected to the module's router."""
    with client_session(router) as session:
        yield session


@pytest.fixture(scope="module")
def tokens(zenoh_client: zenoh.Session) -> Iterator[TokenWatch]:
    """A watch of every liveliness token on the module's router."""
    watch = TokenWatch(zenoh_client)
    yield watch
    watch.close()


OPENED: Counter[str] = Counter()
"""How many Zenoh sessions and pybullet connections this test process has opened."""


def _counting(kind: str, call: Callable[..., Any]) -> Callable[..., Any]:
    def counted(*args: Any, **kwargs: Any) -> Any:
        OPENED[kind] += 1
        return call(*args, **kwargs)

    return counted


zenoh.open = _counting("zenoh", zenoh.open)
pybullet = import_pybullet()
pybullet.connect = _counting("pybullet", pybullet.connect)  # type: ignore[attr-defined]

ZENOH_FIXTURES = {"router", "zenoh_client", "tokens"}
NEEDS: dict[str, set[str]] = {"zenoh": {"integration"}, "pybullet": {"sim"}}


@pytest.fixture(autouse=True)
def _markers_match_what_the_test_opens(request: pytest.FixtureRequest) -> Iterator[None]:
    before = OPENED.copy()
    yield
    marks = {mark.name for mark in request.node.iter_markers()}
    opened = {kind for kind in NEEDS if OPENED[kind] > before[kind]}
    if ZENOH_FIXTURES & set(request.fixturenames):  # module-scoped: opened before this test's count began
        opened.add("zenoh")
    missing = [kind for kind in sorted(opened) if not marks & NEEDS[kind]]
    if missing:
        wanted = sorted(mark for kind in missing for mark in NEEDS[kind])
        pytest.fail(f"this test opens {' and '.join(missing)} but is not marked {' and '.join(wanted)}")
