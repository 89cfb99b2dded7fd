"""Control of the MCAP recorder: the request and reply of ``mulebot/<robot>/recorder/control``."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from mulebot.schemas.base import StrictModel

RecorderOp = Literal["status", "start", "stop", "split"]


class RecorderControlRequest(StrictModel):
    """Start, stop or split a recording, or ask for the status."""

    op: RecorderOp = Field(description="The operation; split closes the file and opens the next one.")
    path: str | None = Field(
        default=None,
        min_length=1,
        description="op=start or split: the .mcap file to write (default: a timestamped name).",
    )

    @model_validator(mode="after")
    def _path_only_when_opening(self) -> RecorderControlRequest:
        if self.path is not None and self.op not in ("start", "split"):
            raise PydanticCustomError("field_not_for_op", "path cannot be set with op={op!r}", {"op": self.op})
        return self


class RecorderStatus(StrictModel):
    """What the recorder is doing; the reply to every RecorderControlRequest."""

    recording: bool = Field(description="True while a file is open.")
    path: str | None = Field(description="The file being written (or last written); None before the first.")
    messages: int = Field(ge=0, description="Messages written to the current file.")
    bytes: int = Field(ge=0, description="Bytes written to the current file.")
    rate_hz: float = Field(ge=0.0, description="Messages per second over the last second.")
    dropped: int = Field(ge=0, description="Messages received but not written (their payload was not JSON).")
    gaps: int = Field(ge=0, description="Detected gaps in a channel's stamps (missed messages).")
    channels: int = Field(ge=0, description="Channels registered in the current file.")
