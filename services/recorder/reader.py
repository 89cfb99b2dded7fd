"""Read a recording in file order, finished or not: every complete record up to the first incomplete one.

``mcap.reader.make_reader`` needs the footer, so it fails on a file whose writer was killed. This module
first walks the record frames (opcode and length, with seeks) to find where the last complete record
ends, then streams that prefix through ``mcap.stream_reader.StreamReader``, so a cut tail, even one in
the middle of a chunk, is left out instead of raising. Chunk CRCs are checked: a complete but corrupt
record raises RecordingError.

``iter_messages(path)`` is what analysis code needs: one :class:`RecordedMessage` per message.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import Channel, McapRecord, Message, Schema
from mcap.stream_reader import StreamReader
from typing_extensions import Buffer
from zstandard import ZstdError

from mulebot.errors import RecordingError

MAGIC = b"\x89MCAP0\r\n"
_FRAME = struct.Struct("<BQ")


@dataclass(frozen=True)
class Extent:
    """How much of a file is readable."""

    file_bytes: int
    readable_bytes: int
    """Bytes up to the end of the last complete record (the whole file if finished)."""
    finished: bool
    """True if the file ends with its footer and closing magic (written by ``finish``)."""

    @property
    def lost_bytes(self) -> int:
        """Bytes of an incomplete last record (0 for a finished file)."""
        return self.file_bytes - self.readable_bytes


@dataclass(frozen=True)
class RecordedMessage:
    """One recorded message: its key (the channel topic), times (ns) and raw JSON payload."""

    key: str
    log_time_ns: int
    """When the recorder received it (wall clock)."""
    publish_time_ns: int
    """The message's own ``stamp_ns`` if it has one, else the receive time."""
    sequence: int
    payload: bytes
    schema_name: str


def extent(path: Path) -> Extent:
    """Walk the record frames of ``path`` and say where its complete records end."""
    size = path.stat().st_size
    with path.open("rb") as file:
        if file.read(len(MAGIC)) != MAGIC:
            raise RecordingError(f"{str(path)!r} is not an MCAP file (bad magic)", path=str(path))
        offset = len(MAGIC)
        while offset + _FRAME.size <= size:
            file.seek(offset)
            opcode, length = _FRAME.unpack(file.read(_FRAME.size))
            end = offset + _FRAME.size + length
            if end > size:
                break
            offset = end
            if opcode == Opcode.FOOTER:
                finished = size == offset + len(MAGIC) and file.read(length + len(MAGIC))[length:] == MAGIC
                return Extent(size, size if finished else offset, finished)
    return Extent(size, offset, False)


class _Prefix(io.RawIOBase):
    """The first ``limit`` bytes of a binary file, as a raw stream."""

    def __init__(self, file: io.BufferedReader, limit: int) -> None:
        self._file = file
        self._left = limit

    def readable(self) -> bool:
        return True

    def readinto(self, buffer: Buffer) -> int:
        view = memoryview(buffer).cast("B")
        count = min(len(view), self._left)
        if count <= 0:
            return 0
        read = self._file.readinto(view[:count])
        self._left -= read
        return read


def iter_records(path: Path) -> Iterator[McapRecord]:
    """Every complete record of ``path`` in file order, chunks opened into their records."""
    found = extent(path)
    with path.open("rb") as file:
        prefix = _Prefix(file, found.readable_bytes)
        reader = StreamReader(prefix, validate_crcs=True, record_size_limit=found.file_bytes)
        try:
            yield from reader.records
        except EndOfFile:
            return  # an unfinished file: its complete records end here
        except (McapError, ValueError, ZstdError, struct.error) as exc:
            raise RecordingError(f"{str(path)!r} is corrupt: {exc}", path=str(path)) from exc


def iter_messages(path: Path, keep: Callable[[str], bool] | None = None) -> Iterator[RecordedMessage]:
    """Every message of ``path`` (finished or cut short) in file order; ``keep(key)`` filters by key."""
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    for record in iter_records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
        elif isinstance(record, Message):
            if record.channel_id not in channels:
                raise RecordingError(f"{str(path)!r}: message on unknown channel {record.channel_id}", path=str(path))
            key, schema_name = channels[record.channel_id]
            if keep is None or keep(key):
                yield RecordedMessage(
                    key, record.log_time, record.publish_time, record.sequence, record.data, schema_name
                )
