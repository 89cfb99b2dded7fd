"""What ``mulebot walk --json`` and ``mulebot drive`` print: every field, with its unit, as pydantic models.

The commands validate their output against these models before printing it (unknown or missing fields are an
error), so the schemas ``mulebot schemas DIR`` exports as ``WalkReport.json`` and ``DriveReport.json`` describe
exactly what they print. Units are in the names (``_m``, ``_s``, ``_m_s``, ``_rad``, ``_rad_s``, ``_cycles``) and
in each description. Times in the summary are sim time; ``wall_time_s`` is the wall clock.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from mulebot.robot.names import LegName
from mulebot.schemas.commands import GaitName


class ReportModel(BaseModel):
    """Base of the reports: no unknown fields, no NaN or infinity (the summary gives ``null`` instead)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class SummaryFields(ReportModel):
    """The walk-analysis summary (``services/analysis/summary.py``), over the walk after its first second."""

    gait: str = Field(description="The gait last commanded (walk is the crawl).")
    duration_s: float = Field(description="Sim time summarised, s: the walk after its first second.")
    distance_m: float = Field(description="Travel along the heading at the summary's start, m (negative: back).")
    path_length_m: float = Field(description="Length of the base's path over the ground, sampled every 0.1 s, m.")
    mean_speed_m_s: float = Field(description="distance_m / duration_s, m/s: the measured speed.")
    mean_speed_body_lengths_s: float = Field(description="mean_speed_m_s in body lengths (0.254 m) per second.")
    lateral_drift_m: float = Field(description="Sideways travel off the initial heading, m (positive: left).")
    lateral_drift_fraction: float | None = Field(
        description="|lateral_drift_m| / |distance_m| (no unit); null when the base went nowhere."
    )
    heading_error_rad: float = Field(description="Turned minus the integrated commanded yaw rate, rad.")
    mean_yaw_rate_rad_s: float = Field(description="Turned / duration_s, rad/s (positive: to the left).")
    max_roll_rad: float = Field(description="Largest |roll| of the base, rad.")
    max_pitch_rad: float = Field(description="Largest |pitch| of the base, rad.")
    min_height_m: float | None = Field(
        description="Lowest height of the base above its lowest foot, m; null without joint states."
    )
    fell: bool = Field(description="|roll| or |pitch| over 45 degrees, or the base below half the stand height.")
    fall_time_s: float | None = Field(description="Sim time of the fall, s since the sim's reset; null: no fall.")
    min_feet_down: int | None = Field(description="Fewest feet in contact at once; null without contacts.")
    under_three_feet_s: float = Field(description="Sim time with fewer than three feet in contact, s.")
    stability_margin_applies: bool = Field(
        description="Whether the gait keeps three feet down all cycle (crawl, stand), so the static margin means "
        "something; false for trot, pace, bound, canter and gallop."
    )
    min_stability_margin_m: float | None = Field(
        description="Smallest distance from the CoM's ground projection to the support polygon's edge, m "
        "(negative: outside); null where it does not apply or never three feet were down."
    )
    period_s: float | None = Field(description="Measured footfall period of the left front foot, s.")
    footfall_offsets_cycles: dict[LegName, float] = Field(
        description="Each foot's footfall time after the left front's, in gait cycles (circular mean)."
    )
    duty_factors: dict[LegName, float] = Field(description="Each foot's share of the cycle in contact (no unit).")
    offset_errors_cycles: dict[LegName, float] = Field(
        description="Measured minus planned footfall offset, cycles; empty for the stand."
    )
    touchdowns: dict[LegName, int] = Field(description="Footfalls counted per foot.")


class WalkCommandRecord(ReportModel):
    """What ``mulebot walk`` was asked to do."""

    gait: GaitName = Field(description="The gait commanded.")
    speed_m_s: float = Field(description="Forward speed commanded, m/s.")
    yaw_rate_rad_s: float = Field(description="Turn rate commanded, rad/s (positive: to the left).")
    duration_s: float = Field(description="Sim time walked, s (the summary leaves out the first second).")
    terrain: str = Field(description="The --terrain string.")
    seed: int = Field(description="The world seed.")
    sim_mode: Literal["realtime", "free", "lockstep"] = Field(
        description="The sim's pace (lockstep: the command steps it, each step after the chain's answer)."
    )
    sync_wait_ms: float = Field(description="How long the sim may wait for a late leg command in all, ms.")
    in_process: bool = Field(description="The nodes in this process on an in-memory bus, lock-step.")


class Pacing(ReportModel):
    """How the sim kept time during the walk (from its ``sim/control`` status)."""

    real_time: bool = Field(description="True real time: sim_mode realtime and no sync wait.")
    lockstep: bool = Field(description="Each sim step after the chain's answer (lockstep or in process).")
    real_time_factor: float = Field(description="Sim seconds per wall second over the walk (no unit).")
    deadline_misses: int = Field(description="Sim ticks whose leg command had not arrived in time.")
    acted_next_tick: int = Field(
        default=0,
        description="Sim ticks whose leg command came in time but after the tick's physics had started, "
        "so it acted from the next tick on.",
    )
    ticks: int = Field(description="Real-time ticks (4 ms of sim time each) counted with a controller in the loop.")
    latency_p50_ms: float | None = Field(description="Median state → leg command latency, ms of sim time.")
    latency_p99_ms: float | None = Field(description="99th percentile of that latency, ms.")
    latency_max_ms: float | None = Field(description="Largest latency, ms.")


class WalkReport(SummaryFields):
    """The one JSON object of ``mulebot walk --json``."""

    command: WalkCommandRecord
    wall_time_s: float = Field(description="Wall-clock time of the whole command, start-up included, s.")
    pacing: Pacing
    recording: str | None = Field(default=None, description="The MCAP file written (--record).")
    plots: list[str] | None = Field(default=None, description="The PNG files written (--plots).")


class DriveCommandRecord(ReportModel):
    """What ``mulebot drive`` was asked to do."""

    gait: GaitName = Field(description="The gait commanded.")
    speed_m_s: float = Field(description="Forward speed commanded, m/s.")
    yaw_rate_rad_s: float = Field(description="Turn rate commanded, rad/s (positive: to the left).")
    for_s: float = Field(description="How long to drive, s of wall clock.")
    robot: str = Field(description="The robot id driven.")


class DriveReport(SummaryFields):
    """The one JSON object ``mulebot drive`` prints when it ends."""

    command: DriveCommandRecord
    stopped_by: Literal["time", "signal"] = Field(description="The end of --for, or SIGINT / SIGTERM.")
    stop_acknowledged: bool = Field(
        description="The gait service answered a query sent after the stop commands (velocity 0, stand)."
    )
    wall_time_s: float = Field(description="Wall-clock time of the drive, the wait for the stack included, s.")
    sim_time_s: float = Field(description="Sim time from the gait command to the last state seen, s.")
    start_position_m: tuple[float, float, float] = Field(description="Base position at the gait command, world, m.")
    end_position_m: tuple[float, float, float] = Field(description="Last base position seen, world frame, m.")


REPORTS: tuple[type[ReportModel], ...] = (WalkReport, DriveReport)
"""The command outputs ``mulebot schemas`` exports beside the messages."""
