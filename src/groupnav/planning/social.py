"""The social planner: a trajectory predictor plans the robot's path as one agent of the crowd.

At 2.5 Hz it builds the predictor input from the tracks (8 samples 0.4 s apart;
the robot as agent 0, its goal the navigation goal), predicts, and turns the
robot's predicted path into a waypoint a few metres ahead for the local
planner. With nobody tracked within ``interaction_radius`` the waypoint is the
goal itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from groupnav.errors import GroupnavError
from groupnav.perception.types import Track
from groupnav.predict.base import Predictor, constant_velocity_goal
from groupnav.predict.navigan import MIN_HEADING_STEP

HISTORY = 8  # samples
STEP = 0.4  # s between samples


@dataclass(frozen=True)
class SocialPlannerConfig:
    """Defaults after the paper's robot (design.md §5)."""

    waypoint_distance: float = 2.5  # m along the predicted robot path (2–3 m suits the local planner)
    interaction_radius: float = 20.0  # m; nobody nearer → head for the goal
    # m: the robot's goal for the predictor lies at most this far along the line to the goal.
    # Models trained on the final position of the horizon expect goals 1 m/s × 3.2 s ahead;
    # models trained on destinations (train_goal = "destination") expect them further.
    goal_reach: float = 3.2
    num_samples: int = 10  # predicted robot paths averaged into the plan
    period: float = STEP  # s, 2.5 Hz
    # Group pooling hears others only through I_ij, and the pedestrian-trained classifier
    # never groups the robot. With this rule the robot joins the group of anyone within
    # join_distance walking within join_angle_deg of its goal direction (off by default:
    # with the shipped oracle-goal model it changed nothing measurable, docs/navigation.md).
    robot_joins_groups: bool = False
    join_distance: float = 3.0  # m
    join_angle_deg: float = 45.0


@dataclass(frozen=True)
class Waypoint:
    """Where the local planner should head (map frame) and why."""

    position: np.ndarray
    source: str  # "predictor" or "goal"
    predicted_path: np.ndarray | None = None  # (pred_len, 2) the robot's predicted path, map frame
    # the scene the predictor saw (agent 0 the robot), for recording and display
    track_ids: np.ndarray | None = None  # (N - 1,) ids of the tracks in rows 1 …
    scene_paths: np.ndarray | None = None  # (N, pred_len, 2) mean predicted path of every agent
    same_group: np.ndarray | None = None  # (N, N) the I_ij used (group-pooling predictors)


class RobotHistory:
    """The robot's own positions sampled every 0.4 s, like a track's history."""

    def __init__(self) -> None:
        self.stamps: list[float] = []
        self.positions: list[np.ndarray] = []

    def add(self, stamp: float, position: np.ndarray) -> None:
        self.stamps.append(float(stamp))
        self.positions.append(np.asarray(position, float)[:2].copy())
        horizon = stamp - (HISTORY + 1) * STEP
        while len(self.stamps) > 2 and self.stamps[1] < horizon:
            self.stamps.pop(0)
            self.positions.pop(0)

    def samples(self, stamp: float) -> np.ndarray:
        """(8, 2) positions at stamp − 0.4 s·k, k = 7 … 0 (held at the oldest before the start)."""
        times = stamp - STEP * np.arange(HISTORY - 1, -1, -1)
        xy = np.asarray(self.positions)
        return np.stack([np.interp(times, self.stamps, xy[:, c]) for c in range(2)], axis=1)


class SocialPlanner:
    def __init__(self, predictor: Predictor, config: SocialPlannerConfig = SocialPlannerConfig(), pred_len: int = 8,
                 seed: int = 0) -> None:
        self.predictor = predictor
        self.config = config
        self.pred_len = pred_len
        self.rng = np.random.default_rng(seed)

    def robot_subgoal(self, position: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The navigation goal, brought within the prediction horizon's reach: predictors are
        trained with goals a few metres ahead, not 20 m away."""
        reach = self.config.goal_reach
        offset = goal - position
        dist = float(np.linalg.norm(offset))
        return goal if dist <= reach else position + offset * (reach / dist)

    def plan(self, stamp: float, robot_history: np.ndarray, tracks: list[Track], goal: np.ndarray,
             track_groups: np.ndarray | None = None) -> Waypoint:
        """``robot_history`` (8, 2) as ``RobotHistory.samples``; tracks and goal in the map frame.
        ``track_groups`` (one label per track, −1 alone) replaces the group classifier (the
        oracle ablation)."""
        c = self.config
        goal = np.asarray(goal, float)
        here = robot_history[-1]
        histories = np.stack([t.history for t in tracks]) if tracks else np.zeros((0, HISTORY, 2))
        if not np.isfinite(histories).all() or not np.isfinite(robot_history).all():
            bad = [t.id for t, h in zip(tracks, histories) if not np.isfinite(h).all()]
            raise GroupnavError(f"non-finite history for track(s) {bad or 'robot'} at t = {stamp:.2f} s: "
                                "one NaN would spread to the whole scene's prediction")
        keep = np.linalg.norm(histories[:, -1] - here, axis=1) <= c.interaction_radius
        near = histories[keep]
        if not len(near) or np.linalg.norm(goal - here) <= c.waypoint_distance:
            return Waypoint(goal, "goal")
        obs = np.concatenate([robot_history[None], near])[None]  # (1, 1+N, 8, 2)
        ids = np.array([t.id for t in tracks], int)[keep]
        mask = np.ones(obs.shape[:2], bool)
        goals = None
        if self.predictor.uses_goals:
            # pedestrians' goals: as far along their velocity as a 1 m/s walker gets in goal_reach
            goals = constant_velocity_goal(obs, max(self.pred_len, round(c.goal_reach / STEP)))
            goals[0, 0] = self.robot_subgoal(here, goal)
        k = c.num_samples if self.predictor.stochastic else 1
        extra = {}
        flags = None
        if getattr(self.predictor, "uses_groups", False):
            flags = self.group_flags(obs, goal, None if track_groups is None else np.asarray(track_groups)[keep])
            extra["same_group"] = flags[None]
        samples = np.asarray(self.predictor.predict(obs, mask, self.pred_len, k, goals=goals, rng=self.rng, **extra))
        scene_paths = samples[:, 0].mean(axis=0)  # (N, pred_len, 2) mean over samples
        path = scene_paths[0]  # the robot's
        return Waypoint(self._along(np.concatenate([here[None], path]), c.waypoint_distance), "predictor", path,
                        ids, scene_paths, flags)

    def group_flags(self, obs: np.ndarray, goal: np.ndarray, pedestrian_groups: np.ndarray | None = None) -> np.ndarray:
        """I_ij (N, N) for one scene with the robot as agent 0: the classifier's groups among
        the pedestrians (or the given labels), and, with ``robot_joins_groups``, the robot a
        member of the group of every pedestrian near it who walks its way."""
        from groupnav.groups.api import same_group_matrix
        from groupnav.predict.neural import same_group_flags

        c = self.config
        scene = obs[0]  # (N, 8, 2)
        if pedestrian_groups is None:
            flags = same_group_flags(obs, np.ones(obs.shape[:2], bool))[0]
        else:
            flags = same_group_matrix(np.concatenate([[-1], pedestrian_groups])).astype(bool)
        if not c.robot_joins_groups:
            return flags
        here = scene[0, -1]
        to_goal = np.arctan2(goal[1] - here[1], goal[0] - here[0])
        step = scene[1:, -1] - scene[1:, -2]
        heading = np.arctan2(step[:, 1], step[:, 0])
        walks_our_way = (np.linalg.norm(step, axis=1) >= MIN_HEADING_STEP) & (
            np.abs(np.angle(np.exp(1j * (heading - to_goal)))) <= np.deg2rad(c.join_angle_deg))
        near = np.linalg.norm(scene[1:, -1] - here, axis=1) <= c.join_distance
        joined = np.flatnonzero(walks_our_way & near) + 1
        if len(joined):
            members = joined[:, None] == np.arange(len(scene))[None]  # the joined pedestrians
            members = members.any(0) | flags[joined].any(0)  # and their group-mates
            members[0] = False
            flags[0], flags[:, 0] = members, members
        return flags

    @staticmethod
    def _along(path: np.ndarray, distance: float) -> np.ndarray:
        """The point at arc length ``distance`` along ``path``, extended straight past its end."""
        seg = np.diff(path, axis=0)
        length = np.linalg.norm(seg, axis=1)
        cum = np.concatenate([[0.0], np.cumsum(length)])
        if cum[-1] < 1e-6:
            return path[-1]
        if distance >= cum[-1]:
            direction = path[-1] - path[0]
            return path[-1] + direction / np.linalg.norm(direction) * (distance - cum[-1])
        k = int(np.searchsorted(cum, distance) - 1)
        w = (distance - cum[k]) / max(length[k], 1e-9)
        return path[k] + w * seg[k]
