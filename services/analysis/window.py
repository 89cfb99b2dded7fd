"""The base's recent speed, for live status lines: travel over the last second of sim time (pure).

An instantaneous velocity rocks with every step of a trot; the travel over a window as long as a few gait cycles
reads as the speed the robot makes.
"""

from __future__ import annotations

import math
from collections import deque

from mulebot.schemas.state import BaseState

NS_PER_S = 1_000_000_000
SPEED_WINDOW_S = 1.0


class SpeedWindow:
    """Forward speed and yaw rate of the base over the last ``window_s`` of sim time (pure)."""

    def __init__(self, window_s: float = SPEED_WINDOW_S) -> None:
        self.window_ns = round(window_s * NS_PER_S)
        self.samples: deque[BaseState] = deque()

    def feed(self, base: BaseState) -> None:
        """One base sample, in time order."""
        self.samples.append(base)
        while self.samples[-1].stamp_ns - self.samples[0].stamp_ns > self.window_ns:
            self.samples.popleft()

    def speeds(self) -> tuple[float, float]:
        """(forward speed m/s along the current heading, yaw rate rad/s); zeros before two samples."""
        if len(self.samples) < 2:
            return 0.0, 0.0
        first, last = self.samples[0], self.samples[-1]
        dt_s = (last.stamp_ns - first.stamp_ns) / NS_PER_S
        dx, dy = last.position_m[0] - first.position_m[0], last.position_m[1] - first.position_m[1]
        forward = dx * math.cos(last.yaw_rad) + dy * math.sin(last.yaw_rad)
        turned = math.remainder(last.yaw_rad - first.yaw_rad, math.tau)
        return forward / dt_s, turned / dt_s
