"""``mulebot replay FILE``: publish a recording back onto Zenoh with its original timing.

The schedule (:mod:`.schedule`) gives each message a due time after the start; a player
thread sleeps until ``start + due`` on the monotonic clock (so sleeps never add up) and puts the
recorded payload with congestion control BLOCK (a fast burst is slowed, never dropped). A progress line
goes to stderr every couple of seconds. The service exits when the recording is played out (never with
``--loop``), or on SIGTERM / Ctrl-C.
"""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path
from typing import Final

import zenoh

from mulebot.bus import Service, ServiceContext, add_service_flags
from mulebot.errors import RecordingError
from mulebot.services.recorder.keyfilter import KeyFilter
from mulebot.services.recorder.reader import RecordedMessage, iter_messages
from mulebot.services.replay.schedule import ReplayOptions, Scheduled, parse_remap, remap_key, schedule, select

PROGRESS_EVERY_S: Final = 2.0


def configure(parser: argparse.ArgumentParser) -> None:
    """Flags of ``mulebot replay`` (plus the shared service flags)."""
    add_service_flags(parser)
    parser.add_argument("file", type=Path, help="the .mcap recording (finished or not)")
    parser.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1: real time)")
    parser.add_argument("--fast", action="store_true", help="publish as fast as possible, ignoring timing")
    parser.add_argument("--loop", action="store_true", help="play the window again and again")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S", help="skip the first S seconds")
    parser.add_argument("--duration", type=float, default=None, metavar="S", help="play S seconds of recording")
    parser.add_argument("--include", action="append", default=[], metavar="KEYEXPR", help="replay only these keys")
    parser.add_argument("--exclude", action="append", default=[], metavar="KEYEXPR", help="skip these keys")
    parser.add_argument(
        "--remap", action="append", default=[], metavar="FROM=TO",
        help="rewrite a key prefix, repeatable, e.g. mulebot/mule1/=mulebot/mule2/",
    )  # fmt: skip


def options_of(args: argparse.Namespace) -> ReplayOptions:
    """The replay options of the flags."""
    return ReplayOptions(
        rate=args.rate,
        fast=args.fast,
        loop=args.loop,
        start_offset_s=args.start_offset,
        duration_s=args.duration,
        keys=KeyFilter.of(args.include, args.exclude),
        remap=tuple(parse_remap(r) for r in args.remap),
    )


class Player:
    """Plays a schedule on a thread; the context undeclares it (stop, join) at close, then its publishers."""

    def __init__(self, messages: list[RecordedMessage], options: ReplayOptions) -> None:
        self.messages = messages
        self.options = options
        self.window = select(messages, options)
        self.published = 0
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._thread: threading.Thread | None = None

    def setup(self, ctx: ServiceContext) -> None:
        """Declare a publisher of every key to play, then start the player thread.

        The publishers are declared before the clock starts, so the first put is on time, and BLOCK on every
        key, so a fast burst is slowed, never dropped.
        """
        ctx.keep(self)
        keys = sorted({remap_key(m.key, self.options.remap) for m in self.window})
        block = zenoh.CongestionControl.BLOCK
        self._publishers = {key: ctx.publisher(key, congestion_control=block) for key in keys}
        ctx.log.info("replaying", messages=len(self.window), keys=keys)
        self._thread = threading.Thread(target=self._play, args=(ctx,), name="replay-player", daemon=True)
        self._thread.start()

    def _play(self, ctx: ServiceContext) -> None:
        try:
            start_ns = time.monotonic_ns()
            next_progress = time.monotonic() + PROGRESS_EVERY_S
            for item in schedule(self.messages, self.options):
                wait_ns = start_ns + item.due_ns - time.monotonic_ns()
                if (wait_ns > 0 and ctx.stop.wait(wait_ns / 1e9)) or ctx.stop.is_set():
                    return
                self._publishers[item.key].put(item.payload)
                self.published += 1
                if time.monotonic() >= next_progress:
                    next_progress += PROGRESS_EVERY_S
                    self._progress(ctx, item, start_ns)
            ctx.log.info("replay done", published=self.published)
            ctx.shutdown(0)
        except Exception:
            ctx.log.exception("replay failed", published=self.published)
            ctx.shutdown(1)

    def _progress(self, ctx: ServiceContext, item: Scheduled, start_ns: int) -> None:
        total = len(self.window)
        percent = 100.0 * (item.index + 1) / total
        recording_s = (item.log_time_ns - self.window[0].log_time_ns) / 1e9
        span_s = (self.window[-1].log_time_ns - self.window[0].log_time_ns) / 1e9
        elapsed_s = (time.monotonic_ns() - start_ns) / 1e9
        line = f"{percent:5.1f}% {item.index + 1}/{total} msgs t={recording_s:.1f}/{span_s:.1f} s pass {item.loop}"
        ctx.log.info(line, percent=percent, published=self.published, elapsed_s=elapsed_s, loop=item.loop)

    def undeclare(self) -> None:
        """Join the player thread (the context's stop is already set); the context undeclares the publishers."""
        if self._thread is not None:
            self._thread.join()


def service(args: argparse.Namespace) -> Service:
    """The replay of ``args.file`` (RecordingError if there is none); it keeps the recording's own timing, so it
    follows no clock."""
    if not args.file.is_file():
        raise RecordingError(f"{str(args.file)!r} does not exist", path=str(args.file))
    player = Player(list(iter_messages(args.file)), options_of(args))
    return Service("replay", args, player.setup, follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Replay ``args.file``; exit 0 when it is played out."""
    return service(args).run()
