"""A planar pose and the transforms between the map frame and the robot's frame."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Pose2D:
    """``(x, y)`` in metres and ``yaw`` in radians, map frame. The robot frame has its origin
    at ``(x, y)`` and its x axis along ``yaw``; points are row vectors ``(..., 2)``."""

    x: float
    y: float
    yaw: float

    @classmethod
    def of(cls, pose: np.ndarray) -> Pose2D:
        """From an ``(x, y, yaw)`` array, as a :class:`~groupnav.perception.types.Scan` carries it."""
        return cls(float(pose[0]), float(pose[1]), float(pose[2]))

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y])

    def rotate_to_robot(self, vectors: np.ndarray) -> np.ndarray:
        """Directions (velocities, offsets) from map axes to robot axes."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.asarray(vectors, float) @ np.array([[c, -s], [s, c]])

    def to_robot(self, points: np.ndarray) -> np.ndarray:
        """Map-frame points in the robot frame."""
        return self.rotate_to_robot(np.asarray(points, float) - self.xy)

    def to_map(self, points: np.ndarray) -> np.ndarray:
        """Robot-frame points in the map frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.asarray(points, float) @ np.array([[c, s], [-s, c]]) + self.xy
