"""The recorder's state machine: idle or recording, the control operations, and the status. No Zenoh.

Thread-safe: samples arrive on Zenoh's threads while the node's loop ticks and answers control queries,
so every operation holds one lock. The caller passes every time in (``now_ns``, wall clock, ns).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from mulebot.errors import RecordingError
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.services.recorder.channels import payload_stamp_ns
from mulebot.services.recorder.provenance import Provenance
from mulebot.services.recorder.stats import RecorderStats
from mulebot.services.recorder.writer import RecordingWriter, SplitPolicy, WriterPolicy


def default_path(directory: Path, robot: str, now_ns: int) -> Path:
    """``<directory>/<robot>-<UTC time, ms>.mcap``, e.g. ``recordings/mule1-20250613T101530.250Z.mcap``."""
    when = datetime.fromtimestamp(now_ns / 1e9, tz=UTC)
    return directory / f"{robot}-{when:%Y%m%dT%H%M%S}.{when.microsecond // 1000:03d}Z.mcap"


class RecorderSession:
    """Owns the open recording (if any) and the session counters."""

    def __init__(
        self,
        provenance: Provenance,
        split: SplitPolicy,
        path_for_start: Callable[[int], Path],
        on_unknown_key: Callable[[str], None] | None = None,
    ) -> None:
        self.provenance = provenance
        self.split_policy = split
        self.path_for_start = path_for_start
        self.on_unknown_key = on_unknown_key
        self.stats: RecorderStats | None = None
        self._writer: RecordingWriter | None = None
        self._lock = threading.Lock()

    @property
    def recording(self) -> bool:
        """True while a file is open."""
        return self._writer is not None and not self._writer.closed

    def _open_writer(self) -> RecordingWriter | None:
        return None if self._writer is None or self._writer.closed else self._writer

    def receive(self, key: str, payload: bytes, now_ns: int, source: tuple[str, int] | None = None) -> None:
        """Record one sample received at ``now_ns``; ignored while idle, counted as dropped if not JSON."""
        with self._lock:
            writer = self._open_writer()
            if writer is None or self.stats is None:
                return
            try:
                stamp_ns = payload_stamp_ns(payload)
            except RecordingError:
                self.stats.on_dropped(key, now_ns)
                return
            publish_ns = now_ns if stamp_ns is None else stamp_ns
            writer.write(key, payload, now_ns, publish_ns)
            self.stats.on_written(key, len(payload), now_ns, stamp_ns, source)

    def tick(self, now_ns: int) -> None:
        """Flush the open chunk if it is due (call a few times a second)."""
        with self._lock:
            writer = self._open_writer()
            if writer is not None:
                writer.tick(now_ns)

    def control(self, request: RecorderControlRequest, now_ns: int) -> RecorderStatus:
        """Apply a control request and return the status after it."""
        path = None if request.path is None else Path(request.path)
        if request.op == "start":
            self.start(now_ns, path)
        elif request.op == "stop":
            self.stop()
        elif request.op == "split":
            self.split(now_ns, path)
        return self.status(now_ns)

    def start(self, now_ns: int, path: Path | None = None) -> Path:
        """Open a new recording at ``path`` (default: ``path_for_start(now_ns)``) and reset the counters."""
        with self._lock:
            writer = self._open_writer()
            if writer is not None:
                raise RecordingError(f"already recording to {str(writer.path)!r}; stop first", path=str(writer.path))
            target = path if path is not None else self.path_for_start(now_ns)
            self._writer = RecordingWriter(
                target, self.provenance, now_ns, WriterPolicy(split=self.split_policy), self.on_unknown_key
            )
            self.stats = RecorderStats(now_ns)
            return self._writer.path

    def split(self, now_ns: int, path: Path | None = None) -> Path:
        """Finish the current part and continue in the next one (``path``, or the next number)."""
        with self._lock:
            writer = self._open_writer()
            if writer is None:
                raise RecordingError("not recording: nothing to split; start first")
            return writer.split(now_ns, path)

    def stop(self) -> None:
        """Finish the recording; idempotent."""
        with self._lock:
            if self._writer is not None:
                self._writer.close()

    def parts(self) -> list[Path]:
        """Every part of the current (or last) recording, in order."""
        with self._lock:
            return [] if self._writer is None else list(self._writer.parts)

    def status(self, now_ns: int) -> RecorderStatus:
        """The status reply: what is open, and the counters of the current file and session."""
        with self._lock:
            stats, writer = self.stats, self._open_writer()
            return RecorderStatus(
                recording=writer is not None,
                path=None if self._writer is None else str(self._writer.path),
                messages=0 if writer is None else writer.messages,
                bytes=0 if writer is None else writer.size_bytes,
                rate_hz=0.0 if stats is None or writer is None else stats.rate_hz(now_ns),
                dropped=0 if stats is None else stats.dropped,
                gaps=0 if stats is None else stats.gaps,
                channels=0 if writer is None else writer.channels,
            )
