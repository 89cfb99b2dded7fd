"""The recorder node on a real router: control queries, include/exclude, unknown keys, bad payloads, info CLI."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import zenoh
from mcap.reader import make_reader

from mulebot.bus import query_json, started_service
from mulebot.errors import ServiceError
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.schemas.state import SimClock
from mulebot.services.recorder.node import RecorderNode, configure
from mulebot.services.recorder.reader import extent, iter_messages
from tests.zenoh_fixtures import REPO, TokenWatch, poll_until, python_env

pytestmark = pytest.mark.integration

WAIT_S = 20.0


def _args(router: str, robot: str, *extra: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure(parser)
    return parser.parse_args(["--connect", router, "--robot", robot, *extra])


@contextmanager
def recorder(router: str, tokens: TokenWatch, robot: str, *extra: str) -> Iterator[RecorderNode]:
    """An in-process recorder node for ``robot``, yielded once its liveliness token is seen."""
    node = RecorderNode(_args(router, robot, *extra))
    with started_service("recorder", _args(router, robot, *extra), node.setup, follow_clock=False):
        tokens.wait(f"mulebot/{robot}/alive/recorder")
        yield node


def _control(session: zenoh.Session, robot: str, op: str, path: Path | None = None) -> RecorderStatus:
    request = RecorderControlRequest(op=op, path=None if path is None else str(path))  # type: ignore[arg-type]
    return query_json(session, f"mulebot/{robot}/recorder/control", request, reply_model=RecorderStatus)


def _wait_for_messages(session: zenoh.Session, robot: str, count: int) -> RecorderStatus:
    seen: list[RecorderStatus] = []

    def counted() -> bool:
        seen.append(_control(session, robot, "status"))
        return seen[-1].messages + seen[-1].dropped >= count

    if not poll_until(counted, WAIT_S):
        raise TimeoutError(f"recorder saw {seen[-1].messages} + {seen[-1].dropped} dropped, not {count}")
    return seen[-1]


def _clock(i: int) -> str:
    return SimClock(stamp_ns=i, step=i, real_time_factor=1.0).model_dump_json()


def test_control_start_stop_split_and_errors(
    tmp_path: Path, router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """Status while recording, split to a named file, stop (finished file), start again, errors as ErrorReply."""
    first = tmp_path / "first.mcap"
    with recorder(router, tokens, "ctl", "--out", str(first)):
        status = _control(zenoh_client, "ctl", "status")
        assert status.recording and status.path == str(first) and status.messages == 0
        zenoh_client.put("mulebot/ctl/clock", _clock(1))
        assert _wait_for_messages(zenoh_client, "ctl", 1).channels == 1
        second = tmp_path / "second.mcap"
        assert _control(zenoh_client, "ctl", "split", second).path == str(second)
        stopped = _control(zenoh_client, "ctl", "stop")
        assert not stopped.recording and stopped.path == str(second)
        with pytest.raises(ServiceError) as error:
            _control(zenoh_client, "ctl", "split")
        assert error.value.details["reply"]["error"] == "recording_error"
        third = tmp_path / "third.mcap"
        assert _control(zenoh_client, "ctl", "start", third).recording
        with pytest.raises(ServiceError, match="already recording"):
            _control(zenoh_client, "ctl", "start")
    assert [len(list(iter_messages(p))) for p in (first, second, third)] == [1, 0, 0]
    assert all(extent(p).finished for p in (first, second, third))


def test_include_exclude_overlap_unknown_keys_and_bad_payloads(
    tmp_path: Path, router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """Overlapping includes record each sample once; excludes and other robots are skipped; junk is dropped."""
    path = tmp_path / "filtered.mcap"
    flags = ["--out", str(path), "--include", "mulebot/flt/**", "--include", "mulebot/flt/state/**"]
    with recorder(router, tokens, "flt", *flags, "--exclude", "mulebot/flt/cmd/**") as node:
        puts = {
            "mulebot/flt/state/base": '{"stamp_ns": 5}',
            "mulebot/flt/clock": _clock(2),
            "mulebot/flt/new/thing": '{"any": "thing"}',
            "mulebot/flt/cmd/velocity": '{"stamp_ns": 1}',
            "mulebot/other/clock": _clock(3),
        }
        for key, payload in puts.items():
            zenoh_client.put(key, payload)
        zenoh_client.put("mulebot/flt/clock", b"\xffnot json")
        status = _wait_for_messages(zenoh_client, "flt", 4)
        assert (status.messages, status.dropped) == (3, 1)
        stats = node.session.stats
        assert stats is not None and stats.channels["mulebot/flt/clock"].dropped == 1
    recorded = {m.key: m for m in iter_messages(path)}
    assert len(list(iter_messages(path))) == 3
    assert sorted(recorded) == ["mulebot/flt/clock", "mulebot/flt/new/thing", "mulebot/flt/state/base"]
    assert recorded["mulebot/flt/new/thing"].schema_name == "mulebot/flt/new/thing"
    assert recorded["mulebot/flt/state/base"].publish_time_ns == 5


def test_info_command_describes_a_recording(
    tmp_path: Path, router: str, zenoh_client: zenoh.Session, tokens: TokenWatch
) -> None:
    """``mulebot info FILE`` and ``--json`` describe what the recorder wrote: channel, schema, count."""
    path = tmp_path / "info.mcap"
    with recorder(router, tokens, "inf", "--out", str(path)):
        for i in range(20):
            zenoh_client.put("mulebot/inf/clock", _clock(i))
        _wait_for_messages(zenoh_client, "inf", 20)
    with path.open("rb") as file:
        summary = make_reader(file).get_summary()
        assert summary is not None and summary.statistics is not None and summary.statistics.message_count == 20
    base = [sys.executable, "-m", "mulebot.cli", "info", str(path)]
    run = {"cwd": REPO, "env": python_env(), "capture_output": True, "text": True, "timeout": 60, "check": True}
    text = subprocess.run(base, **run).stdout  # type: ignore[call-overload]
    assert "mulebot/inf/clock" in text and "mulebot.SimClock" in text and "finished" in text
    data = json.loads(subprocess.run([*base, "--json"], **run).stdout)  # type: ignore[call-overload]
    assert data["channels"][0]["messages"] == 20 and data["channels"][0]["schema_name"] == "mulebot.SimClock"
