"""``mulebot deliver``: one delivery, start to finish; live stages on stderr.

Stages (see :mod:`mulebot.services.mission.machine`): spawn → pick up the parcel from the ground → place it on the
platform → walk the waypoints to the door → take it off → set it down on the doorstep; a safe stance on any
failure. By default it runs through the stack: the mission service drives the arms and gait services over
Zenoh in real time (:mod:`.client`; ``--connect`` uses a running stack, else it starts one). ``--in-process``
runs the same mission, sim, gait, IK and arms node code in this process on an in-memory bus, lock-step
(:mod:`.in_process`, on :mod:`mulebot.apps.lockstep`): repeatable, what the delivery bench and tests tune against.

``--json`` prints the summary (each stage's outcome and sim time, the parcel's final pose against its goal,
top-level ``success``, ``transport``, ``pacing``) on stdout. Exit code 0 on success, 1 on a failed mission.
``--record FILE`` records ``mulebot/**`` into an MCAP file that ``mulebot info``, ``replay`` and ``plot`` read:
through the stack the recorder service writes it, in process the recorder node on the in-memory bus, stamped
in sim time; an existing file is never overwritten.

``--gait none`` runs the manipulation in place (the doorstep appears in front of the robot once the parcel is
on the platform); the walk stage then counts as skipped and ``success`` is false.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from mulebot.apps.delivery.client import Say, stderr_say
from mulebot.errors import ConfigError
from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.services.mission.scenario import DEFAULT_PARCEL


def configure(parser: argparse.ArgumentParser) -> None:
    """The command's flags."""
    parser.add_argument("--seed", type=int, default=0, help="scenario seed: parcel offsets, door distance, step height")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    parser.add_argument(
        "--gait", choices=("walk", "trot", "none"), default="walk", help="walking gait, or none to stay in place"
    )
    parser.add_argument("--step-height", type=float, default=None, metavar="M", help="doorstep height, m (seeded)")
    parser.add_argument(
        "--door-distance", type=float, default=None, metavar="M", help="walk length to the door, m (seeded)"
    )
    parser.add_argument(
        "--parcel-mass",
        type=float,
        default=DEFAULT_PARCEL.mass_kg,
        metavar="KG",
        help=f"mass of the parcel, kg (default {DEFAULT_PARCEL.mass_kg})",
    )
    parser.add_argument(
        "--record", type=Path, default=None, metavar="FILE", help="record the whole mission into this MCAP file"
    )
    stack = parser.add_argument_group("through the stack (the default)")
    stack.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="ENDPOINT",
        help="use the stack behind this router (mulebot up, compose) instead of starting one",
    )
    stack.add_argument("--robot", default=DEFAULT_ROBOT, help=f"robot id (default {DEFAULT_ROBOT})")
    stack.add_argument(
        "--ready-timeout", type=float, default=120.0, metavar="S", help="wait for the services' tokens (default 120)"
    )
    local = parser.add_argument_group("in process")
    local.add_argument(
        "--in-process", action="store_true", help="run the nodes in this process on an in-memory bus, lock-step"
    )
    local.add_argument("--gui", action="store_true", help="show the pybullet GUI (in process)")


def deliver(args: argparse.Namespace, status: Say | None = None) -> dict[str, Any]:
    """Run one delivery from parsed flags; return the summary."""
    say = status or stderr_say(args.seed)
    if not args.in_process:
        if args.gui:
            raise ConfigError("--gui works only with --in-process")
        from mulebot.apps.delivery.client import deliver_through_stack

        return deliver_through_stack(args, say)
    if args.connect:
        raise ConfigError("--connect and --in-process exclude each other")
    from mulebot.apps.delivery.client import request_of
    from mulebot.apps.delivery.in_process import deliver_in_process
    from mulebot.apps.lockstep import LockstepStack, StackOptions  # pybullet only when a delivery runs

    with LockstepStack(args.robot, StackOptions(seed=args.seed, gui=args.gui, record=args.record)) as stack:
        summary = deliver_in_process(stack, request_of(args), say)
    summary["transport"] = "in_process"
    summary["pacing"] = {
        "lockstep": True,
        "note": "in process: the nodes on an in-memory bus, each sim tick after their answers; no wall clock",
    }
    if args.record is not None:
        summary["recording"] = str(args.record)
    return summary


def run(args: argparse.Namespace) -> int:
    """Run the delivery; 0 when every stage succeeded."""
    summary = deliver(args)
    if args.json:
        print(json.dumps(summary, indent=2))
    return 0 if summary["success"] else 1
