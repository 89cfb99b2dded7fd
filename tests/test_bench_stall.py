"""The stall bench's bus (bench/bench_stall.py): leg commands held back a number of ticks, and not at all
during a stall, then released in order; every other key delivered at once. In memory: no sim, no Zenoh."""

from __future__ import annotations

from bench.bench_stall import BASE_KEY, LEGS_KEY, HeldLegsBus
from mulebot.bus.local import LocalSample


def _heard(bus: HeldLegsBus) -> list[str]:
    heard: list[str] = []

    def keep(sample: LocalSample) -> None:
        heard.append(sample.payload.to_bytes().decode())

    bus.declare_subscriber(LEGS_KEY, keep)
    bus.declare_subscriber(BASE_KEY, keep)
    return heard


def test_a_leg_command_goes_out_late_ticks_after_it_came() -> None:
    """Put in tick 1 with two ticks of lateness: out at the start of tick 3, before tick 3's state."""
    bus = HeldLegsBus(late_ticks=2)
    heard = _heard(bus)
    bus.put(BASE_KEY, "base 1")
    bus.put(LEGS_KEY, "legs 1")
    bus.put(BASE_KEY, "base 2")
    assert heard == ["base 1", "base 2"]
    bus.put(BASE_KEY, "base 3")
    assert heard == ["base 1", "base 2", "legs 1", "base 3"]


def test_a_stall_holds_every_command_then_sends_them_in_order() -> None:
    """Stalls of 2 ticks every 4: the commands of ticks 3 to 5 wait out the stall of ticks 4 and 5, then go
    together at tick 6, oldest first."""
    bus = HeldLegsBus(late_ticks=1, stall_ticks=2, stall_every_ticks=4)
    heard = _heard(bus)
    for tick in range(1, 7):
        bus.put(BASE_KEY, f"base {tick}")
        bus.put(LEGS_KEY, f"legs {tick}")
    legs = [h for h in heard if h.startswith("legs")]
    assert legs == ["legs 1", "legs 2", "legs 3", "legs 4", "legs 5"]
    assert heard.index("legs 3") > heard.index("base 5") and heard.index("legs 5") < heard.index("base 6")
