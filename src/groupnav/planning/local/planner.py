"""CMU-style trajectory-library local planner and its path follower (design.md §7).

Each cycle: the obstacle points within range are rotated into the library frame
of every candidate orientation (10° steps, within 90° of the goal direction),
scaled by 1 / path scale and looked up in the correspondence grid; a path with
``points_to_block`` or more points within its clearance (up to the crop
distance) is blocked. Free paths score ``(1 − (dir_weight·|Δdir|)^¼) · w_rot⁴``
(|Δdir| in degrees between the path's end direction and the goal direction;
``w_rot`` falls linearly with the rotation away from the robot's heading);
scores are summed per group (first segment) and the best group's first segment
is the path to follow. When nothing is free the path scale shrinks
(1.25 → 0.75), then the range (by 0.5 m down to 1 m); else the robot stops.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from groupnav.data.windows import ragged_arange
from groupnav.planning.local.library import LibraryConfig, PathLibrary, build_library
from groupnav.sim.robot import Command


@dataclass(frozen=True)
class LocalPlannerConfig:
    """Planner and follower parameters; defaults after CMU's local planner."""

    library: LibraryConfig = field(default_factory=LibraryConfig)
    rotation_step_deg: float = 10.0  # 36 library orientations
    max_rotation_from_goal_deg: float = 90.0  # only orientations this close to the goal direction
    points_to_block: int = 2
    dir_weight: float = 0.02  # 1/deg: end headings beyond 50° of the goal direction score 0
    scales: tuple[float, ...] = (1.25, 1.0, 0.75)  # tried in order when nothing is free
    range: float = 3.5  # m, obstacles and paths are considered up to this distance
    range_step: float = 0.5
    min_range: float = 1.0
    voxel_size: float = 0.05  # m, obstacle points are thinned to one per voxel
    # Path follower
    lookahead: float = 0.5  # m, steer to the first path point at least this far
    yaw_gain: float = 7.5
    max_yaw_rate: float = math.radians(90.0)
    max_speed: float = 1.0
    accel: float = 2.5  # m/s², speed ramp while the heading is right
    heading_tolerance: float = 0.1  # rad, speed ramps up only below this heading error
    slow_down_distance: float = 0.85  # m, speed falls linearly within this distance of the goal
    goal_tolerance: float = 0.2  # m, stop here


@dataclass(frozen=True)
class LocalPlan:
    """The chosen path (robot frame, x forward) or ``None`` when boxed in."""

    path: np.ndarray | None
    scale: float
    range: float
    rotation_deg: float
    group: int
    free_paths: int


def _thin(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point per ``voxel``-sized cell (the first seen), keeping scan order."""
    if len(points) == 0 or voxel <= 0:
        return points
    ij = np.floor(points / voxel).astype(np.int64)
    key = (ij[:, 0] << 32) + (ij[:, 1] & 0xFFFFFFFF)
    _, keep = np.unique(key, return_index=True)
    return points[np.sort(keep)]


class LocalPlanner:
    def __init__(self, config: LocalPlannerConfig = LocalPlannerConfig()) -> None:
        self.config = config
        self.library: PathLibrary = build_library(config.library)
        steps = int(round(360.0 / config.rotation_step_deg))
        self.rotations = np.deg2rad(config.rotation_step_deg) * (np.arange(steps) - steps // 2)  # −180° … 170°
        half = steps // 2
        self.rotation_weight = (1.0 + half - np.abs(np.arange(steps) - half)) / (1.0 + half)
        self.group_onehot = np.eye(self.library.group.max() + 1)[self.library.group]  # (343, 7)
        self.speed = 0.0

    def plan(self, obstacles: np.ndarray, goal: np.ndarray) -> LocalPlan:
        """``obstacles`` (M, 2) and ``goal`` (2,) in the robot frame (x forward)."""
        c = self.config
        goal = np.asarray(goal, float)
        goal_dir = math.atan2(goal[1], goal[0])
        goal_dist = float(np.hypot(*goal))
        obstacles = np.asarray(obstacles, float).reshape(-1, 2)
        reach = c.range + c.library.clearance * max(c.scales)
        obstacles = _thin(obstacles[np.hypot(obstacles[:, 0], obstacles[:, 1]) <= reach], c.voxel_size)
        diff = np.angle(np.exp(1j * (self.rotations - goal_dir)))
        candidates = np.flatnonzero(np.abs(diff) <= np.deg2rad(c.max_rotation_from_goal_deg) + 1e-9)
        attempts = [(s, c.range) for s in c.scales]
        r = c.range - c.range_step
        while r >= c.min_range - 1e-9:
            attempts.append((c.scales[-1], r))
            r -= c.range_step
        for scale, rng in attempts:
            plan = self._evaluate(obstacles, goal_dir, min(rng, max(goal_dist, c.min_range)), scale, candidates)
            if plan is not None:
                return plan
        return LocalPlan(None, c.scales[-1], c.min_range, 0.0, -1, 0)

    def _evaluate(self, obstacles, goal_dir, crop, scale, candidates) -> LocalPlan | None:
        c, lib = self.config, self.library
        rot = self.rotations[candidates]
        near = obstacles[np.hypot(obstacles[:, 0], obstacles[:, 1]) <= crop + c.library.clearance * scale]
        # Points in each candidate library frame: rotate by −rotation, scale by 1/scale.
        cos, sin = np.cos(rot)[:, None], np.sin(rot)[:, None]
        local = np.stack([cos * near[:, 0] + sin * near[:, 1], -sin * near[:, 0] + cos * near[:, 1]], -1) / scale
        cells, inside = lib.cell_index(local)  # (R, M)
        crop_q = int(crop / scale / c.library.arc_resolution)
        rows, cols = np.nonzero(inside)  # points on the grid, by rotation
        cell = cells[rows, cols]
        lo, n = lib.indptr[cell], lib.indptr[cell + 1] - lib.indptr[cell]
        entry = np.repeat(lo, n) + ragged_arange(n)  # every (point, touching path) entry
        close = lib.contact_arc[entry] <= crop_q
        key = np.repeat(rows, n)[close] * lib.num_paths + lib.contact_path[entry][close]
        counts = np.bincount(key, minlength=len(rot) * lib.num_paths).reshape(len(rot), lib.num_paths)
        blocked = counts >= c.points_to_block  # (R, 343)
        free = ~blocked
        if not free.any():
            return None
        end_dir = lib.end_direction[None, :] + rot[:, None]
        dir_diff = np.rad2deg(np.abs(np.angle(np.exp(1j * (end_dir - goal_dir)))))
        score = np.clip(1.0 - np.sqrt(np.sqrt(c.dir_weight * dir_diff)), 0.0, None)
        score = score * self.rotation_weight[candidates][:, None] ** 4 * free
        group_score = score @ self.group_onehot  # (R, 7)
        best_rot, best_group = np.unravel_index(np.argmax(group_score), group_score.shape)
        if group_score[best_rot, best_group] <= 0:
            return None  # free paths, but none ends within 50° of the goal direction
        first = lib.paths[lib.group == best_group][0]
        seg = first[lib.arc <= min(c.library.segment_length, crop / scale) + 1e-9] * scale
        ang = rot[best_rot]
        path = seg @ np.array([[math.cos(ang), math.sin(ang)], [-math.sin(ang), math.cos(ang)]])
        return LocalPlan(path, scale, crop, math.degrees(ang), int(best_group), int(free.sum()))

    def follow(self, plan: LocalPlan, goal: np.ndarray, dt: float, speed_limit: float | None = None) -> Command:
        """Heading controller on the plan; speed ramps only while the heading is right and
        stays below ``speed_limit`` (m/s) when one is given."""
        c = self.config
        goal_dist = float(np.hypot(*goal))
        if plan.path is None or goal_dist < c.goal_tolerance:
            self.speed = 0.0
            return Command(0.0, 0.0)
        dist = np.hypot(plan.path[:, 0], plan.path[:, 1])
        ahead = np.flatnonzero(dist >= c.lookahead)
        target = plan.path[ahead[0]] if len(ahead) else plan.path[-1]
        heading_error = math.atan2(target[1], target[0])
        omega = float(np.clip(c.yaw_gain * heading_error, -c.max_yaw_rate, c.max_yaw_rate))
        top = c.max_speed * min(1.0, goal_dist / c.slow_down_distance)
        if speed_limit is not None:
            top = min(top, speed_limit) if speed_limit >= 0.0 else 0.0  # a NaN limit stops it too
        if abs(heading_error) < c.heading_tolerance:
            self.speed = min(top, self.speed + c.accel * dt)
        else:
            self.speed = max(0.0, self.speed - c.accel * dt)
        return Command(self.speed, omega)
