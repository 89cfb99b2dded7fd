"""The IK node: declares the IK queryables and turns ``cmd/feet`` into ``cmd/joints/legs``."""

from __future__ import annotations

import argparse
import threading
from typing import Final

from mulebot.bus import Service, ServiceContext, add_service_flags, declare_json_queryable
from mulebot.bus.context import should_log
from mulebot.schemas.commands import FootTargets
from mulebot.schemas.kinematics import IkArmBatchRequest, IkArmRequest, IkLegBatchRequest, IkLegRequest
from mulebot.schemas.registry import CMD_FEET, CMD_JOINTS, IK_ARM, IK_ARM_BATCH, IK_LEG, IK_LEG_BATCH
from mulebot.services.ik.solve import solve_arm, solve_arm_batch, solve_leg, solve_leg_batch
from mulebot.services.ik.stream import FootStream

NAME: Final = "ik"


def setup(ctx: ServiceContext) -> None:
    """Declare the four IK queryables, the foot-target stream and the leg commands it turns into."""
    declare_json_queryable(ctx, IK_LEG, IkLegRequest, solve_leg)
    declare_json_queryable(ctx, IK_LEG_BATCH, IkLegBatchRequest, solve_leg_batch)
    declare_json_queryable(ctx, IK_ARM, IkArmRequest, solve_arm)
    declare_json_queryable(ctx, IK_ARM_BATCH, IkArmBatchRequest, solve_arm_batch)
    ctx.publisher(CMD_JOINTS["legs"])
    stream = FootStream()
    lock = threading.Lock()

    def on_feet(targets: FootTargets) -> None:
        with lock:
            command, failures = stream.step(targets)
        for failure in failures:
            n = ctx.count(f"stream_error:{failure.error['error']}")
            if should_log(n):
                ctx.log.warning("foot target not solved; leg keeps its last angles", count=n, **failure.error)
        if command is not None:
            ctx.publish(CMD_JOINTS["legs"], command)

    ctx.subscribe(CMD_FEET, FootTargets, on_feet)


def configure(parser: argparse.ArgumentParser) -> None:
    """The IK service's flags: the shared service flags."""
    add_service_flags(parser)


def service(args: argparse.Namespace) -> Service:
    """The IK service; it stamps commands with their targets' stamps, so it follows no clock."""
    return Service(NAME, args, setup, follow_clock=False)


def run(args: argparse.Namespace) -> int:
    """Run the IK service until stopped."""
    return service(args).run()
