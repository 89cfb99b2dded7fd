"""The recorder's pure core: MCAP writer, splits, tolerant reader, info, counters and session (no Zenoh)."""

from __future__ import annotations

import json
import random
import shutil
from dataclasses import asdict
from pathlib import Path

import pytest
from mcap.reader import make_reader

from mulebot.errors import ConfigError, RecordingError
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.robot.urdf import urdf_text
from mulebot.schemas.commands import VelocityCommand
from mulebot.schemas.export import schema_for
from mulebot.schemas.recorder import RecorderControlRequest
from mulebot.schemas.state import SimClock
from mulebot.services.recorder.channels import payload_stamp_ns, schema_for_key
from mulebot.services.recorder.info import as_json, describe
from mulebot.services.recorder.part import part_path
from mulebot.services.recorder.provenance import provenance
from mulebot.services.recorder.reader import extent, iter_messages
from mulebot.services.recorder.session import RecorderSession, default_path
from mulebot.services.recorder.stats import RecorderStats
from mulebot.services.recorder.writer import RecordingWriter, SplitPolicy, WriterPolicy

MS = 1_000_000
CLOCK = "mulebot/mule1/clock"
VELOCITY = "mulebot/mule1/cmd/velocity"
ODD = "mulebot/mule1/experimental/thing"
PROVENANCE = provenance(["mulebot", "record", "--robot", "mule1"], "mule1")


def _clock(stamp_ns: int) -> bytes:
    return SimClock(stamp_ns=stamp_ns, step=stamp_ns, real_time_factor=1.0).model_dump_json().encode()


def _velocity(i: int) -> bytes:
    return VelocityCommand(stamp_ns=7 * i, vx_m_s=0.01 * i, yaw_rate_rad_s=0.0).model_dump_json().encode()


def _write_three_channels(path: Path, n: int = 300, **kwargs: object) -> RecordingWriter:
    """``n`` clock messages at 1 ms, a velocity every 3rd, an unregistered key every 10th; closed."""
    writer = RecordingWriter(path, PROVENANCE, 0, **kwargs)  # type: ignore[arg-type]
    try:
        for i in range(n):
            writer.write(CLOCK, _clock(1000 + i), i * MS, 1000 + i)
            if i % 3 == 0:
                writer.write(VELOCITY, _velocity(i), i * MS + 1, 7 * i)
            if i % 10 == 0:
                writer.write(ODD, b'{"x": 1}', i * MS + 2, i * MS + 2)
    finally:
        writer.close()
    return writer


def test_written_file_reads_back_with_make_reader(tmp_path: Path) -> None:
    """Summary, schemas, channels, counts, sequences, times, metadata and the URDF attachment all read back."""
    path = tmp_path / "r.mcap"
    _write_three_channels(path)
    with path.open("rb") as file:
        reader = make_reader(file)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        topics = {c.id: c.topic for c in summary.channels.values()}
        counts = {topics[cid]: n for cid, n in summary.statistics.channel_message_counts.items()}
        assert counts == {CLOCK: 300, VELOCITY: 100, ODD: 30}
        assert {c.message_encoding for c in summary.channels.values()} == {"json"}
        schemas = {s.name: s for s in summary.schemas.values()}
        name, text = schema_for(SimClock)
        assert schemas[name].encoding == "jsonschema" and schemas[name].data.decode() == text
        assert schemas[ODD].data == b"{}"
        messages = [(c.topic, m) for _, c, m in reader.iter_messages()]
        clock = [m for topic, m in messages if topic == CLOCK]
        assert [m.sequence for m in clock] == list(range(1, 301))
        assert [m.log_time for m in clock] == [i * MS for i in range(300)]
        assert [m.publish_time for m in clock] == [1000 + i for i in range(300)]
        assert [m.sequence for t, m in messages if t == VELOCITY] == list(range(1, 101))
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
        assert json.loads(metadata["robot_spec"]["json"]) == json.loads(json.dumps(asdict(DEFAULT_SPEC)))
        assert set(metadata["software"]) >= {"mulebot", "python", "zenoh", "mcap"}
        assert metadata["command_line"]["argv"] == "mulebot record --robot mule1"
        (attachment,) = list(reader.iter_attachments())
        assert attachment.name == "mulebot.urdf" and attachment.media_type == "application/xml"
        assert attachment.data.decode() == urdf_text()


def test_unregistered_key_is_reported_once_with_a_permissive_schema(tmp_path: Path) -> None:
    """A key outside the registry gets schema {} named by the key, and the callback hears of it once."""
    heard: list[str] = []
    _write_three_channels(tmp_path / "r.mcap", on_unknown_key=heard.append)
    assert heard == [ODD]
    assert not schema_for_key(ODD).registered and schema_for_key(CLOCK).name == "mulebot.SimClock"


def test_split_by_size_gives_several_valid_files(tmp_path: Path) -> None:
    """With a 20 kB limit every part is a valid numbered file and together they hold every message once."""
    base = tmp_path / "big.mcap"
    writer = _write_three_channels(base, n=3000, policy=WriterPolicy(SplitPolicy(max_bytes=20_000)))
    assert len(writer.parts) >= 3
    assert writer.parts == [part_path(base, i, True) for i in range(len(writer.parts))]
    assert not base.exists()
    sequences: list[int] = []
    for part in writer.parts:
        with part.open("rb") as file:
            reader = make_reader(file)
            assert reader.get_summary() is not None
            assert {m.name for m in reader.iter_metadata()} == {"robot_spec", "software", "command_line"}
            sequences += [m.sequence for _, c, m in reader.iter_messages() if c.topic == CLOCK]
    assert sequences == list(range(1, 3001))


def test_split_by_duration_and_by_hand(tmp_path: Path) -> None:
    """A 100 ms duration limit splits 300 ms of messages into 3 parts; a manual split opens the next number."""
    writer = _write_three_channels(
        tmp_path / "d.mcap", n=300, policy=WriterPolicy(SplitPolicy(max_duration_ns=100 * MS))
    )
    assert [p.name for p in writer.parts] == ["d-000.mcap", "d-001.mcap", "d-002.mcap"]
    manual = RecordingWriter(tmp_path / "m.mcap", PROVENANCE, 0)
    manual.write(CLOCK, _clock(1), 1, 1)
    assert manual.split(2) == tmp_path / "m-001.mcap"
    manual.write(CLOCK, _clock(2), 3, 2)
    manual.close()
    assert [len(list(iter_messages(p))) for p in manual.parts] == [1, 1]


def test_bad_split_limits_and_existing_files_are_refused(tmp_path: Path) -> None:
    """A non-positive split limit is a ConfigError; an existing file is never overwritten."""
    with pytest.raises(ConfigError, match="positive"):
        SplitPolicy(max_bytes=0)
    path = tmp_path / "taken.mcap"
    path.write_bytes(b"precious")
    with pytest.raises(RecordingError, match="not overwriting"):
        RecordingWriter(path, PROVENANCE, 0)
    assert path.read_bytes() == b"precious"


def test_unfinished_file_reads_up_to_the_last_flush(tmp_path: Path) -> None:
    """A copy taken before finish() fails make_reader but iter_messages reads every flushed message."""
    path, copy = tmp_path / "live.mcap", tmp_path / "copy.mcap"
    writer = RecordingWriter(path, PROVENANCE, 0, WriterPolicy(flush_interval_ns=100 * MS))
    for i in range(250):
        writer.write(CLOCK, _clock(i), i * MS, i)
    shutil.copy(path, copy)
    writer.close()
    with copy.open("rb") as file, pytest.raises(Exception):  # noqa: B017 - mcap raises various errors here
        list(make_reader(file).iter_messages())
    found = extent(copy)
    assert not found.finished and found.lost_bytes == 0
    stamps = [json.loads(m.payload)["stamp_ns"] for m in iter_messages(copy)]
    assert stamps == list(range(201))  # flushed when the message at 200 ms arrived
    assert extent(path).finished and len(list(iter_messages(path))) == 250


def test_any_cut_of_the_file_reads_a_prefix_of_the_messages(tmp_path: Path) -> None:
    """Truncating a recording anywhere yields a prefix of its messages (never an error, never garbage)."""
    path = tmp_path / "full.mcap"
    writer = RecordingWriter(path, PROVENANCE, 0, WriterPolicy(flush_interval_ns=20 * MS))
    for i in range(200):
        writer.write(CLOCK, _clock(i), i * MS, i)
    writer.close()
    full = [m.payload for m in iter_messages(path)]
    data = path.read_bytes()
    cut_path = tmp_path / "cut.mcap"
    rng = random.Random(7)
    for cut in sorted(rng.sample(range(8, len(data)), 60)):
        cut_path.write_bytes(data[:cut])
        got = [m.payload for m in iter_messages(cut_path)]
        assert got == full[: len(got)]
    cut_path.write_bytes(data[:4])
    with pytest.raises(RecordingError, match="not an MCAP file"):
        list(iter_messages(cut_path))


def test_corrupt_chunk_is_a_recording_error(tmp_path: Path) -> None:
    """A complete chunk whose bytes were altered fails its CRC and raises RecordingError."""
    path = tmp_path / "c.mcap"
    _write_three_channels(path)
    data = bytearray(path.read_bytes())
    start = data.index(b"zstd")  # the compression field of the first chunk; its data follows
    data[start + 40] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match="corrupt"):
        list(iter_messages(path))


def test_info_reports_counts_rates_gaps_metadata(tmp_path: Path) -> None:
    """describe() gives per-channel counts, rate, the largest interval, sequence gaps and stamp regressions."""
    path = tmp_path / "i.mcap"
    writer = RecordingWriter(path, PROVENANCE, 0)
    for i in [*range(0, 50), *range(60, 100)]:  # a 10 ms hole at 49 ms and a sequence jump 50 -> 61
        writer.write(CLOCK, _clock(i if i != 70 else 5), i * MS, i if i != 70 else 5, sequence=i + 1)
    writer.close()
    info = describe(path)
    (clock,) = info.channels
    assert (clock.key, clock.schema_name, clock.messages) == (CLOCK, "mulebot.SimClock", 90)
    assert clock.max_interval_s == pytest.approx(0.011) and clock.max_interval_at_s == pytest.approx(0.049)
    assert (clock.sequence_gaps, clock.sequence_missing, clock.publish_time_regressions) == (1, 10, 1)
    assert clock.rate_hz == pytest.approx(89 / 0.099)
    assert info.finished and info.duration_s == pytest.approx(0.099)
    data = as_json(info)
    assert list(data["metadata"]) == ["robot_spec", "software", "command_line"]
    assert data["attachments"][0]["name"] == "mulebot.urdf"


def test_payload_stamp_and_counters() -> None:
    """stamp_ns is read from JSON payloads; non-JSON raises; stamps going back and sequence jumps count gaps."""
    assert payload_stamp_ns(b'{"stamp_ns": 12}') == 12
    assert payload_stamp_ns(b'{"stamp_ns": "12"}') is None and payload_stamp_ns(b"[1]") is None
    with pytest.raises(RecordingError, match="not JSON"):
        payload_stamp_ns(b"\xff{")
    stats = RecorderStats(0)
    for i, stamp in enumerate([10, 20, 15, 30]):
        stats.on_written("k", 5, i * MS, stamp, ("pub", [1, 2, 4, 5][i]))
    stats.on_dropped("k", 5 * MS)
    assert (stats.messages, stats.bytes, stats.dropped, stats.gaps) == (4, 20, 1, 2)
    assert stats.rate_hz(999 * MS) == 0.0 and stats.rate_hz(1500 * MS) == 4.0
    assert stats.rate_hz(3200 * MS) == 0.0


def test_session_control_operations(tmp_path: Path) -> None:
    """start, status, split, stop through control(); bad sequences of operations raise RecordingError."""
    session = RecorderSession(PROVENANCE, SplitPolicy(), lambda now_ns: default_path(tmp_path, "mule1", now_ns))
    assert not session.status(0).recording
    with pytest.raises(RecordingError, match="nothing to split"):
        session.control(RecorderControlRequest(op="split"), 0)
    started = session.control(RecorderControlRequest(op="start"), 1_700_000_000_000_000_000)
    assert started.recording and started.path == str(tmp_path / "mule1-20231114T221320.000Z.mcap")
    session.receive(CLOCK, _clock(1), 1_700_000_000_000_000_001)
    session.receive(CLOCK, b"not json", 1_700_000_000_000_000_002)
    status = session.status(1_700_000_000_000_000_003)
    assert (status.messages, status.dropped, status.channels) == (1, 1, 1)
    with pytest.raises(RecordingError, match="already recording"):
        session.start(0)
    split = session.control(RecorderControlRequest(op="split", path=str(tmp_path / "next.mcap")), 2)
    assert split.path == str(tmp_path / "next.mcap") and split.messages == 0
    stopped = session.control(RecorderControlRequest(op="stop"), 3)
    assert not stopped.recording and stopped.path == split.path
    assert [len(list(iter_messages(p))) for p in session.parts()] == [1, 0]
    assert all(extent(p).finished for p in session.parts())
