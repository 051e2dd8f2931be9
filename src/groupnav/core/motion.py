"""What a robot is told and what it can do: a (v, ω) command and the limits it obeys."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Command:
    """A velocity command: forward speed ``v`` (m/s) and yaw rate ``omega`` (rad/s)."""

    v: float
    omega: float


STOP = Command(0.0, 0.0)


@dataclass(frozen=True)
class RobotLimits:
    """A wheelchair-like unicycle: 1.0 m/s, 90°/s, 1.0 m/s², radius 0.3 m; no reversing."""

    max_speed: float = 1.0
    max_yaw_rate: float = math.radians(90.0)
    max_accel: float = 1.0
    radius: float = 0.3
