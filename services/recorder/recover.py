"""``mulebot recover FILE``: rewrite a truncated recording into a valid, indexed MCAP file.

Every complete record of the source (see :mod:`.reader`) is kept: schemas, channels,
messages (with their log and publish times and sequence numbers), metadata and attachments, in file
order. The output is a fresh file with chunks, indexes, statistics and a footer, which
``mcap.reader.make_reader`` (and Foxglove) read whole. A finished file can be rewritten too.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Attachment, Channel, Header, McapRecord, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from mulebot.errors import RecordingError
from mulebot.services.recorder.reader import extent, iter_records


@dataclass
class RecoveryReport:
    """What a recovery kept."""

    source: Path
    target: Path
    finished: bool
    readable_bytes: int
    lost_bytes: int
    schemas: int = 0
    channels: int = 0
    messages: int = 0
    metadata: int = 0
    attachments: int = 0
    first_log_ns: int | None = None
    last_log_ns: int | None = None

    def summary(self) -> str:
        """One paragraph for the terminal."""
        span = "no messages"
        if self.first_log_ns is not None and self.last_log_ns is not None:
            span = f"{(self.last_log_ns - self.first_log_ns) / 1e9:.3f} s of messages"
        state = "finished" if self.finished else f"unfinished, {self.lost_bytes} bytes of an incomplete tail dropped"
        return (
            f"{self.source} ({state}) -> {self.target}\n"
            f"kept {self.messages} messages on {self.channels} channels ({self.schemas} schemas), "
            f"{self.metadata} metadata, {self.attachments} attachments; {span}"
        )


def _target_for(source: Path) -> Path:
    return source.with_name(f"{source.stem}-recovered{source.suffix or '.mcap'}")


class _Copier:
    """Re-registers schemas and channels (each once, under new ids) and copies the data records."""

    def __init__(self, writer: Writer, report: RecoveryReport) -> None:
        self.writer = writer
        self.report = report
        self.schema_ids: dict[int, int] = {}
        self.channel_ids: dict[int, int] = {}
        self.started = False

    def copy(self, record: McapRecord) -> None:
        writer, report = self.writer, self.report
        if isinstance(record, Header):
            writer.start(profile=record.profile, library=record.library)
            self.started = True
        elif not self.started:
            raise RecordingError(f"{str(report.source)!r} does not start with a header record")
        elif isinstance(record, Schema) and record.id not in self.schema_ids:
            self.schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
            report.schemas += 1
        elif isinstance(record, Channel) and record.id not in self.channel_ids:
            schema_id = self.schema_ids.get(record.schema_id, 0)
            metadata = dict(record.metadata)
            self.channel_ids[record.id] = writer.register_channel(
                record.topic, record.message_encoding, schema_id, metadata
            )
            report.channels += 1
        elif isinstance(record, Message):
            channel_id = self.channel_ids[record.channel_id]
            writer.add_message(channel_id, record.log_time, record.data, record.publish_time, record.sequence)
            report.messages += 1
            first, last = report.first_log_ns, report.last_log_ns
            report.first_log_ns = record.log_time if first is None else min(first, record.log_time)
            report.last_log_ns = record.log_time if last is None else max(last, record.log_time)
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, dict(record.metadata))
            report.metadata += 1
        elif isinstance(record, Attachment):
            writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type, record.data)
            report.attachments += 1


def recover(source: Path, target: Path | None = None) -> RecoveryReport:
    """Copy every complete record of ``source`` into a new indexed file (default ``<stem>-recovered.mcap``).

    On any error the partial output is removed and the error raised.
    """
    target = _target_for(source) if target is None else target
    if target.resolve() == source.resolve():
        raise RecordingError("recover writes a new file: give an --out other than the source", path=str(source))
    found = extent(source)
    report = RecoveryReport(source, target, found.finished, found.readable_bytes, found.lost_bytes)
    try:
        file = target.open("xb")
    except FileExistsError as exc:
        raise RecordingError(f"{str(target)!r} exists; not overwriting it", path=str(target)) from exc
    try:
        with file:
            copier = _Copier(Writer(file, compression=CompressionType.ZSTD), report)
            for record in iter_records(source):
                copier.copy(record)
            if not copier.started:
                raise RecordingError(f"{str(source)!r} holds no complete record", path=str(source))
            copier.writer.finish()  # type: ignore[no-untyped-call]
    except BaseException:
        target.unlink()
        raise
    return report


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot recover``."""
    parser.add_argument("file", type=Path, help="the (possibly truncated) .mcap recording")
    parser.add_argument("--out", type=Path, default=None, help="output file (default: <stem>-recovered.mcap)")


def run(args: argparse.Namespace) -> int:
    """Recover ``args.file``; print what was kept."""
    if not args.file.is_file():
        raise RecordingError(f"{str(args.file)!r} does not exist", path=str(args.file))
    print(recover(args.file, args.out).summary())
    return 0
