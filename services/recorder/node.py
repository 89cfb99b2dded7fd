"""``mulebot record``: the recorder service. Subscribes ``mulebot/**`` (or ``--include``/``--exclude``) into MCAP.

Recording starts at launch into ``--out`` (default ``recordings/<robot>-<UTC time>.mcap``) and is
controlled with the query ``mulebot/<robot>/recorder/control`` (RecorderControlRequest -> RecorderStatus:
start, stop, split, status). A later start without a path writes a new timestamped file next to
``--out``. Samples are written from Zenoh's callback threads (so a slow disk pushes back on BLOCK
publishers instead of dropping); a ticker thread flushes the open chunk twice a second and logs a status
line every few seconds. SIGTERM or Ctrl-C finishes the file; so does any exit, in ``finally``.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Final

import zenoh

from mulebot.bus import Service, ServiceContext, add_service_flags, declare_json_queryable
from mulebot.bus.context import should_log
from mulebot.schemas.recorder import RecorderControlRequest, RecorderStatus
from mulebot.schemas.registry import RECORDER_CONTROL
from mulebot.services.recorder.keyfilter import KeyFilter, check_keyexpr
from mulebot.services.recorder.provenance import provenance
from mulebot.services.recorder.session import RecorderSession, default_path
from mulebot.services.recorder.writer import SplitPolicy

DEFAULT_INCLUDE: Final = "mulebot/**"
DEFAULT_DIR: Final = Path("recordings")
TICK_S: Final = 0.1
STATUS_EVERY_S: Final = 5.0


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot record`` (plus the shared service flags)."""
    add_service_flags(parser)
    parser.add_argument(
        "--include", action="append", default=[], metavar="KEYEXPR",
        help=f"record keys matching KEYEXPR, repeatable (default: {DEFAULT_INCLUDE})",
    )  # fmt: skip
    parser.add_argument("--exclude", action="append", default=[], metavar="KEYEXPR", help="skip keys, repeatable")
    parser.add_argument(
        "--out", type=Path, default=None, help="the .mcap file (default: recordings/<robot>-<UTC time>.mcap)"
    )
    parser.add_argument("--split-size-mb", type=float, default=None, help="start a new numbered part after N MB")
    parser.add_argument("--split-duration-s", type=float, default=None, help="start a new part after S seconds")


def split_policy(args: argparse.Namespace) -> SplitPolicy:
    """The split policy of the flags."""
    size = None if args.split_size_mb is None else round(args.split_size_mb * 1e6)
    duration = None if args.split_duration_s is None else round(args.split_duration_s * 1e9)
    return SplitPolicy(max_bytes=size, max_duration_ns=duration)


class RecorderNode:
    """Adapts a :class:`RecorderSession` to Zenoh: subscribers, the control queryable, the ticker thread.

    ``now_ns`` stamps the log times: the wall clock (UTC ns) for the service; a lock-step run in one process
    passes the sim clock, so its file is stamped in sim time as its messages are.
    """

    def __init__(self, args: argparse.Namespace, now_ns: Callable[[], int] = time.time_ns) -> None:
        self.now_ns = now_ns
        self.include = tuple(check_keyexpr(e) for e in (args.include or [DEFAULT_INCLUDE]))
        self.exclude = KeyFilter.of((), args.exclude)
        self.first_path: Path | None = args.out
        directory = DEFAULT_DIR if args.out is None else args.out.parent
        robot: str = args.robot
        self.session = RecorderSession(
            provenance(sys.argv, robot),
            split_policy(args),
            lambda now_ns: default_path(directory, robot, now_ns),
            on_unknown_key=self._on_unknown_key,
        )
        self._ticker: threading.Thread | None = None
        self._ctx: ServiceContext | None = None

    def setup(self, ctx: ServiceContext) -> None:
        """Start recording, then declare the subscribers and the control queryable."""
        self._ctx = ctx
        ctx.keep(self)  # undeclared last: after the subscribers are gone, finish the file
        path = self.session.start(self.now_ns(), self.first_path)
        ctx.log.info("recording", path=str(path), include=list(self.include), exclude=list(self.exclude.exclude))
        for index, expr in enumerate(self.include):
            ctx.declare_subscriber(expr, self._on_sample_for(ctx, self.include[:index]))
        declare_json_queryable(ctx, RECORDER_CONTROL, RecorderControlRequest, self.control)
        self._ticker = threading.Thread(target=self._tick_loop, args=(ctx,), name="recorder-ticker", daemon=True)
        self._ticker.start()

    def _on_sample_for(self, ctx: ServiceContext, earlier: tuple[str, ...]) -> Callable[[zenoh.Sample], None]:
        """The callback of one include subscriber; a key that an earlier include matches is left to that one."""
        seen_by_earlier = KeyFilter(include=earlier) if earlier else None

        def on_sample(sample: zenoh.Sample) -> None:
            key = str(sample.key_expr)
            if (seen_by_earlier is not None and seen_by_earlier(key)) or not self.exclude(key):
                return
            info = sample.source_info
            source = None if info is None else (str(info.source_id), int(info.source_sn))
            try:
                self.session.receive(key, sample.payload.to_bytes(), self.now_ns(), source)
            except Exception:
                if should_log(ctx.count("write_error")):
                    ctx.log.exception("cannot write a sample; stopping", key=key)
                ctx.shutdown(1)

        return on_sample

    def _on_unknown_key(self, key: str) -> None:
        if self._ctx is not None:
            self._ctx.log.warning("recording a key that no registered pattern matches, with schema {}", key=key)

    def control(self, request: RecorderControlRequest) -> RecorderStatus:
        """The control queryable's handler."""
        status = self.session.control(request, self.now_ns())
        if self._ctx is not None and request.op != "status":
            self._ctx.log.info("control", op=request.op, path=status.path, recording=status.recording)
        return status

    def _tick_loop(self, ctx: ServiceContext) -> None:
        next_status = time.monotonic() + STATUS_EVERY_S
        while not ctx.stop.wait(TICK_S):
            self.session.tick(self.now_ns())
            if time.monotonic() >= next_status:
                next_status += STATUS_EVERY_S
                self._log_status(ctx)

    def _log_status(self, ctx: ServiceContext) -> None:
        s = self.session.status(self.now_ns())
        if s.recording:
            line = f"{s.messages} msgs {s.bytes / 1e6:.2f} MB {s.rate_hz:.0f} Hz dropped {s.dropped} gaps {s.gaps}"
            ctx.log.info(line, **s.model_dump())

    def undeclare(self) -> None:
        """Called by the context at close, after the subscribers: stop the ticker and finish the file."""
        if self._ticker is not None:
            self._ticker.join()
        self.session.stop()


def service(args: argparse.Namespace, node: RecorderNode) -> Service:
    """The recorder service of ``node``; it logs wall time, so it follows no clock (it records the clock)."""
    return Service("recorder", args, node.setup, follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Record until SIGTERM/Ctrl-C (or a write error, exit code 1); the file is finished in any case."""
    node = RecorderNode(args)
    try:
        return service(args, node).run()
    finally:
        node.session.stop()
