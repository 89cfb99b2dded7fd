"""The FK node: declares ``mulebot/fk`` and turns ``state/joints`` into ``state/frames``."""

from __future__ import annotations

import argparse
from typing import Final

from mulebot.bus import Service, ServiceContext, add_service_flags, declare_json_queryable
from mulebot.bus.context import should_log
from mulebot.errors import MulebotError
from mulebot.schemas.kinematics import FkRequest
from mulebot.schemas.registry import FK, STATE_FRAMES, STATE_JOINTS
from mulebot.schemas.state import JointState
from mulebot.services.fk.frames import frame_states, solve_fk

NAME: Final = "fk"


def setup(ctx: ServiceContext) -> None:
    """Declare the FK queryable, the joint-state stream and the frame states it turns into."""
    declare_json_queryable(ctx, FK, FkRequest, solve_fk)
    ctx.publisher(STATE_FRAMES)

    def on_joints(state: JointState) -> None:
        try:
            frames = frame_states(state)
        except MulebotError as exc:
            n = ctx.count(f"stream_error:{exc.code}")
            if should_log(n):
                ctx.log.warning("joint state has no FK", count=n, **exc.to_dict())
            return
        if frames is not None:
            ctx.publish(STATE_FRAMES, frames)

    ctx.subscribe(STATE_JOINTS, JointState, on_joints)


def configure(parser: argparse.ArgumentParser) -> None:
    """The FK service's flags: the shared service flags."""
    add_service_flags(parser)


def service(args: argparse.Namespace) -> Service:
    """The FK service; frames carry their joint state's stamp, so it follows no clock."""
    return Service(NAME, args, setup, follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Run the FK service until stopped."""
    return service(args).run()
