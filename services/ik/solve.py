"""The IK service's pure core: query models in, reply models out, all math from :mod:`mulebot.robot.kinematics`.

Scalar queries raise the solver's typed errors (the node turns them into error replies). Batch queries
never raise for a bad item: it becomes a null position and a :class:`BatchFailure` with the same code.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from mulebot.robot.kinematics import (
    BatchSolution,
    BranchChoice,
    IkStatus,
    arm_ik,
    arm_ik_batch,
    foot_in_base_m,
    leg_ik,
    leg_ik_batch,
    tool_in_base,
)
from mulebot.robot.limb import FloatArray, Vec3
from mulebot.schemas.kinematics import (
    BatchFailure,
    IkArmBatchReply,
    IkArmBatchRequest,
    IkArmReply,
    IkArmRequest,
    IkLegBatchReply,
    IkLegBatchRequest,
    IkLegReply,
    IkLegRequest,
)


def solve_leg(request: IkLegRequest) -> IkLegReply:
    """Hip and knee for the request's foot target, with the FK residual of the answer."""
    solution = leg_ik(request.leg, request.foot, BranchChoice(request.branch, request.current))
    hip_rad, knee_rad = solution.angles_rad
    residual_m = math.dist(foot_in_base_m(request.leg, hip_rad, knee_rad), request.foot)
    return IkLegReply(leg=request.leg, joints=solution.joints(), branch=solution.branch, residual_m=residual_m)  # type: ignore[arg-type]


def solve_arm(request: IkArmRequest) -> IkArmReply:
    """Shoulder, elbow and wrist for the request's tool target and pitch, with the FK residual."""
    solution = arm_ik(request.arm, request.tool, request.pitch_rad, BranchChoice(request.branch, request.current))
    shoulder, elbow, wrist = solution.angles_rad
    tool_m, _pitch = tool_in_base(request.arm, (shoulder, elbow, wrist))
    return IkArmReply(
        arm=request.arm,
        joints=solution.joints(),
        branch=solution.branch,  # type: ignore[arg-type]
        pitch_rad=solution.pitch_rad,
        residual_m=math.dist(tool_m, request.tool),
    )


def as_array(points: Sequence[Vec3]) -> FloatArray:
    """Points (N, 3) from a list of 3-tuples, faster than ``np.array`` on tuples."""
    flat = np.fromiter(itertools.chain.from_iterable(points), dtype=np.float64, count=3 * len(points))
    return flat.reshape(len(points), 3)


def batch_positions(solution: BatchSolution, limb: str) -> tuple[list[list[float] | None], list[BatchFailure]]:
    """Angles per item (None where it failed) and one failure entry per failed item."""
    positions: list[list[float] | None] = solution.angles_rad.tolist()
    failures = []
    for index in np.flatnonzero(~solution.ok).tolist():
        status = IkStatus(int(solution.status[index]))
        distance_m = float(solution.distance_m[index])
        detail = f" by {distance_m:.6f} m" if status in (IkStatus.UNREACHABLE, IkStatus.OUT_OF_PLANE) else ""
        positions[index] = None
        failures.append(
            BatchFailure(
                index=index,
                error=status.code,
                message=f"{limb}: item {index} failed: {status.code}{detail}",
                distance_m=distance_m if detail else None,
            )
        )
    return positions, failures


def solve_leg_batch(request: IkLegBatchRequest) -> IkLegBatchReply:
    """Hip and knee for every foot target of the request (vectorised)."""
    solution = leg_ik_batch(request.leg, as_array(request.feet), branch=request.branch)
    positions, failures = batch_positions(solution, request.leg)
    return IkLegBatchReply(
        leg=request.leg,
        joint_names=solution.joint_names,  # type: ignore[arg-type]
        positions_rad=positions,  # type: ignore[arg-type]
        failures=failures,
    )


def solve_arm_batch(request: IkArmBatchRequest) -> IkArmBatchReply:
    """Shoulder, elbow and wrist for every tool target of the request (vectorised)."""
    pitch = np.asarray(request.pitch_rad, dtype=np.float64) if request.pitch_rad is not None else None
    solution = arm_ik_batch(request.arm, as_array(request.tools), pitch_rad=pitch, branch=request.branch)
    positions, failures = batch_positions(solution, f"{request.arm}_arm")
    return IkArmBatchReply(
        arm=request.arm,
        joint_names=solution.joint_names,  # type: ignore[arg-type]
        positions_rad=positions,  # type: ignore[arg-type]
        failures=failures,
    )
