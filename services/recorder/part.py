"""One MCAP file of a recording: opened exclusively, provenance first, channels registered on first use.

The call order is mcap's: start, metadata and attachments (flushed at once, so even a file cut short
carries them), then per message its schema and channel on first use, then the message; ``finish`` on close.
"""

from __future__ import annotations

from pathlib import Path
from typing import BinaryIO

from mcap.writer import CompressionType, Writer

from mulebot import __version__
from mulebot.errors import RecordingError
from mulebot.services.recorder.channels import MESSAGE_ENCODING, schema_for_key
from mulebot.services.recorder.provenance import Provenance


def part_path(base: Path, index: int, numbered: bool) -> Path:
    """The path of part ``index`` of the recording ``base``: ``base`` itself, or ``<stem>-NNN<suffix>``."""
    if not numbered and index == 0:
        return base
    return base.with_name(f"{base.stem}-{index:03d}{base.suffix or '.mcap'}")


class McapPart:
    """One open MCAP file: its mcap writer, schema and channel ids, message count and flush state."""

    def __init__(self, path: Path, provenance: Provenance, chunk_size: int, start_ns: int) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.file: BinaryIO = path.open("xb")
        except FileExistsError as exc:
            raise RecordingError(f"{str(path)!r} exists; not overwriting a recording", path=str(path)) from exc
        self.path = path
        self.mcap = Writer(self.file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self.mcap.start(profile="", library=f"mulebot {__version__}")
        for name, data in provenance.metadata.items():
            self.mcap.add_metadata(name, dict(data))
        for attachment in provenance.attachments:
            self.mcap.add_attachment(start_ns, start_ns, attachment.name, attachment.media_type, attachment.data)
        self.mcap.flush()  # type: ignore[no-untyped-call]
        self.schema_ids: dict[str, int] = {}
        self.channel_ids: dict[str, int] = {}
        self.messages = 0
        self.first_log_ns: int | None = None
        self.last_flush_ns = start_ns
        self.unflushed = 0

    def channel_id(self, key: str) -> int:
        """The channel of ``key``, registered with its schema (once per part) on first use."""
        found = self.channel_ids.get(key)
        if found is not None:
            return found
        schema = schema_for_key(key)
        schema_id = self.schema_ids.get(schema.name)
        if schema_id is None:
            schema_id = self.mcap.register_schema(schema.name, schema.encoding, schema.data)
            self.schema_ids[schema.name] = schema_id
        channel_id: int = self.mcap.register_channel(key, MESSAGE_ENCODING, schema_id)
        self.channel_ids[key] = channel_id
        return channel_id

    def flush(self, now_ns: int) -> None:
        """Close the open chunk and flush the file object (no fsync)."""
        self.mcap.flush()  # type: ignore[no-untyped-call]
        self.last_flush_ns = now_ns
        self.unflushed = 0

    def close(self) -> None:
        """Write the summary and footer, then close the file."""
        try:
            self.mcap.finish()  # type: ignore[no-untyped-call]
        finally:
            self.file.close()
