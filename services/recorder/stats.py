"""Counters of a recording session: messages, bytes, rate, dropped and gaps, overall and per channel. Pure.

A gap is evidence of a missed message on one channel: the publisher's sequence number (Zenoh source
info, when the publisher sets it) skipping ahead, or the payload's ``stamp_ns`` going backwards.
A dropped message was received but not written: its payload was not JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

RATE_WINDOW_NS: Final = 1_000_000_000
"""The rate is the message count of the last complete window of this length, per second."""


@dataclass
class ChannelCounts:
    """Counters of one key."""

    messages: int = 0
    bytes: int = 0
    dropped: int = 0
    gaps: int = 0
    last_stamp_ns: int | None = None
    last_sequence: dict[str, int] = field(default_factory=dict)
    """Latest sequence number per publisher (source id)."""


class RecorderStats:
    """Session counters; call :meth:`on_written` or :meth:`on_dropped` for every received message."""

    def __init__(self, start_ns: int) -> None:
        self.channels: dict[str, ChannelCounts] = {}
        self.messages = 0
        self.bytes = 0
        self.dropped = 0
        self.gaps = 0
        self._window_start_ns = start_ns
        self._window_count = 0
        self._rate_hz = 0.0

    def _channel(self, key: str) -> ChannelCounts:
        counts = self.channels.get(key)
        if counts is None:
            counts = self.channels[key] = ChannelCounts()
        return counts

    def on_written(
        self, key: str, size_bytes: int, now_ns: int, stamp_ns: int | None, source: tuple[str, int] | None
    ) -> None:
        """Count a written message; ``source`` is (publisher id, its sequence number) when known."""
        counts = self._channel(key)
        counts.messages += 1
        counts.bytes += size_bytes
        self.messages += 1
        self.bytes += size_bytes
        if stamp_ns is not None:
            if counts.last_stamp_ns is not None and stamp_ns < counts.last_stamp_ns:
                self._gap(counts)
            counts.last_stamp_ns = stamp_ns
        if source is not None:
            source_id, sequence = source
            last = counts.last_sequence.get(source_id)
            if last is not None and sequence > last + 1:
                self._gap(counts)
            counts.last_sequence[source_id] = sequence
        self._advance(now_ns)
        self._window_count += 1

    def on_dropped(self, key: str, now_ns: int) -> None:
        """Count a message received on ``key`` but not written."""
        self._channel(key).dropped += 1
        self.dropped += 1
        self._advance(now_ns)

    def _gap(self, counts: ChannelCounts) -> None:
        counts.gaps += 1
        self.gaps += 1

    def _advance(self, now_ns: int) -> None:
        elapsed_ns = now_ns - self._window_start_ns
        if elapsed_ns >= RATE_WINDOW_NS:
            windows = elapsed_ns // RATE_WINDOW_NS
            self._rate_hz = self._window_count / (RATE_WINDOW_NS / 1e9) if windows == 1 else 0.0
            self._window_start_ns += windows * RATE_WINDOW_NS
            self._window_count = 0

    def rate_hz(self, now_ns: int) -> float:
        """Messages per second over the last complete one-second window before ``now_ns``."""
        self._advance(now_ns)
        return self._rate_hz
