"""Simulated 2D lidar: vectorised ray casting against wall segments and pedestrian circles.

Each beam keeps its nearest hit over all walls and bodies, which gives correct
occlusion. At the sensor's height a person's cross-section is narrower than the
shoulder radius the social force uses (hips rather than shoulders), hence
``body_scale``; with ``legs`` each person is instead two leg circles that swing
with the distance walked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from groupnav.errors import GroupnavError, check_ranges

MAX_BEAMS = 100_000


@dataclass(frozen=True)
class LidarConfig:
    """Sensor model; defaults: 360°, 0.25° (1440 beams), 30 m, 2 cm Gaussian range noise."""

    fov_deg: float = 360.0
    resolution_deg: float = 0.25
    range_max: float = 30.0
    range_min: float = 0.05
    noise_std: float = 0.02  # m
    body_scale: float = 0.7  # cross-section radius / body radius
    legs: bool = False
    leg_radius: float = 0.06  # m
    leg_offset: float = 0.1  # m, each leg's lateral offset from the body centre
    stride: float = 0.15  # m, fore-aft swing amplitude of a leg
    step_length: float = 0.7  # m walked per full gait cycle

    def __post_init__(self) -> None:
        check_ranges(
            self,
            "lidar",
            positive=("fov_deg", "resolution_deg", "range_max", "body_scale", "leg_radius", "step_length"),
            non_negative=("range_min", "noise_std", "leg_offset", "stride"),
        )
        if self.fov_deg / self.resolution_deg > MAX_BEAMS:  # each scan's arrays are one entry per beam
            raise GroupnavError(
                f"lidar: fov_deg / resolution_deg ({self.fov_deg} / {self.resolution_deg}) makes more "
                f"than {MAX_BEAMS} beams"
            )
        if self.range_min >= self.range_max or self.fov_deg > 360:
            raise GroupnavError(
                f"lidar: range_min ({self.range_min}) must be below range_max ({self.range_max}) and "
                f"fov_deg ({self.fov_deg}) at most 360"
            )

    def angles(self) -> np.ndarray:
        n = int(round(self.fov_deg / self.resolution_deg))
        return np.radians(-self.fov_deg / 2 + self.resolution_deg * np.arange(n))


def body_circles(
    config: LidarConfig, positions: np.ndarray, velocities: np.ndarray, radii: np.ndarray, walked: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Circle centres ``(C, 2)`` and radii ``(C,)`` that the beams see for the given people."""
    if not config.legs:
        return positions, radii * config.body_scale
    speed = np.linalg.norm(velocities, axis=1, keepdims=True)
    fwd = np.where(speed > 1e-3, velocities / np.maximum(speed, 1e-9), np.array([1.0, 0.0]))
    left = np.stack([-fwd[:, 1], fwd[:, 0]], axis=1)
    swing = config.stride * np.sin(2 * math.pi * walked / config.step_length)[:, None] * fwd
    legs = np.concatenate([positions + config.leg_offset * left + swing, positions - config.leg_offset * left - swing])
    return legs, np.full(len(legs), config.leg_radius)


def _beams_in_arcs(
    start: np.ndarray, width: np.ndarray, res: float, n_beams: int, full_circle: bool
) -> tuple[np.ndarray, np.ndarray]:
    """(object, beam) index pairs for every beam whose angle lies in an object's arc.

    Arcs start at ``start`` (radians from the first beam) and span ``width``.
    """
    lo = np.ceil(start / res).astype(int)
    count = np.maximum(np.floor((start + width) / res).astype(int) - lo + 1, 0)
    which = np.repeat(np.arange(len(start)), count)
    beam = lo[which] + np.arange(len(which)) - np.repeat(np.cumsum(count) - count, count)
    if full_circle:
        return which, beam % n_beams
    inside = (beam >= 0) & (beam < n_beams)
    return which[inside], beam[inside]


class Lidar:
    """Ray caster for one :class:`LidarConfig`; beam directions are computed once."""

    def __init__(self, config: LidarConfig) -> None:
        self.config = config
        self.angles = config.angles()
        self.cos, self.sin = np.cos(self.angles), np.sin(self.angles)
        self.res = math.radians(config.resolution_deg)
        self.full_circle = config.fov_deg >= 360.0

    def cast(
        self, origin: np.ndarray, yaw: float, segments: np.ndarray, centres: np.ndarray, radii: np.ndarray
    ) -> np.ndarray:
        """Noise-free range of every beam (``inf`` when nothing lies within ``range_max``).

        Objects are rotated into the sensor frame; each wall segment and each
        circle is intersected only with the beams inside the arc it subtends
        (found from its bearings), so the cost grows with what the objects
        cover, not with beams × objects. The nearest hit per beam gives occlusion.
        """
        n, res, full = len(self.angles), self.res, self.full_circle
        best = np.full(n, np.inf)
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s], [s, c]])  # row vectors @ rot = rotation by -yaw
        first = self.angles[0]
        if len(segments):
            a = (segments[:, 0] - origin) @ rot
            e = (segments[:, 1] - segments[:, 0]) @ rot
            b1 = np.arctan2(a[:, 1], a[:, 0])
            span = np.arctan2(a[:, 1] + e[:, 1], a[:, 0] + e[:, 0]) - b1
            span = (span + np.pi) % (2 * np.pi) - np.pi
            start = np.minimum(b1, b1 + span) - first
            which, beam = _beams_in_arcs(start % (2 * np.pi) if full else start, np.abs(span), res, n, full)
            ex, ey = e[which, 0], e[which, 1]
            denom = self.cos[beam] * ey - self.sin[beam] * ex
            ok = np.abs(denom) > 1e-12
            t = (a[which, 0] * ey - a[which, 1] * ex)[ok] / denom[ok]
            hit = t > 0
            np.minimum.at(best, beam[ok][hit], t[hit])
        if len(centres):
            w = (centres - origin) @ rot
            dist = np.sqrt((w * w).sum(1))
            keep = (dist > radii) & (dist - radii < self.config.range_max)
            w, r, dist = w[keep], radii[keep], dist[keep]
            if len(w):
                half = np.arcsin(r / dist)
                start = np.arctan2(w[:, 1], w[:, 0]) - half - first
                which, beam = _beams_in_arcs(start % (2 * np.pi) if full else start, 2 * half, res, n, full)
                b = self.cos[beam] * w[which, 0] + self.sin[beam] * w[which, 1]
                disc = b * b - (dist * dist - r * r)[which]
                hit = disc >= 0
                np.minimum.at(best, beam[hit], b[hit] - np.sqrt(disc[hit]))
        best[best > self.config.range_max] = np.inf
        return best


def add_noise(ranges: np.ndarray, config: LidarConfig, rng: np.random.Generator) -> np.ndarray:
    """Gaussian range noise on the returns; returns outside [range_min, range_max] become ``inf``."""
    out = ranges + rng.normal(0.0, config.noise_std, len(ranges)) if config.noise_std > 0 else ranges.copy()
    out[(out < config.range_min) | (out > config.range_max)] = np.inf
    return out
