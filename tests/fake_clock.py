"""A wall clock for tests of timed loops: it moves only when slept on or moved by hand."""

from __future__ import annotations


class FakeClock:
    """A monotonic clock (ns) that advances only when slept on or moved by hand; it keeps every sleep."""

    def __init__(self) -> None:
        self.now_ns = 0
        self.slept_s: list[float] = []

    def monotonic_ns(self) -> int:
        return self.now_ns

    def sleep(self, seconds: float) -> None:
        self.slept_s.append(seconds)
        self.now_ns += round(seconds * 1e9)
