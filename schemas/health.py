"""Service names and the health record each service answers with."""

from __future__ import annotations

from typing import Final, Literal, get_args

from pydantic import Field

from mulebot.schemas.base import RobotId, StampNs, StrictModel

ServiceName = Literal["sim", "ik", "fk", "gait", "arms", "recorder", "replay", "viz", "mission", "client"]
"""Every party on the bus; ``client`` is any tool or script outside the deployed services."""

SERVICES: Final[tuple[ServiceName, ...]] = get_args(ServiceName)


class ServiceHealth(StrictModel):
    """Who a running service is: the reply to a get on its ``mulebot/<robot>/alive/<service>`` key."""

    service: ServiceName = Field(description="The service.")
    robot: RobotId = Field(description="The robot id it serves.")
    pid: int = Field(ge=1, description="Operating-system process id.")
    started_ns: StampNs = Field(description="Wall-clock start time, ns since the Unix epoch.")
    version: str = Field(min_length=1, description="The mulebot package version it runs.")
