"""The MCAP writer of the recorder: channels on first message, zstd chunks, flushes, numbered split parts.

File I/O only, no Zenoh. Each part is a :class:`~.part.McapPart`; ``close`` finishes
the open one (call it in ``finally``). Sequence numbers count per key from 1 and run on across parts.

Durability: :meth:`RecordingWriter.tick` (and every write) closes the current chunk and flushes the file
object (no fsync) once the policy's ``flush_interval_ns`` has passed since the last flush, so a process killed with
SIGKILL leaves a file whose complete chunks hold all but the last interval of messages;
:mod:`.reader` reads such a file and ``mulebot recover`` re-indexes it.

Parts: the first file is the path given, unless an automatic split is configured, in which case every
part is numbered ``<stem>-000.mcap``, ``<stem>-001.mcap``, ...; a split without a path always opens the
next number. Existing files are never overwritten.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from mulebot.errors import ConfigError, RecordingError
from mulebot.services.recorder.channels import schema_for_key
from mulebot.services.recorder.part import McapPart, part_path
from mulebot.services.recorder.provenance import Provenance

FLUSH_INTERVAL_NS: Final = 500_000_000
"""Longest time a received message waits in memory before its chunk is flushed to the file."""

CHUNK_SIZE_BYTES: Final = 1 << 20
"""Uncompressed chunk size at which a chunk closes before the flush interval."""

MIN_CHUNK_SIZE_BYTES: Final = 4096


@dataclass(frozen=True)
class SplitPolicy:
    """When to close a part and open the next: after ``max_bytes`` on disk or ``max_duration_ns`` of log time."""

    max_bytes: int | None = None
    max_duration_ns: int | None = None

    def __post_init__(self) -> None:
        for name in ("max_bytes", "max_duration_ns"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ConfigError(f"split {name} must be positive, got {value}", **{name: value})

    @property
    def enabled(self) -> bool:
        """True if parts split automatically (and are then numbered from 000)."""
        return self.max_bytes is not None or self.max_duration_ns is not None


@dataclass(frozen=True)
class WriterPolicy:
    """How a recording is written: when a part splits, and the longest a message waits before its chunk is
    flushed (ns)."""

    split: SplitPolicy = SplitPolicy()
    flush_interval_ns: int = FLUSH_INTERVAL_NS

    def __post_init__(self) -> None:
        if self.flush_interval_ns <= 0:
            raise ConfigError(f"flush interval must be positive, got {self.flush_interval_ns} ns")


class RecordingWriter:
    """Writes messages into a recording of one or more MCAP parts. Not thread-safe: the caller serialises."""

    def __init__(
        self,
        base_path: Path,
        provenance: Provenance,
        start_ns: int,
        policy: WriterPolicy = WriterPolicy(),
        on_unknown_key: Callable[[str], None] | None = None,
    ) -> None:
        split = policy.split
        self.base_path = base_path
        self.provenance = provenance
        self.split_policy = split
        self.flush_interval_ns = policy.flush_interval_ns
        self.chunk_size = CHUNK_SIZE_BYTES
        if split.max_bytes is not None:
            self.chunk_size = max(MIN_CHUNK_SIZE_BYTES, min(CHUNK_SIZE_BYTES, split.max_bytes // 8))
        self.on_unknown_key = on_unknown_key
        self.unknown_keys: set[str] = set()
        self.parts: list[Path] = []
        self._sequences: dict[str, int] = {}
        self._part: McapPart | None = None
        self._open(part_path(base_path, 0, split.enabled), start_ns)

    def _open(self, path: Path, start_ns: int) -> None:
        self._part = McapPart(path, self.provenance, self.chunk_size, start_ns)
        self.parts.append(path)

    def _current(self) -> McapPart:
        if self._part is None:
            raise RecordingError(f"recording {str(self.base_path)!r} is closed", path=str(self.base_path))
        return self._part

    @property
    def path(self) -> Path:
        """The part being written (or the last one, once closed)."""
        return self.parts[-1]

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run."""
        return self._part is None

    @property
    def messages(self) -> int:
        """Messages written to the current part."""
        return self._current().messages

    @property
    def size_bytes(self) -> int:
        """Bytes written to the current part so far (complete chunks; the open chunk is not counted)."""
        return self._current().file.tell()

    @property
    def channels(self) -> int:
        """Channels registered in the current part."""
        return len(self._current().channel_ids)

    def write(
        self, key: str, payload: bytes, log_time_ns: int, publish_time_ns: int, sequence: int | None = None
    ) -> None:
        """Add one message; ``sequence`` defaults to a per-key counter (from 1) that runs on across parts."""
        part = self._current()
        if self._due_for_split(part, log_time_ns):
            self.split(log_time_ns)
            part = self._current()
        if key not in part.channel_ids and not schema_for_key(key).registered and key not in self.unknown_keys:
            self.unknown_keys.add(key)
            if self.on_unknown_key is not None:
                self.on_unknown_key(key)
        channel_id = part.channel_id(key)
        if sequence is None:
            sequence = self._sequences.get(key, 0) + 1
        self._sequences[key] = sequence
        part.mcap.add_message(channel_id, log_time_ns, payload, publish_time_ns, sequence)
        part.messages += 1
        part.unflushed += 1
        if part.first_log_ns is None:
            part.first_log_ns = log_time_ns
        if log_time_ns - part.last_flush_ns >= self.flush_interval_ns:
            part.flush(log_time_ns)

    def _due_for_split(self, part: McapPart, log_time_ns: int) -> bool:
        if part.messages == 0:
            return False
        policy = self.split_policy
        if policy.max_bytes is not None and part.file.tell() >= policy.max_bytes:
            return True
        return (
            policy.max_duration_ns is not None
            and part.first_log_ns is not None
            and log_time_ns - part.first_log_ns >= policy.max_duration_ns
        )

    def tick(self, now_ns: int) -> None:
        """Flush the open chunk if it holds messages older than the flush interval."""
        part = self._current()
        if part.unflushed and now_ns - part.last_flush_ns >= self.flush_interval_ns:
            part.flush(now_ns)

    def split(self, now_ns: int, path: Path | None = None) -> Path:
        """Finish the current part and open the next (``path``, or the next number); the new part's path."""
        next_path = path if path is not None else part_path(self.base_path, len(self.parts), True)
        if next_path.exists():
            raise RecordingError(f"{str(next_path)!r} exists; not overwriting a recording", path=str(next_path))
        self._current().close()
        self._part = None
        self._open(next_path, now_ns)
        return next_path

    def close(self) -> None:
        """Finish the current part (summary, indexes, footer); safe to call twice."""
        if self._part is not None:
            part, self._part = self._part, None
            part.close()
