"""Wheelchair-like unicycle robot driven by (v, ω) commands within speed, yaw-rate and acceleration limits."""

from __future__ import annotations

import math

import numpy as np

from groupnav.core.motion import Command, RobotLimits


class Robot:
    """Pose ``(x, y, yaw)`` and current ``(v, omega)``; commands are clipped, speed changes rate-limited."""

    def __init__(self, x: float, y: float, yaw: float, limits: RobotLimits | None = None) -> None:
        self.limits = limits or RobotLimits()
        self.pose = np.array([x, y, yaw], float)
        self.v = 0.0
        self.omega = 0.0

    @property
    def position(self) -> np.ndarray:
        return self.pose[:2].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Velocity vector in the map frame (m/s)."""
        return self.v * np.array([math.cos(self.pose[2]), math.sin(self.pose[2])])

    def step(self, command: Command, dt: float) -> None:
        """Applies ``command`` for ``dt`` s (exact arc integration of the unicycle)."""
        lim = self.limits
        target_v = min(max(float(command.v), 0.0), lim.max_speed)
        dv = max(-lim.max_accel * dt, min(lim.max_accel * dt, target_v - self.v))
        self.v += dv
        self.omega = max(-lim.max_yaw_rate, min(lim.max_yaw_rate, float(command.omega)))
        x, y, th = self.pose
        if abs(self.omega) > 1e-9:
            th2 = th + self.omega * dt
            x += self.v / self.omega * (math.sin(th2) - math.sin(th))
            y -= self.v / self.omega * (math.cos(th2) - math.cos(th))
        else:
            th2 = th
            x += self.v * dt * math.cos(th)
            y += self.v * dt * math.sin(th)
        self.pose[:] = (x, y, math.atan2(math.sin(th2), math.cos(th2)))


def drive_to_goal(
    pose: np.ndarray, goal: np.ndarray, limits: RobotLimits, tolerance: float = 0.3, heading_gain: float = 2.0
) -> Command:
    """Straight-to-goal controller (no obstacle avoidance), the stand-in until planners exist.

    Turns toward the goal with a proportional yaw rate and drives at full speed
    scaled by ``cos`` of the heading error (zero when facing away); stops within
    ``tolerance``, and slows so it can stop at the goal under the acceleration limit.
    """
    d = np.asarray(goal, float) - pose[:2]
    dist = float(np.hypot(*d))
    if dist < tolerance:
        return Command(0.0, 0.0)
    err = math.atan2(d[1], d[0]) - pose[2]
    err = math.atan2(math.sin(err), math.cos(err))
    v_stop = math.sqrt(2.0 * limits.max_accel * max(dist - tolerance / 2, 0.0))
    v = min(limits.max_speed, v_stop) * max(math.cos(err), 0.0)
    return Command(v, heading_gain * err)
