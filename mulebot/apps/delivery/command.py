"""``mulebot deliver``: one delivery in the pybullet sim, start to finish; live status on stderr.

Stages (see :mod:`mulebot.services.mission.machine`): spawn → pick up the parcel from the ground → place it on the
platform → walk the waypoints to the door → take it off → set it down on the doorstep; a safe stance on any
failure. ``--json`` prints the summary (each stage's outcome and sim time, the parcel's final pose against
its goal, top-level ``success``) on stdout. Exit code 0 on success, 1 on a failed mission. ``--record FILE``
writes the whole mission into an MCAP file (:mod:`mulebot.apps.delivery.recording`) that ``mulebot info``,
``replay`` and ``plot`` read; an existing file is never overwritten.

``--gait none`` runs the manipulation in place (the doorstep appears in front of the robot once the parcel is
on the platform); the walk stage then counts as skipped and ``success`` is false.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from mulebot.services.arms.grasp import Parcel
from mulebot.services.mission.run import MissionOptions
from mulebot.services.mission.scenario import DEFAULT_PARCEL, make_scenario
from mulebot.sim.scene import GRIP_MODES


def configure(parser: argparse.ArgumentParser) -> None:
    """The command's flags."""
    parser.add_argument("--seed", type=int, default=0, help="scenario seed: parcel offsets, door distance, step height")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    parser.add_argument(
        "--gait", choices=("walk", "trot", "none"), default="walk", help="walking gait, or none to stay in place"
    )
    parser.add_argument("--grip", choices=GRIP_MODES, default="friction", help="friction grip, or the weld fallback")
    parser.add_argument("--step-height", type=float, default=None, metavar="M", help="doorstep height, m")
    parser.add_argument("--door-distance", type=float, default=None, metavar="M", help="walk length to the door, m")
    parser.add_argument("--parcel-mass", type=float, default=DEFAULT_PARCEL.mass_kg, metavar="KG")
    parser.add_argument("--gui", action="store_true", help="show the pybullet GUI")
    parser.add_argument(
        "--record", type=Path, default=None, metavar="FILE", help="record the whole mission into this MCAP file"
    )


def deliver(args: argparse.Namespace, status: Any = None) -> dict[str, Any]:
    """Run one delivery from parsed flags; return the summary."""
    from mulebot.apps.delivery.sim_backend import SimMissionWorld
    from mulebot.services.mission.run import DeliveryRun
    from mulebot.sim.world import SimWorld  # pybullet only when a delivery runs

    gait = None if args.gait == "none" else args.gait
    parcel = Parcel(DEFAULT_PARCEL.length_m, DEFAULT_PARCEL.width_m, DEFAULT_PARCEL.height_m, args.parcel_mass)
    distance = 0.0 if gait is None else args.door_distance
    scenario = make_scenario(args.seed, parcel, args.step_height, distance)
    say = status or (lambda line: print(f"deliver seed {args.seed}: {line}", file=sys.stderr, flush=True))
    options = MissionOptions(gait=gait)
    if args.record is None:
        with SimWorld(seed=args.seed, gui=args.gui) as world:
            summary = DeliveryRun(SimMissionWorld(world, args.grip), scenario, options, say).run()
        summary["grip"] = args.grip
        return summary
    from mulebot.apps.delivery.recorded_world import RecordedWorld
    from mulebot.apps.delivery.recording import MissionRecorder

    recorder = MissionRecorder(args.record, sys.argv)
    try:
        with RecordedWorld(recorder, seed=args.seed, gui=args.gui) as world:
            mission_world = SimMissionWorld(world, args.grip, recorder.write, recorder.robot)
            summary = DeliveryRun(mission_world, scenario, options, say, recorder.stage_at(world)).run()
    finally:
        recorder.close()
    summary["grip"] = args.grip
    summary["recording"] = str(recorder.path)
    return summary


def run(args: argparse.Namespace) -> int:
    """Run the delivery; 0 when every stage succeeded."""
    summary = deliver(args)
    if args.json:
        print(json.dumps(summary, indent=2))
    return 0 if summary["success"] else 1
