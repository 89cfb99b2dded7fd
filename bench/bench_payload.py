"""Payload ride: a parcel on the platform through 5 m of trot, measured in the sim.

The parcel (default: the mission's 0.10 x 0.20 x 0.12 m, 0.5 kg box) is placed on the platform tray of the
standing robot; after 1 s of stand the robot trots at ``--speed`` on the in-process chain (the sim, gait
and IK nodes on the in-memory bus, as ``python -m bench walk``) with the gait's CoM set for the
payload (:func:`mulebot.services.arms.payload.payload_com_shift`), until its base has covered ``--distance``
along x. Printed: the distance, the parcel's largest slide on the tray (in the base frame), whether it
stayed on the tray, and whether the robot fell.

The chain is lock-step (the sim steps once the controller has answered) and deterministic on flat ground,
so one run is the measurement. Results: ``bench/results/payload.json`` (:mod:`bench.results`).

``python -m bench payload [--mass KG] [--speed M_S] [--distance M] [--seed N] [--results FILE]``
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from typing import Any

from bench.results import LOCKSTEP_IN_PROCESS, Run, add_results_flags
from mulebot.apps.simloop import chain_stack, run_chain
from mulebot.robot.pose import safe_stand_targets
from mulebot.robot.rotations import quat_conjugate, rotate
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.schemas.state import BaseState
from mulebot.services.analysis.summary import WalkAnalyzer
from mulebot.services.arms.payload import payload_com_shift
from mulebot.services.gait.com import com_in_base_m, stand_com_x_m
from mulebot.services.gait.planner import Command, PlannerConfig
from mulebot.services.mission.scenario import DEFAULT_PARCEL
from mulebot.sim.scene import add_parcel, parcel_pose

STAND_S = 1.0
SAFETY_S = 40.0
"""Sim seconds after which the run stops even if the distance was not covered."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m bench payload", description=__doc__.splitlines()[0])
    parser.add_argument("--mass", type=float, default=DEFAULT_PARCEL.mass_kg, help="parcel mass, kg (default 0.5)")
    parser.add_argument("--speed", type=float, default=0.3, help="trot speed, m/s (default 0.3)")
    parser.add_argument("--distance", type=float, default=5.0, help="distance to cover, m (default 5)")
    parser.add_argument("--seed", type=int, default=0)
    add_results_flags(parser, "payload")
    return parser


def _in_base(point_m: tuple[float, float, float], base: BaseState) -> tuple[float, float, float]:
    """A world point in the base frame."""
    offset = tuple(p - b for p, b in zip(point_m, base.position_m, strict=True))
    return rotate(quat_conjugate(base.orientation_xyzw), (offset[0], offset[1], offset[2]))


def ride(args: argparse.Namespace) -> dict[str, Any]:
    """The ride: the parcel's largest slide and lowest centre in the base frame, and the walk's summary."""
    parcel_size = (DEFAULT_PARCEL.length_m, DEFAULT_PARCEL.width_m, DEFAULT_PARCEL.height_m)
    on_tray_z_m = DEFAULT_SPEC.platform_top_z_m + 0.5 * DEFAULT_PARCEL.height_m  # parcel centre, base frame
    robot_com = com_in_base_m(safe_stand_targets(DEFAULT_SPEC))
    shift = payload_com_shift(robot_com, DEFAULT_SPEC.total_mass_kg, args.mass, (0.0, 0.0, on_tray_z_m))
    config = PlannerConfig(com_x_m=stand_com_x_m() + shift[0])
    trot = Command(gait="trot", vx_m_s=args.speed)
    with chain_stack(seed=args.seed, config=config) as stack:
        world = stack.world
        start = world.base_state().position_m
        parcel = add_parcel(world, parcel_size, args.mass, (start[0], start[1], start[2] + on_tray_z_m + 0.002))
        analyzer = WalkAnalyzer(start_s=STAND_S)
        max_slide_m, min_z_m = 0.0, math.inf
        rest: tuple[float, float] | None = None
        covered = 0.0
        for key, message, stamp in run_chain(stack, lambda t: trot if t >= STAND_S else Command(), SAFETY_S):
            analyzer.feed(key, message, stamp)
            if not isinstance(message, BaseState):
                continue
            rel = _in_base(parcel_pose(world, parcel)[0], message)
            if rest is None and stamp >= STAND_S * 1e9:
                rest = (rel[0], rel[1])
            if rest is not None:
                max_slide_m = max(max_slide_m, math.hypot(rel[0] - rest[0], rel[1] - rest[1]))
                min_z_m = min(min_z_m, rel[2])
            covered = message.position_m[0] - start[0]
            if covered >= args.distance:
                break
    summary = analyzer.summary()
    return {
        "mass_kg": args.mass,
        "speed_m_s": args.speed,
        "distance_target_m": args.distance,
        "seed": args.seed,
        "covered_m": covered,
        "duration_s": summary.duration_s,
        "mean_speed_m_s": summary.mean_speed_m_s,
        "max_slide_m": max_slide_m,
        "tray_room_fore_aft_m": 0.5 * DEFAULT_SPEC.body.platform_length_m - 0.5 * DEFAULT_PARCEL.length_m,
        "lowest_centre_above_base_m": min_z_m,
        "resting_centre_above_base_m": on_tray_z_m,
        "stayed_on_tray": min_z_m > on_tray_z_m - 0.02,
        "fell": summary.fell,
        "max_roll_rad": summary.max_roll_rad,
        "max_pitch_rad": summary.max_pitch_rad,
        "lateral_drift_m": summary.lateral_drift_m,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ride, print its measurements and write the results file; exit 0 (this is a measurement)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    run = Run("payload", argv, args)
    f = ride(args)
    print(
        f"payload {f['mass_kg']:g} kg, trot {f['speed_m_s']:g} m/s: covered {f['covered_m']:.2f} m "
        f"(target {f['distance_target_m']:g} m) in {f['duration_s']:.1f} s, mean {f['mean_speed_m_s']:.3f} m/s"
    )
    print(
        f"  parcel: largest slide on the tray {1000 * f['max_slide_m']:.1f} mm (room fore/aft "
        f"±{1000 * f['tray_room_fore_aft_m']:.0f} mm); lowest centre {1000 * f['lowest_centre_above_base_m']:.1f} mm "
        f"above base_link (resting: {1000 * f['resting_centre_above_base_m']:.1f} mm); "
        f"{'stayed on the tray' if f['stayed_on_tray'] else 'FELL OFF the tray'}"
    )
    print(
        f"  robot: fell={f['fell']}, max roll {math.degrees(f['max_roll_rad']):.1f}°, "
        f"max pitch {math.degrees(f['max_pitch_rad']):.1f}°, lateral drift {f['lateral_drift_m']:+.3f} m"
    )
    run.write(f, pacing=LOCKSTEP_IN_PROCESS)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
