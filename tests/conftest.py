"""Shared fixtures: a Zenoh router in the test process on a free loopback port, and a client session on it.

More helpers (services in-process or as child processes, liveliness waits) are in ``tests/zenoh_fixtures.py``.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import zenoh
from hypothesis import settings

from tests.zenoh_fixtures import TokenWatch, client_session, free_endpoint, router_session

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
