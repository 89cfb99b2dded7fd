"""``mulebot info FILE``: channels, schemas, counts, duration, rates, gaps, metadata and attachments.

Reads the file in order with :mod:`.reader`, so it also describes an unfinished file
(and says so). Per channel: the mean rate, the largest interval between consecutive messages (log time)
and where it starts, the sequence gaps (a sequence number that skips ahead: the count of such jumps and
of the numbers skipped) and the publish times that went backwards.

Which clock the times are on: the recorder (``mulebot record``) logs each message at its own wall clock when it
receives it, and keeps the message's ``stamp_ns`` (sim time) as its publish time; a recording written in process
(``mulebot deliver --record``) logs at sim time, counted from the world's reset. Wall-clock nanoseconds since the
Unix epoch are far above :data:`SIM_TIME_BELOW_NS`, sim time since a reset is far below it, so the first log
time tells which clock the file uses.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema

from mulebot.errors import RecordingError
from mulebot.services.recorder.reader import extent, iter_records

SIM_TIME_BELOW_NS = 10**17
"""Log times below this (about three years after the Unix epoch) are sim time; above it, wall clock."""

WALL = "wall"
SIM = "sim"


@dataclass
class ChannelInfo:
    """What one channel holds."""

    key: str
    schema_name: str
    schema_encoding: str
    message_encoding: str
    messages: int = 0
    first_log_ns: int = 0
    last_log_ns: int = 0
    rate_hz: float = 0.0
    max_interval_s: float = 0.0
    max_interval_at_s: float = 0.0
    """Start of the largest interval, seconds after the recording's first message."""
    sequence_gaps: int = 0
    sequence_missing: int = 0
    publish_time_regressions: int = 0


@dataclass
class _Last:
    """The previous message of a channel, for gap checks."""

    sequence: int
    publish_ns: int


@dataclass
class RecordingInfo:
    """The description of one file."""

    path: str
    file_bytes: int
    finished: bool
    lost_bytes: int
    library: str = ""
    messages: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    duration_s: float = 0.0
    log_clock: str = WALL
    """``wall``: the recorder's wall clock at reception; ``sim``: the messages' sim time (see the module)."""
    channels: list[ChannelInfo] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: list[dict[str, Any]] = field(default_factory=list)
    mission: list[dict[str, Any]] = field(default_factory=list)
    """Each delivery stage transition on ``mission/stage``: its key, sim time (s), stage, event and error."""


def _mission_stage(key: str, payload: bytes) -> dict[str, Any]:
    stage = json.loads(payload)
    return {
        "key": key,
        "sim_s": stage["stamp_ns"] / 1e9,
        "stage": stage["stage"],
        "event": stage["event"],
        "error": stage.get("error"),
        "message": stage.get("message", ""),
    }


def _add_message(info: RecordingInfo, channel: ChannelInfo, last: _Last | None, message: Message) -> _Last:
    if info.start_ns is None:
        info.start_ns = message.log_time
    if channel.messages:
        interval_s = (message.log_time - channel.last_log_ns) / 1e9
        if interval_s > channel.max_interval_s:
            channel.max_interval_s = interval_s
            channel.max_interval_at_s = (channel.last_log_ns - info.start_ns) / 1e9
    else:
        channel.first_log_ns = message.log_time
    if last is not None and message.sequence > last.sequence + 1:
        channel.sequence_gaps += 1
        channel.sequence_missing += message.sequence - last.sequence - 1
    if last is not None and message.publish_time < last.publish_ns:
        channel.publish_time_regressions += 1
    channel.last_log_ns = message.log_time
    if channel.key.endswith("/mission/stage"):
        info.mission.append(_mission_stage(channel.key, message.data))
    channel.messages += 1
    info.messages += 1
    info.start_ns = min(info.start_ns, message.log_time)
    info.end_ns = message.log_time if info.end_ns is None else max(info.end_ns, message.log_time)
    return _Last(message.sequence, message.publish_time)


def describe(path: Path) -> RecordingInfo:
    """Read ``path`` and describe it."""
    found = extent(path)
    info = RecordingInfo(str(path), found.file_bytes, found.finished, found.lost_bytes)
    schemas: dict[int, Schema] = {}
    channels: dict[int, ChannelInfo] = {}
    lasts: dict[int, _Last] = {}
    for record in iter_records(path):
        if isinstance(record, Header):
            info.library = record.library
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel) and record.id not in channels:
            schema = schemas.get(record.schema_id)
            channels[record.id] = ChannelInfo(
                record.topic, "" if schema is None else schema.name, "" if schema is None else schema.encoding,
                record.message_encoding,
            )  # fmt: skip
        elif isinstance(record, Message):
            channel = channels[record.channel_id]
            lasts[record.channel_id] = _add_message(info, channel, lasts.get(record.channel_id), record)
        elif isinstance(record, Metadata):
            info.metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment):
            info.attachments.append({"name": record.name, "media_type": record.media_type, "bytes": len(record.data)})
    if info.start_ns is not None and info.end_ns is not None:
        info.duration_s = (info.end_ns - info.start_ns) / 1e9
        info.log_clock = SIM if info.start_ns < SIM_TIME_BELOW_NS else WALL
    for channel in channels.values():
        span_s = (channel.last_log_ns - channel.first_log_ns) / 1e9
        channel.rate_hz = (channel.messages - 1) / span_s if span_s > 0 else 0.0
    info.channels = sorted(channels.values(), key=lambda c: c.key)
    return info


def as_json(info: RecordingInfo) -> dict[str, Any]:
    """The description as JSON-ready data (the output of ``mulebot info --json``)."""
    return asdict(info)


def clock_text(info: RecordingInfo) -> tuple[str, str]:
    """What the log times are (with the wall-clock start in UTC), and what the publish times are."""
    if info.log_clock == SIM:
        start = "" if info.start_ns is None else f", from t = {info.start_ns / 1e9:.3f} s"
        return f"sim time (the messages' stamps, since the world's reset{start})", "sim time, the same stamps"
    start = ""
    if info.start_ns is not None:
        seconds, ns = divmod(info.start_ns, 1_000_000_000)
        start = f", from {time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(seconds))}.{ns // 1_000_000:03d} UTC"
    received = f"recorder wall clock (when the recorder received each message{start})"
    return received, "the messages' stamp_ns (sim time; the log time if none)"


def as_text(info: RecordingInfo) -> str:
    """The description as a few aligned lines."""
    state = "finished" if info.finished else f"UNFINISHED ({info.lost_bytes} bytes of incomplete tail unreadable)"
    log_clock, publish_clock = clock_text(info)
    lines = [
        f"file:        {info.path} ({info.file_bytes / 1e6:.3f} MB, {state})",
        f"library:     {info.library}",
        f"messages:    {info.messages} in {info.duration_s:.3f} s of log time on {len(info.channels)} channels",
        f"log time:    {log_clock}; rates, gaps and 'at s' are on it",
        f"publish:     {publish_clock}; 'stamp back' counts publish times that went backwards",
        "",
        f"{'key':<40} {'schema':<26} {'enc':<4} {'count':>8} {'rate Hz':>9} {'max gap s':>10} {'at s':>8} "
        f"{'seq gaps':>8} {'stamp back':>10}",
    ]
    for c in info.channels:
        lines.append(
            f"{c.key:<40} {c.schema_name:<26} {c.message_encoding:<4} {c.messages:>8} {c.rate_hz:>9.2f} "
            f"{c.max_interval_s:>10.4f} {c.max_interval_at_s:>8.3f} {c.sequence_gaps:>8} "
            f"{c.publish_time_regressions:>10}"
        )
    if info.mission:
        lines += ["", "mission:     each stage transition on mission/stage, at its sim time"]
        for m in info.mission:
            error = f" [{m['error']}] {m['message']}" if m["error"] else ""
            lines.append(f"  {m['sim_s']:8.3f} s  {m['stage']}: {m['event']}{error}")
    lines += ["", f"metadata:    {', '.join(info.metadata) or 'none'}"]
    attached = [f"{a['name']} ({a['media_type']}, {a['bytes']} B)" for a in info.attachments]
    lines.append(f"attachments: {', '.join(attached) or 'none'}")
    return "\n".join(lines)


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot info``."""
    parser.add_argument("file", type=Path, help="the .mcap recording (finished or not)")
    parser.add_argument("--json", action="store_true", help="print the description as JSON")


def run(args: argparse.Namespace) -> int:
    """Describe ``args.file`` on stdout."""
    if not args.file.is_file():
        raise RecordingError(f"{str(args.file)!r} does not exist", path=str(args.file))
    info = describe(args.file)
    print(json.dumps(as_json(info), indent=2) if args.json else as_text(info))
    return 0
