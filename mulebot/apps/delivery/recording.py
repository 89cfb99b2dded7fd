"""``deliver --record FILE``: the mission's messages into an MCAP recording, with the recorder's own writer.

The mission runs on an in-process world, not over Zenoh, so nothing is received: the mission writes what the
bus would carry straight into :class:`mulebot.services.recorder.writer.RecordingWriter` (the core behind ``mulebot
record``: the same channels, JSON schemas from the key registry and provenance), so ``mulebot info``,
``mulebot replay`` and ``mulebot plot`` read the file. Log and publish time are both the message's sim time
(integer ns since the world's reset).

Stage transitions go on ``mulebot/<robot>/mission/stage`` as :class:`mulebot.schemas.mission.MissionStage`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from mulebot.schemas.base import DEFAULT_ROBOT
from mulebot.schemas.mission import MissionStageName, StageEvent
from mulebot.schemas.registry import MISSION_STAGE, key_for
from mulebot.services.mission.run import StageSink, stage_message
from mulebot.services.recorder.provenance import provenance
from mulebot.services.recorder.writer import RecordingWriter
from mulebot.sim.world import SimWorld


class MissionRecorder:
    """An open recording of one mission: write models at their sim stamps, then :meth:`close` (in ``finally``)."""

    def __init__(
        self,
        path: Path,
        argv: Sequence[str],
        robot: str = DEFAULT_ROBOT,
    ) -> None:
        self.robot = robot
        self.writer = RecordingWriter(path, provenance(argv, robot), start_ns=0)  # sim time starts at the reset

    @property
    def path(self) -> Path:
        """The file being written."""
        return self.writer.path

    def write(self, key: str, message: BaseModel, stamp_ns: int) -> None:
        """Record ``message`` on ``key`` (a concrete key) at sim time ``stamp_ns``."""
        self.writer.write(key, message.model_dump_json().encode("utf-8"), stamp_ns, stamp_ns)

    def stage(
        self, stage: MissionStageName, event: StageEvent, start_s: float, stamp_ns: int, detail: Mapping[str, Any]
    ) -> None:
        """Record that ``stage`` (begun at sim ``start_s``) starts or ends (``event``) at ``stamp_ns``; an ended
        stage's ``detail`` may carry its error code and message."""
        message = stage_message(stage, event, start_s, stamp_ns, detail)
        self.write(key_for(MISSION_STAGE, robot=self.robot), message, stamp_ns)

    def stage_at(self, world: SimWorld) -> StageSink:
        """The mission's stage sink that records each transition at ``world``'s sim time."""

        def sink(stage: MissionStageName, event: StageEvent, start_s: float, detail: Mapping[str, Any]) -> None:
            self.stage(stage, event, start_s, world.time_ns, detail)

        return sink

    def close(self) -> None:
        """Finish the file (summary, indexes, footer); safe to call twice."""
        self.writer.close()
