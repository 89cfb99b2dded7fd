"""The compose health check (deploy/healthcheck.py, the image's ``mulebot-healthcheck``) as the process Docker
runs: against a real router on loopback, a router that answers, a service token that is live, and the two
ways it fails."""

from __future__ import annotations

import subprocess
import sys

import pytest
import zenoh

from mulebot.schemas.registry import ALIVE, key_for
from tests.zenoh_fixtures import REPO, free_endpoint, python_env

SCRIPT = REPO / "deploy" / "healthcheck.py"
TIMEOUT_S = 60


def _check(*args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in python_env().items() if k != "ZENOH_CONFIG"}
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=TIMEOUT_S, env=env
    )


@pytest.mark.integration
def test_a_live_token_is_healthy_and_a_missing_one_says_which(router: str, zenoh_client: zenoh.Session) -> None:
    """The router answers; a declared token is live (exit 0); another service's is not (exit 1, named)."""
    key = key_for(ALIVE, robot="hctest", service="sim")
    routed = _check(router)
    assert routed.returncode == 0 and "router" in routed.stdout, routed
    token = zenoh_client.liveliness().declare_token(key)
    try:
        live = _check("--alive", key, router)
        assert live.returncode == 0 and f"{key} live" in live.stdout, live
        other = key_for(ALIVE, robot="hctest", service="gait")
        missing = _check("--alive", other, router)
        assert missing.returncode == 1 and f"no liveliness token {other}" in missing.stdout, missing
    finally:
        token.undeclare()  # type: ignore[no-untyped-call]


@pytest.mark.integration
def test_no_router_is_unhealthy() -> None:
    """Nothing listens on the endpoint: exit 1, and the output says where it looked."""
    endpoint = free_endpoint()
    done = _check(endpoint)
    assert done.returncode == 1 and endpoint in done.stdout, done
