"""The delivery mission as an explicit state machine (pure: no sim, no Zenoh, no clock).

Stages run in a fixed order; each ends in success or failure. Success moves on to the next stage; any failure
(or an exception in a stage, reported as a failure by the runner) goes to ``safe_stance``, which stows the arms,
opens nothing that holds a parcel and stands, and then the mission ends failed::

    spawn → pick_up → place_on_platform → walk → take_off → set_down → done
       └──────────┴──────────┴──────────────┴───────┴───────────┴──→ safe_stance → failed

A stage may also be *skipped* (walking when no gait is available, say): it counts as not done, the mission
goes on, and the summary's top-level ``success`` is false.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Final, Literal

from mulebot.errors import ConfigError
from mulebot.schemas.mission import MissionStageName, StageOutcome

Stage = MissionStageName
Outcome = StageOutcome

Status = Literal["running", "done", "failed"]

ORDER: Final[tuple[Stage, ...]] = ("spawn", "pick_up", "place_on_platform", "walk", "take_off", "set_down")


@dataclass(frozen=True)
class StageResult:
    """How one stage ended: outcome, sim-time start and duration (s), and the numbers it measured."""

    stage: Stage
    outcome: Outcome
    start_s: float
    duration_s: float
    detail: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "stage": self.stage,
            "success": self.outcome == "ok",
            "outcome": self.outcome,
            "start_s": round(self.start_s, 4),
            "duration_s": round(self.duration_s, 4),
            **self.detail,
        }


@dataclass
class DeliveryMachine:
    """Which stage runs next, from the results so far."""

    results: list[StageResult] = field(default_factory=list)
    status: Status = "running"
    stage: Stage | None = ORDER[0]

    def advance(self, result: StageResult) -> Stage | None:
        """Record ``result`` of the current stage and return the next stage (None when the mission is over)."""
        if self.stage is None or result.stage != self.stage:
            raise ConfigError(f"result for {result.stage!r} while the machine is at {self.stage!r}", stage=result.stage)
        self.results.append(result)
        if self.stage == "safe_stance":
            self.stage, self.status = None, "failed"
        elif result.outcome == "failed":
            self.stage = "safe_stance"
        else:
            index = ORDER.index(self.stage)
            if index + 1 < len(ORDER):
                self.stage = ORDER[index + 1]
            else:
                self.stage, self.status = None, "done"
        return self.stage

    @property
    def success(self) -> bool:
        """True when every stage of :data:`ORDER` ran and succeeded."""
        done = {r.stage for r in self.results if r.outcome == "ok"}
        return self.status == "done" and all(stage in done for stage in ORDER)

    def summary(self) -> dict[str, Any]:
        """The stages' results in order and the top-level success."""
        return {"success": self.success, "status": self.status, "stages": [r.as_dict() for r in self.results]}
