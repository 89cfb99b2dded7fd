"""The IK service's streaming core: foot targets in, a leg joint command out, continuity kept per leg.

Each foot is solved on the branch nearest the leg's last solution (or the targets' branch, if given). A
foot that cannot be solved keeps that leg's last good angles, so the command never holds NaN and never
jumps to a default; the failure is reported to the caller.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from mulebot.errors import KinematicsError
from mulebot.robot.kinematics import BranchChoice, leg_ik
from mulebot.robot.names import LegName
from mulebot.schemas.commands import FootTargets, JointCommand

SOURCE = "ik"


@dataclass(frozen=True)
class StreamFailure:
    """One foot that could not be solved: the leg and the solver's error as a dict."""

    leg: LegName
    error: dict[str, object]


@dataclass
class FootStream:
    """Turns FootTargets into JointCommands, remembering each leg's last good (hip, knee)."""

    last_rad: dict[LegName, dict[str, float]] = field(default_factory=dict)

    def step(self, targets: FootTargets) -> tuple[JointCommand | None, list[StreamFailure]]:
        """The command for ``targets`` (None if no leg has any good angles yet) and the feet that failed."""
        failures: list[StreamFailure] = []
        for leg, foot in targets.feet_in_base_m.items():
            try:
                solution = leg_ik(leg, foot, BranchChoice(targets.branch, self.last_rad.get(leg)))
            except KinematicsError as exc:
                failures.append(StreamFailure(leg, exc.to_dict()))
                continue
            self.last_rad[leg] = solution.joints()
        position_rad = {
            joint: angle
            for leg in targets.feet_in_base_m
            if leg in self.last_rad
            for joint, angle in self.last_rad[leg].items()
        }
        if not position_rad:
            return None, failures
        command = JointCommand(stamp_ns=targets.stamp_ns, group="legs", position_rad=position_rad, source=SOURCE)
        return command, failures
