"""The IK node: declares the IK queryables and turns ``cmd/feet`` into ``cmd/joints/legs``."""

from __future__ import annotations

import argparse
import threading

from mulebot.bus import ServiceContext, add_service_flags, declare_json_queryable, run_service
from mulebot.bus.context import should_log
from mulebot.schemas.commands import FootTargets
from mulebot.schemas.kinematics import IkArmBatchRequest, IkArmRequest, IkLegBatchRequest, IkLegRequest
from mulebot.schemas.registry import CMD_FEET, CMD_JOINTS, IK_ARM, IK_ARM_BATCH, IK_LEG, IK_LEG_BATCH
from mulebot.services.ik.solve import solve_arm, solve_arm_batch, solve_leg, solve_leg_batch
from mulebot.services.ik.stream import FootStream

NAME = "ik"


def setup(ctx: ServiceContext) -> None:
    """Declare the four IK queryables and the foot-target stream."""
    declare_json_queryable(ctx, IK_LEG, IkLegRequest, solve_leg)
    declare_json_queryable(ctx, IK_LEG_BATCH, IkLegBatchRequest, solve_leg_batch)
    declare_json_queryable(ctx, IK_ARM, IkArmRequest, solve_arm)
    declare_json_queryable(ctx, IK_ARM_BATCH, IkArmBatchRequest, solve_arm_batch)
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


def run(args: argparse.Namespace) -> int:
    """Run the IK service until stopped. It stamps commands with their targets' stamps, so needs no clock."""
    return run_service(NAME, args, setup, follow_clock=False)
