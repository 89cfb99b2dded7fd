"""The replay schedule: which recorded messages to publish, on which keys, and when. Pure.

Time origin: the log time of the recording's first message. The window starts ``start_offset_s`` after
it and lasts ``duration_s`` (default: to the end). Each kept message is due ``(log_time - window start) /
rate`` after playback starts (0 with ``fast``: as fast as possible). Filters (``include``/``exclude``
key expressions) apply to the recorded key, then the first matching ``remap`` prefix rewrites it. With
``loop`` the window repeats, each pass one period later; the period is the window's span plus its mean
message interval, so the seam keeps the recording's rhythm.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from mulebot.errors import ConfigError
from mulebot.services.recorder.keyfilter import KeyFilter, check_keyexpr
from mulebot.services.recorder.reader import RecordedMessage

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class ReplayOptions:
    """How to play a recording back."""

    rate: float = 1.0
    fast: bool = False
    loop: bool = False
    start_offset_s: float = 0.0
    duration_s: float | None = None
    keys: KeyFilter = field(default_factory=KeyFilter)
    remap: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate) and self.rate > 0):
            raise ConfigError(f"rate must be a positive finite factor, got {self.rate}", rate=self.rate)
        if not (math.isfinite(self.start_offset_s) and self.start_offset_s >= 0):
            raise ConfigError(f"start offset must be >= 0 s, got {self.start_offset_s}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ConfigError(f"duration must be > 0 s, got {self.duration_s}")


def parse_remap(text: str) -> tuple[str, str]:
    """``FROM=TO`` (key prefixes, e.g. ``mulebot/mule1/=mulebot/mule2/``) as a pair; ConfigError if malformed."""
    source, sep, target = text.partition("=")
    if not sep or not source or not target or "*" in source + target or "$" in source + target:
        raise ConfigError(f"bad remap {text!r}: use FROM=TO with two literal key prefixes", remap=text)
    return source, target


def remap_key(key: str, remap: Sequence[tuple[str, str]]) -> str:
    """``key`` with the first matching ``FROM`` prefix replaced by its ``TO``; ConfigError if not a valid key."""
    for source, target in remap:
        if key.startswith(source):
            new_key = target + key[len(source) :]
            try:
                return check_keyexpr(new_key)
            except ConfigError as exc:
                raise ConfigError(f"remap {source}={target} turns {key!r} into a bad key: {exc.message}") from exc
    return key


@dataclass(frozen=True)
class Scheduled:
    """One publication: when (ns after playback start), where and what."""

    due_ns: int
    key: str
    payload: bytes
    log_time_ns: int
    index: int
    """Position in the pass (0-based), for progress."""
    loop: int
    """Pass number (0 for the first)."""


def select(messages: Sequence[RecordedMessage], options: ReplayOptions) -> list[RecordedMessage]:
    """The messages of the window that pass the key filter, in recording order."""
    if not messages:
        return []
    start_ns = messages[0].log_time_ns + round(options.start_offset_s * NS_PER_S)
    end_ns = None if options.duration_s is None else start_ns + round(options.duration_s * NS_PER_S)
    return [
        m
        for m in messages
        if m.log_time_ns >= start_ns and (end_ns is None or m.log_time_ns < end_ns) and options.keys(m.key)
    ]


def loop_period_ns(window: Sequence[RecordedMessage]) -> int:
    """The recording time one loop pass takes: the window's span plus its mean interval."""
    span_ns = window[-1].log_time_ns - window[0].log_time_ns if window else 0
    if len(window) < 2 or span_ns <= 0:
        raise ConfigError("cannot loop a window with fewer than two distinct message times", messages=len(window))
    return span_ns + span_ns // (len(window) - 1)


def schedule(messages: Sequence[RecordedMessage], options: ReplayOptions) -> Iterator[Scheduled]:
    """The publications of a replay, in due order within each pass (endless with ``loop``)."""
    window = select(messages, options)
    if not window:
        return
    origin_ns = messages[0].log_time_ns + round(options.start_offset_s * NS_PER_S)
    period_ns = loop_period_ns(window) if options.loop else 0
    keys = {m.key: remap_key(m.key, options.remap) for m in window}
    passes = 0
    while True:
        for index, m in enumerate(window):
            recorded_ns = m.log_time_ns - origin_ns + passes * period_ns
            due_ns = 0 if options.fast else round(recorded_ns / options.rate)
            yield Scheduled(due_ns, keys[m.key], m.payload, m.log_time_ns, index, passes)
        passes += 1
        if not options.loop:
            return
