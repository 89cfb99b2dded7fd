"""Pure: keyboard teleop, from key names and the time they came to velocity and gait commands.

Hold to drive: ``w``/up sets the forward speed to the speed setting, ``s``/down the same backwards, ``a``/left
and ``d``/right set the yaw rate (each key sets its own axis and leaves the other). A terminal repeats a held
key, so while one is held the drive keys keep coming; when none has come for ``deadman_s`` the dead man's
switch sets both to zero. Space stops at once. ``+``/``-`` change the speed setting, ``1`` … ``7`` pick the gait
(stand, walk, trot, pace, bound, canter, gallop), ``q`` (or Ctrl-C, Ctrl-D, Esc) quits, after a stop.

As driving starts, the chosen gait is sent again (one picked before the gait service came up would be lost).
While driving, the command is sent again every ``1 / publish_rate_hz`` (the gait's own dead man's switch wants
a fresh one); once stopped, the zero is sent once and the teleop goes quiet, so it does not hold the robot
against another operator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, get_args

from mulebot.schemas.commands import GaitName
from mulebot.schemas.state import BaseState

GAIT_KEYS: Final[dict[str, GaitName]] = {str(i + 1): gait for i, gait in enumerate(get_args(GaitName))}
"""``1`` stand, ``2`` walk, ``3`` trot, ``4`` pace, ``5`` bound, ``6`` canter, ``7`` gallop."""
FORWARD: Final = frozenset({"w", "up"})
BACKWARD: Final = frozenset({"s", "down"})
LEFT: Final = frozenset({"a", "left"})
RIGHT: Final = frozenset({"d", "right"})
DRIVE_KEYS: Final = FORWARD | BACKWARD | LEFT | RIGHT
QUIT_KEYS: Final = frozenset({"q", "ctrl-c", "ctrl-d", "escape"})
FASTER: Final = frozenset({"+", "="})
SLOWER: Final = frozenset({"-", "_"})

HELP: Final = (
    "w/s or up/down: forward/back   a/d or left/right: turn   space: stop   +/-: speed   "
    + "  ".join(f"{k}:{g}" for k, g in GAIT_KEYS.items())
    + "   q: quit"
)


@dataclass(frozen=True)
class TeleopConfig:
    """Speeds (m/s, rad/s), the speed step and bound, the dead man's timeout (s) and the resend rate (Hz)."""

    speed_m_s: float = 0.15
    speed_step_m_s: float = 0.05
    max_speed_m_s: float = 0.5
    yaw_rate_rad_s: float = 0.5
    deadman_s: float = 0.5
    publish_rate_hz: float = 10.0

    def __post_init__(self) -> None:
        positive = (self.speed_step_m_s, self.max_speed_m_s, self.yaw_rate_rad_s, self.deadman_s, self.publish_rate_hz)
        if not all(math.isfinite(v) and v > 0 for v in positive) or not 0 <= self.speed_m_s <= self.max_speed_m_s:
            raise ValueError(f"bad teleop config {self}")


@dataclass(frozen=True)
class Velocity:
    """A planar velocity command: forward speed along base x (m/s) and yaw rate (rad/s)."""

    vx_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0

    @property
    def is_zero(self) -> bool:
        """True when both parts are zero."""
        return self.vx_m_s == 0.0 and self.yaw_rate_rad_s == 0.0


@dataclass(frozen=True)
class Step:
    """What one key or tick asks for: a velocity to send now, a gait to send now, and whether to quit."""

    velocity: Velocity | None = None
    gait: GaitName | None = None
    quit: bool = False


class TeleopCore:
    """The teleop's state: the speed setting, the commanded velocity, the last drive key's time, the gait."""

    def __init__(self, config: TeleopConfig | None = None) -> None:
        self.config = config or TeleopConfig()
        self.speed_m_s = self.config.speed_m_s
        self.command = Velocity()
        self.gait: GaitName | None = None
        self.deadman_stops = 0
        self._last_drive_s: float | None = None
        self._last_sent_s: float | None = None

    @property
    def driving(self) -> bool:
        """True while a nonzero command is held (until the dead man's switch or a stop)."""
        return self._last_drive_s is not None

    def on_key(self, key: str, now_s: float) -> Step:
        """The commands that ``key``, pressed at ``now_s`` (seconds, any monotonic clock), asks for."""
        if key in QUIT_KEYS:
            return Step(velocity=self._stop(), quit=True)
        if key == "space":
            return Step(velocity=self._stop())
        if key in GAIT_KEYS:
            self.gait = GAIT_KEYS[key]
            return Step(gait=self.gait)
        if key in FASTER or key in SLOWER:
            step = self.config.speed_step_m_s if key in FASTER else -self.config.speed_step_m_s
            self.speed_m_s = round(min(self.config.max_speed_m_s, max(0.0, self.speed_m_s + step)), 9)
            if self.command.vx_m_s == 0.0:
                return Step()
            faster = Velocity(math.copysign(self.speed_m_s, self.command.vx_m_s), self.command.yaw_rate_rad_s)
            return self._drive(faster, now_s, refresh=False)
        if key in DRIVE_KEYS:
            return self._drive(self._velocity_for(key), now_s, refresh=True)
        return Step()

    def tick(self, now_s: float) -> Step:
        """The dead man's switch and the resend: what to send at ``now_s`` when no key came."""
        if self._last_drive_s is None:
            return Step()
        if now_s - self._last_drive_s >= self.config.deadman_s:
            self.deadman_stops += 1
            return Step(velocity=self._stop())
        if self._last_sent_s is None or now_s - self._last_sent_s >= 1.0 / self.config.publish_rate_hz:
            self._last_sent_s = now_s
            return Step(velocity=self.command)
        return Step()

    def next_deadline_s(self, now_s: float) -> float:
        """When :meth:`tick` next has something to do (``now_s`` plus at most one resend period)."""
        period = 1.0 / self.config.publish_rate_hz
        if self._last_drive_s is None or self._last_sent_s is None:
            return now_s + period
        return min(self._last_drive_s + self.config.deadman_s, self._last_sent_s + period)

    def _velocity_for(self, key: str) -> Velocity:
        vx, yaw = self.command.vx_m_s, self.command.yaw_rate_rad_s
        if key in FORWARD:
            vx = self.speed_m_s
        elif key in BACKWARD:
            vx = -self.speed_m_s
        elif key in LEFT:
            yaw = self.config.yaw_rate_rad_s
        else:
            yaw = -self.config.yaw_rate_rad_s
        return Velocity(vx, yaw)

    def _drive(self, velocity: Velocity, now_s: float, *, refresh: bool) -> Step:
        starting = self._last_drive_s is None
        self.command = velocity
        if refresh:  # a speed change keeps the dead man's timer: only a drive key says the driver is there
            self._last_drive_s = now_s
        self._last_sent_s = now_s
        # the gait again as driving starts: a gait key pressed before the gait service was up is not lost
        return Step(velocity=velocity, gait=self.gait if starting else None)

    def _stop(self) -> Velocity:
        self.command = Velocity()
        self._last_drive_s = None
        self._last_sent_s = None
        return self.command


def measured_velocity(base: BaseState) -> Velocity:
    """The base's measured forward speed along its heading (m/s) and its yaw rate (gyro z, rad/s)."""
    vx, vy, _ = base.linear_velocity_m_s
    forward = vx * math.cos(base.yaw_rad) + vy * math.sin(base.yaw_rad)
    return Velocity(forward, base.angular_velocity_rad_s[2])


def status_line(core: TeleopCore, sensed: Velocity | None, gait_service_up: bool = True) -> str:
    """One line: the commanded speed and yaw rate against ``sensed`` (from ``state/base``), the speed setting, the
    gait (and whether the gait service is up: without it nothing moves)."""
    cmd = core.command
    seen = "  --  " if sensed is None else f"{sensed.vx_m_s:+.2f}"
    seen_yaw = "  --  " if sensed is None else f"{sensed.yaw_rate_rad_s:+.2f}"
    return (
        f"cmd vx {cmd.vx_m_s:+.2f} m/s yaw {cmd.yaw_rate_rad_s:+.2f} rad/s | "
        f"measured vx {seen} m/s yaw {seen_yaw} rad/s | speed {core.speed_m_s:.2f} | "
        f"gait {core.gait or '-'}{'' if gait_service_up else ' (NO GAIT SERVICE)'} | "
        f"{'DRIVE' if core.driving else 'stop'}"
    )
