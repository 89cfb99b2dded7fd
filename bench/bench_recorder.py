"""Recorder benchmark, each number beside its anchor from the same run.

1. Writer throughput (no Zenoh): the recorder's session (JSON stamp parse, counters, lock, channel lookup,
   split checks, flushes every 0.5 s of log time) against the bare ``mcap`` Writer (zstd, same chunk size)
   writing the same messages into a file; medians of ``--runs`` runs and their ratio (aim: ≥ 0.5× raw).
2. Sustained rate through Zenoh with zero loss: a recorder subprocess on a router in this process, fed by
   BLOCK publishers here at fixed rates and flat out; every (key, stamp) published must be in the file.
   Compared with the stack's normal load, 1.5 k msg/s (six keys at 250 Hz: sim joints/base/contacts/clock,
   FK frames, leg commands); aim: ≥ 20× that.

The messages are the stack's real payloads (JointState of every joint, BaseState, FootContacts, SimClock,
FrameStates of every frame, leg JointCommand), built with the schemas.

Results: ``bench/results/recorder.json`` (:mod:`bench.results`).

``python -m bench recorder [--runs N] [--messages N] [--rates 1500,15000,30000,45000] [--seconds S] [--results FILE]``
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import zenoh
from mcap.writer import CompressionType, Writer

from bench.results import NO_SIM, Run, add_results_flags
from mulebot.bus import add_service_flags, free_loopback_endpoint, query_json, router_config, zenoh_config
from mulebot.robot.names import ALL_JOINTS, GROUP_JOINTS, LEGS
from mulebot.schemas.base import KINEMATIC_FRAMES, Pose
from mulebot.schemas.commands import JointCommand
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.schemas.state import BaseState, FootContact, FootContacts, FrameStates, JointState, SimClock
from mulebot.services.recorder.channels import MESSAGE_ENCODING, schema_for_key
from mulebot.services.recorder.provenance import provenance
from mulebot.services.recorder.reader import iter_messages
from mulebot.services.recorder.session import RecorderSession
from mulebot.services.recorder.writer import CHUNK_SIZE_BYTES, SplitPolicy

ROOT = Path(__file__).resolve().parent.parent
ROBOT = "bench"
STEP_NS = 4_000_000  # the sim's 250 Hz
NORMAL_RATE_HZ = 1500.0
AIM_TIMES_NORMAL = 20.0
AIM_WRITER_RATIO = 0.5
READY_S = 30.0
DRAIN_S = 20.0
FLAT_OUT_RATE_HZ = 60_000.0
"""Only sizes the flat-out run (that many messages per --seconds)."""

Message = tuple[str, bytes]


def step_messages(step: int) -> list[Message]:
    """The six messages the stack publishes per sim step, stamped ``step`` * 4 ms."""
    stamp = step * STEP_NS
    joints = {name: 0.001 * i + 1e-6 * step for i, name in enumerate(ALL_JOINTS)}
    pose = Pose(position_m=(0.1, 0.1, -0.16), orientation_xyzw=(0.0, 0.0, 0.0, 1.0))
    models = {
        "state/joints": JointState(stamp_ns=stamp, position_rad=joints, velocity_rad_s=joints, effort_nm=joints),
        "state/base": BaseState.build(
            stamp_ns=stamp,
            pose=Pose(position_m=(0.001 * step, 0.0, 0.17), orientation_xyzw=(0.0, 0.0, 0.0, 1.0)),
            linear_velocity_m_s=(0.1, 0.0, 0.0),
            angular_velocity_rad_s=(0.0, 0.0, 0.0),
            linear_acceleration_m_s2=(0.0, 0.0, 9.81),
        ),
        "state/contacts": FootContacts(
            stamp_ns=stamp, feet={leg: FootContact(in_contact=True, normal_force_n=3.1) for leg in LEGS}
        ),
        "clock": SimClock(stamp_ns=stamp, step=step, real_time_factor=1.0),
        "state/frames": FrameStates(stamp_ns=stamp, frames={f: pose for f in KINEMATIC_FRAMES}),
        "cmd/joints/legs": JointCommand(
            stamp_ns=stamp, group="legs", position_rad={j: joints[j] for j in GROUP_JOINTS["legs"]}, source="ik"
        ),
    }
    return [(f"mulebot/{ROBOT}/{suffix}", model.model_dump_json().encode()) for suffix, model in models.items()]


def stack_messages(count: int) -> list[Message]:
    """``count`` messages of the stack's mix, in publication order."""
    messages: list[Message] = []
    step = 0
    while len(messages) < count:
        messages += step_messages(step)
        step += 1
    return messages[:count]


def write_raw(path: Path, messages: list[Message], log_ns: list[int]) -> None:
    """The anchor: the bare mcap Writer, channels registered up front, zstd chunks of the same size."""
    with path.open("wb") as file:
        writer = Writer(file, chunk_size=CHUNK_SIZE_BYTES, compression=CompressionType.ZSTD)
        writer.start()
        channels: dict[str, int] = {}
        for key, _ in messages:
            if key not in channels:
                schema = schema_for_key(key)
                schema_id = writer.register_schema(schema.name, schema.encoding, schema.data)
                channels[key] = writer.register_channel(key, MESSAGE_ENCODING, schema_id)
        for (key, payload), log in zip(messages, log_ns, strict=True):
            writer.add_message(channels[key], log, payload, log)
        writer.finish()  # type: ignore[no-untyped-call]


def write_recorder(path: Path, messages: list[Message], log_ns: list[int]) -> None:
    """The recorder's own path: a RecorderSession receiving each message."""
    session = RecorderSession(provenance(["bench"], ROBOT), SplitPolicy(), lambda _: path)
    session.start(log_ns[0])
    try:
        for (key, payload), log in zip(messages, log_ns, strict=True):
            session.receive(key, payload, log)
    finally:
        session.stop()


def bench_writer(runs: int, count: int) -> dict[str, Any]:
    messages = stack_messages(count)
    payload_mb = sum(len(p) for _, p in messages) / 1e6
    log_ns = [1_700_000_000_000_000_000 + i * 1_000_000_000 // 30_000 for i in range(count)]  # 30 k msg/s of log time
    times: dict[str, list[float]] = {"raw": [], "recorder": []}
    writers: dict[str, Callable[[Path, list[Message], list[int]], None]] = {
        "raw": write_raw,
        "recorder": write_recorder,
    }
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(runs):
            for name, write in writers.items():
                path = Path(tmp) / f"{name}-{run}.mcap"
                start = time.perf_counter()
                write(path, messages, log_ns)
                times[name].append(time.perf_counter() - start)
                assert sum(1 for _ in iter_messages(path)) == count, f"{name} lost messages"
    print(f"1. writer, {count} stack messages ({payload_mb:.1f} MB of JSON), median of {runs} runs")
    rates = {}
    for name, values in times.items():
        median = statistics.median(values)
        rates[name] = count / median
        print(f"   {name:<9} {count / median:>10,.0f} msg/s {payload_mb / median:>7.1f} MB/s  ({median * 1e3:.0f} ms)")
    print(f"   ratio recorder/raw: {rates['recorder'] / rates['raw']:.2f}x (aim >= {AIM_WRITER_RATIO}x)")
    return {
        "runs": runs,
        "messages": count,
        "payload_bytes": round(payload_mb * 1e6),
        "raw_msg_per_s": rates["raw"],
        "recorder_msg_per_s": rates["recorder"],
        "ratio_recorder_raw": rates["recorder"] / rates["raw"],
        "aim_ratio_recorder_raw": AIM_WRITER_RATIO,
        "per_run_ratio_recorder_raw": [r / w for r, w in zip(times["raw"], times["recorder"], strict=True)],
    }


class Recorder:
    """A recorder subprocess on the router, driven through its control queryable."""

    def __init__(self, session: zenoh.Session, endpoint: str, directory: Path) -> None:
        self.session = session
        self.control_key = f"mulebot/{ROBOT}/recorder/control"
        ready = threading.Event()
        token = f"mulebot/{ROBOT}/alive/recorder"
        listener = session.liveliness().declare_subscriber(token, lambda s: ready.set(), history=True)
        command = [sys.executable, "-m", "mulebot.services.recorder", "--connect", endpoint, "--robot", ROBOT,
                   "--out", str(directory / "warmup.mcap"), "--log-level", "warning"]  # fmt: skip
        self.process = subprocess.Popen(command, cwd=ROOT)
        if not ready.wait(READY_S):
            self.process.kill()
            raise TimeoutError("the recorder's liveliness token did not appear")
        listener.undeclare()  # type: ignore[no-untyped-call]
        self.control("stop")

    def control(self, op: str, path: Path | None = None) -> RecorderStatus:
        request = RecorderControlRequest.model_validate({"op": op, "path": None if path is None else str(path)})
        return query_json(self.session, self.control_key, request, reply_model=RecorderStatus)

    def close(self) -> None:
        self.process.terminate()
        self.process.wait(30)


def publish(publishers: dict[str, zenoh.Publisher], messages: list[Message], rate_hz: float | None) -> float:
    """Put every message (paced at ``rate_hz`` on the monotonic clock, or flat out); the achieved rate."""
    start = time.monotonic()
    for i, (key, payload) in enumerate(messages):
        if rate_hz is not None:
            ahead_s = start + i / rate_hz - time.monotonic()
            if ahead_s > 0.001:
                time.sleep(ahead_s)
        publishers[key].put(payload)
    return len(messages) / (time.monotonic() - start)


def sustained_run(recorder: Recorder, publishers: dict[str, zenoh.Publisher], path: Path,
                  messages: list[Message], rate_hz: float | None) -> tuple[float, float, int]:  # fmt: skip
    """One run: (achieved publish rate, recorder-side rate from the file's log times, messages lost)."""
    recorder.control("start", path)
    achieved = publish(publishers, messages, rate_hz)
    deadline = time.monotonic() + DRAIN_S
    while recorder.control("status").messages < len(messages) and time.monotonic() < deadline:
        time.sleep(0.05)
    recorder.control("stop")
    recorded = list(iter_messages(path))
    expected = {(k, p) for k, p in messages}
    lost = len(expected - {(m.key, m.payload) for m in recorded})
    span_s = (recorded[-1].log_time_ns - recorded[0].log_time_ns) / 1e9 if len(recorded) > 1 else 0.0
    return achieved, (len(recorded) - 1) / span_s if span_s else 0.0, lost


def bench_zenoh(rates: list[float], seconds: float) -> list[dict[str, Any]]:
    """One run per target rate, then one flat out: what was published, what was recorded, what was lost."""
    runs = []
    print(f"2. sustained through Zenoh (recorder subprocess, BLOCK publishers), normal stack load {NORMAL_RATE_HZ:.0f}")
    endpoint = free_loopback_endpoint()
    with (
        tempfile.TemporaryDirectory() as tmp,
        zenoh.open(router_config([endpoint])),
        zenoh.open(client_config(endpoint)) as session,
    ):
        recorder = Recorder(session, endpoint, Path(tmp))
        try:
            keys = {k for k, _ in step_messages(0)}
            block = zenoh.CongestionControl.BLOCK
            publishers = {k: session.declare_publisher(k, congestion_control=block) for k in keys}
            for rate in [*rates, None]:
                count = round((rate or FLAT_OUT_RATE_HZ) * seconds)
                messages = stack_messages(count)
                path = Path(tmp) / f"rate-{rate or 'max'}.mcap"
                achieved, recorded_rate, lost = sustained_run(recorder, publishers, path, messages, rate)
                label = "flat out" if rate is None else f"{rate:,.0f}/s"
                print(
                    f"   target {label:>10}: published {achieved:>9,.0f} msg/s, recorded {recorded_rate:>9,.0f} "
                    f"msg/s = {recorded_rate / NORMAL_RATE_HZ:5.1f}x normal, lost {lost} of {count}"
                )
                runs.append(
                    {
                        "target_msg_per_s": rate,
                        "messages": count,
                        "published_msg_per_s": achieved,
                        "recorded_msg_per_s": recorded_rate,
                        "times_normal": recorded_rate / NORMAL_RATE_HZ,
                        "lost": lost,
                    }
                )
        finally:
            recorder.close()
    return runs


def client_config(endpoint: str) -> zenoh.Config:
    """A client of ``endpoint`` with multicast scouting off (the services' own flags)."""
    parser = argparse.ArgumentParser()
    add_service_flags(parser)
    return zenoh_config(parser.parse_args(["--connect", endpoint]))


def main(argv: list[str] | None = None) -> int:
    """Run both parts, print the table and write the results file."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(prog="python -m bench recorder", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="writer runs per side (default 5)")
    parser.add_argument("--messages", type=int, default=60_000, help="messages per writer run (default 60000)")
    parser.add_argument("--rates", default="1500,15000,30000,45000", help="publish rates, msg/s, comma-separated")
    parser.add_argument("--seconds", type=float, default=3.0, help="seconds of publishing per rate (default 3)")
    add_results_flags(parser, "recorder")
    args = parser.parse_args(argv)
    run = Run("recorder", argv, args)
    writer = bench_writer(args.runs, args.messages)
    zenoh_runs = bench_zenoh([float(r) for r in args.rates.split(",")], args.seconds)
    figures = {
        "writer": writer,
        "zenoh": {
            "seconds_per_rate": args.seconds,
            "normal_msg_per_s": NORMAL_RATE_HZ,
            "aim_times_normal": AIM_TIMES_NORMAL,
            "runs": zenoh_runs,
        },
    }
    run.write(figures, pacing=NO_SIM)
    return 0


if __name__ == "__main__":
    sys.exit(main())
