"""The live tools' ingress rates, on real Zenoh sessions through a router the test starts: a session opened with a
rate for a key gets no more of it than the rate lets through, the other keys whole; the bridge's and the
console's rates name their robot's concrete state keys."""

from __future__ import annotations

import threading

import pytest
import zenoh

from mulebot.apps.live.bridge import BridgeConfig
from mulebot.apps.live.console import STREAM_RATES_HZ
from mulebot.apps.live.gated import ingress_rates
from mulebot.bus import open_session
from tests.zenoh_fixtures import service_args

BURST = 200
SLOW_HZ = 0.01
"""One sample per 100 s: a burst of :data:`BURST` puts lets exactly its first through, however slow the machine."""
WAIT_S = 60.0


@pytest.mark.integration
def test_a_rate_drops_samples_beyond_it_and_leaves_other_keys_whole(router: str, zenoh_client: zenoh.Session) -> None:
    """A burst on a rated key arrives as one sample; the same burst on a key without a rate arrives whole."""
    got: dict[str, int] = {"rated": 0, "free": 0}
    done = threading.Event()

    def on(sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).rsplit("/", 1)[-1]
        got[name] += 1
        if got["free"] == BURST:
            done.set()

    with open_session(service_args(router), {"test/ingress/rated": SLOW_HZ}) as session:
        subscriber = session.declare_subscriber("test/ingress/*", on)
        publishers = {
            name: zenoh_client.declare_publisher(
                f"test/ingress/{name}", congestion_control=zenoh.CongestionControl.BLOCK
            )
            for name in got
        }
        matched = threading.Event()
        for publisher in publishers.values():  # the router must know the subscriber before the burst
            while not publisher.matching_status.matching:  # type: ignore[attr-defined]  # the stub says bool
                matched.wait(0.05)
        for i in range(BURST):
            for publisher in publishers.values():
                publisher.put(str(i))
        assert done.wait(WAIT_S), got  # the puts alternate on one link, in order: no rated one is still in flight
        subscriber.undeclare()  # type: ignore[no-untyped-call]
    assert got == {"rated": 1, "free": BURST}


def test_the_tools_rates_name_their_robots_state_keys() -> None:
    """The bridge's and the console's rates are for ``mulebot/<robot>/state/...`` (and the bridge's clock)."""
    bridge = ingress_rates("mule7", BridgeConfig(state_rate_hz=40.0, tf_rate_hz=25.0).stream_rates_hz())
    assert bridge["mulebot/mule7/state/base"] == 40.0 and bridge["mulebot/mule7/state/joints"] == 25.0
    assert all(key.startswith("mulebot/mule7/") for key in [*bridge, *ingress_rates("mule7", STREAM_RATES_HZ)])
    assert "mulebot/mule7/clock" in bridge
