"""The FK node: declares ``mulebot/fk`` and turns the joints of ``state/snapshot`` into ``state/frames``.

Frame states are derived data (the joint states they come from are on the bus and in every recording, and the
query gives the frames of any joint state), so the node makes them only while some subscriber matches
``state/frames``, from the sim's snapshots (the observers' stream, at the sim's ``--snapshot-hz``, not the
joint states' full rate), at ``--frames-rate-hz`` of message time (:class:`mulebot.bus.rate.StampRate`); a
snapshot that is not due is dropped on its stamp, before it is decoded.
"""

from __future__ import annotations

import argparse
from typing import Final

from mulebot.bus import Service, ServiceContext, add_service_flags, declare_json_queryable
from mulebot.bus.context import should_log
from mulebot.bus.rate import StampRate
from mulebot.bus.service import Setup
from mulebot.errors import MulebotError
from mulebot.schemas.kinematics import FkRequest
from mulebot.schemas.registry import FK, STATE_FRAMES, STATE_SNAPSHOT
from mulebot.schemas.state import StateSnapshot
from mulebot.services.fk.frames import frame_states, solve_fk

NAME: Final = "fk"
DEFAULT_FRAMES_RATE_HZ = 50.0
"""A monitoring and plotting rate: what Foxglove plots and a live view need (and the sim's default snapshot
rate); a client that needs the frames of every joint state asks the ``mulebot/fk`` query for them."""


def build_setup(args: argparse.Namespace) -> Setup:
    """The node's setup for ``args``: the FK queryable, the snapshot stream and the frame states it feeds."""
    rate = StampRate(args.frames_rate_hz)

    def setup(ctx: ServiceContext) -> None:
        declare_json_queryable(ctx, FK, FkRequest, solve_fk)
        ctx.publisher(STATE_FRAMES)

        def on_snapshot(snapshot: StateSnapshot) -> None:
            if not rate.due(snapshot.stamp_ns):
                return
            try:
                frames = frame_states(snapshot.joints)
            except MulebotError as exc:
                n = ctx.count(f"stream_error:{exc.code}")
                if should_log(n):
                    ctx.log.warning("joint state has no FK", count=n, **exc.to_dict())
                return
            if frames is not None:
                ctx.publish(STATE_FRAMES, frames)

        ctx.subscribe(
            STATE_SNAPSHOT, StateSnapshot, on_snapshot, when=lambda: ctx.matched(STATE_FRAMES), wants=rate.would
        )

    return setup


def configure(parser: argparse.ArgumentParser) -> None:
    """The FK service's flags: the shared service flags and the frame states' rate."""
    add_service_flags(parser)
    parser.add_argument(
        "--frames-rate-hz", type=_rate_hz, default=DEFAULT_FRAMES_RATE_HZ,
        help=f"state/frames rate, Hz of message time, at most the sim's --snapshot-hz; 0: one per snapshot "
        f"(default {DEFAULT_FRAMES_RATE_HZ:g})",
    )  # fmt: skip


def _rate_hz(text: str) -> float:
    try:
        hz = float(text)
        StampRate(hz)
    except (ValueError, MulebotError) as exc:
        raise argparse.ArgumentTypeError(f"must be 0 or a positive rate in Hz, got {text!r}") from exc
    return hz


def service(args: argparse.Namespace) -> Service:
    """The FK service; frames carry their joint state's stamp, so it follows no clock."""
    return Service(NAME, args, build_setup(args), follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Run the FK service until stopped."""
    return service(args).run()
