"""``mulebot validate``: the report's validation (its section 11), done right.

For every leg and arm: our analytic FK against pybullet's link world positions from the same URDF, at
the report's joint angles and at seeded random ones, and IK round trips (FK → IK → FK). Then the
largest errors. The report's own FK was up to 0.2 m off its simulator and its IK 60-190° off at the hip.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
from dataclasses import asdict, dataclass

from mulebot.robot.kinematics import BranchChoice, arm_ik, foot_in_base_m, leg_ik, tool_in_base
from mulebot.robot.names import ARMS, LEGS, ArmName, LegName, arm_joints, foot_frame, leg_joints, tool_frame
from mulebot.robot.spec import DEFAULT_SPEC
from mulebot.sim.fk_check import PybulletKinematics, position_error_m

REPORT_LEG_CASES_DEG: tuple[tuple[str, float, float], ...] = (
    ("zero (§11.1)", 0.0, 0.0),
    ("stance LF/LR (§11.1)", -39.5, 88.23),
    ("RF (§11.1)", -39.5, 93.39),
    ("RR (§11.1)", -40.1, 99.7),
    ("IK LF/LR (§11.2)", -39.9, 93.9),
    ("IK RF/RR (§11.2)", -40.1, 99.8),
    ("gait stance (§11.3)", -39.53, 93.96),
    ("walk step (§11.3)", -40.7, 99.69),
)
"""Every joint-angle pair the report lists, as (case, hip°, knee°); each is run on all four legs."""


@dataclass(frozen=True)
class Row:
    """One comparison: a limb at one configuration."""

    limb: str
    case: str
    angles_deg: tuple[float, ...]
    ours_m: tuple[float, float, float]
    pybullet_m: tuple[float, float, float]
    fk_error_m: float
    ik_error_m: float
    ik_angle_error_rad: float


def _leg_row(pb: PybulletKinematics, leg: LegName, case: str, angles: tuple[float, float]) -> Row:
    names = leg_joints(leg)
    pb.set_joints(dict(zip(names, angles, strict=True)))
    ours = foot_in_base_m(leg, *angles)
    theirs = pb.frame_pose(foot_frame(leg))[0]
    solution = leg_ik(leg, ours, BranchChoice(current_rad=dict(zip(names, angles, strict=True))))
    back = foot_in_base_m(leg, solution.angles_rad[0], solution.angles_rad[1])
    return Row(
        leg,
        case,
        tuple(math.degrees(a) for a in angles),
        ours,
        theirs,
        position_error_m(ours, theirs),
        position_error_m(back, ours),
        _angle_error(solution.angles_rad, angles),
    )


def _arm_row(pb: PybulletKinematics, arm: ArmName, case: str, angles: tuple[float, float, float]) -> Row:
    names = arm_joints(arm)
    pb.set_joints(dict(zip(names, angles, strict=True)))
    ours, pitch = tool_in_base(arm, angles)
    theirs = pb.frame_pose(tool_frame(arm))[0]
    solution = arm_ik(arm, ours, pitch, BranchChoice(current_rad=dict(zip(names, angles, strict=True))))
    back, _ = tool_in_base(arm, (solution.angles_rad[0], solution.angles_rad[1], solution.angles_rad[2]))
    return Row(
        f"{arm}_arm",
        case,
        tuple(math.degrees(a) for a in angles),
        ours,
        theirs,
        position_error_m(ours, theirs),
        position_error_m(back, ours),
        _angle_error(solution.angles_rad, angles),
    )


def _angle_error(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    return max(abs(math.remainder(x - y, math.tau)) for x, y in zip(a, b, strict=True))


def collect_rows(n_random: int, seed: int) -> list[Row]:
    """All rows: the report's cases on every leg, zero on every arm, plus ``n_random`` per limb."""
    rng = random.Random(seed)
    lg, a = DEFAULT_SPEC.leg, DEFAULT_SPEC.arm
    rows: list[Row] = []
    with PybulletKinematics() as pb:
        for leg in LEGS:
            for case, hip_deg, knee_deg in REPORT_LEG_CASES_DEG:
                rows.append(_leg_row(pb, leg, case, (math.radians(hip_deg), math.radians(knee_deg))))
            for i in range(n_random):
                angles = (
                    rng.uniform(lg.hip_limit.lower, lg.hip_limit.upper),
                    rng.uniform(lg.knee_limit.lower, lg.knee_limit.upper),
                )
                rows.append(_leg_row(pb, leg, f"random {i}", angles))
        for arm in ARMS:
            rows.append(_arm_row(pb, arm, "zero (report's arms)", (0.0, 0.0, 0.0)))
            for i in range(n_random):
                angles3 = (
                    rng.uniform(a.shoulder_limit.lower, a.shoulder_limit.upper),
                    rng.uniform(a.elbow_limit.lower, a.elbow_limit.upper),
                    rng.uniform(a.wrist_limit.lower, a.wrist_limit.upper),
                )
                rows.append(_arm_row(pb, arm, f"random {i}", angles3))
    return rows


def _fmt_vec(v: tuple[float, ...]) -> str:
    return "(" + ", ".join(f"{x:+.5f}" for x in v) + ")"


def render_table(rows: list[Row], shown_random: int) -> str:
    """The human-readable report: one table per limb, then the largest errors."""
    lines = []
    header = (
        f"{'case':<22} {'angles (deg)':<34} {'our FK (m)':<31} {'pybullet (m)':<31} "
        f"{'FK |Δ| m':>9} {'IK→FK |Δ| m':>12} {'IK Δq rad':>9}"
    )
    for limb in [*LEGS, *(f"{a}_arm" for a in ARMS)]:
        lines += ["", f"== {limb} ==", header]
        shown = 0
        for row in (r for r in rows if r.limb == limb):
            if row.case.startswith("random"):
                shown += 1
                if shown > shown_random:
                    continue
            lines.append(
                f"{row.case:<22} {_fmt_vec(row.angles_deg):<34} {_fmt_vec(row.ours_m):<31} "
                f"{_fmt_vec(row.pybullet_m):<31} {row.fk_error_m:9.1e} {row.ik_error_m:12.1e} "
                f"{row.ik_angle_error_rad:9.1e}"
            )
    lines += [
        "",
        f"Largest errors over {len(rows)} configurations:",
        f"  FK vs pybullet:        {max(r.fk_error_m for r in rows):.2e} m",
        f"  IK round trip (FK):    {max(r.ik_error_m for r in rows):.2e} m",
        f"  IK round trip (angle): {max(r.ik_angle_error_rad for r in rows):.2e} rad",
        "  (the report: FK up to 0.2 m off its simulator, IK hip angles 60-190° off)",
    ]
    return "\n".join(lines)


def configure(parser: argparse.ArgumentParser) -> None:
    """Options: how many random configurations, the seed, JSON output."""
    parser.add_argument(
        "--random",
        type=int,
        default=1000,
        metavar="N",
        help="random configurations per limb, within joint limits (default 1000)",
    )
    parser.add_argument("--show", type=int, default=3, metavar="K", help="random rows shown per limb (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random configurations (default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=1e-9,
        metavar="M",
        help="fail (exit 1) if any error exceeds this many metres (default 1e-9)",
    )


def run(args: argparse.Namespace) -> int:
    """Print the comparison; exit 1 if any error exceeds the tolerance."""
    if args.random < 0:
        print("mulebot validate: --random must be ≥ 0", file=sys.stderr)
        return 2
    rows = collect_rows(args.random, args.seed)
    worst_fk = max(r.fk_error_m for r in rows)
    worst_ik = max(r.ik_error_m for r in rows)
    if args.json:
        print(
            json.dumps(
                {
                    "configurations": len(rows),
                    "max_fk_error_m": worst_fk,
                    "max_ik_error_m": worst_ik,
                    "max_ik_angle_error_rad": max(r.ik_angle_error_rad for r in rows),
                    "report_cases": [asdict(r) for r in rows if not r.case.startswith("random")],
                }
            )
        )
    else:
        print(render_table(rows, args.show))
    return 0 if max(worst_fk, worst_ik) <= args.tolerance else 1
