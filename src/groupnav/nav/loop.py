"""The navigation loop: simulator → scan → perception → social planner → local planner → robot.

Rates as on the paper's robot: scans, tracking and local planning every
simulator step (0.1 s, 10 Hz), the social planner every 0.4 s (2.5 Hz). Nothing
here reads simulator ground truth except to record it for the metrics (and the
oracle ablations, which say so in their name).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np
import torch

from groupnav.errors import GroupnavError
from groupnav.eval.navigation import EpisodeTrace, episode_metrics
from groupnav.perception.detector import DetectorConfig
from groupnav.perception.pipeline import Perception
from groupnav.perception.types import Scan, Track
from groupnav.planning.classical import CONTROLLERS
from groupnav.planning.local import LocalPlanner, LocalPlannerConfig
from groupnav.planning.social import HISTORY, STEP, RobotHistory, SocialPlanner, SocialPlannerConfig, Waypoint
from groupnav.planning.spacetime import SpaceTimeConfig, SpaceTimePlanner
from groupnav.predict.registry import build_predictor
from groupnav.sim.robot import Command
from groupnav.sim.scenario import Scenario
from groupnav.sim.world import GroundTruth, World


@dataclass(frozen=True)
class PlannerSpec:
    """What drives the robot: the local planner towards the goal (``predictor`` None), the
    social planner on a predictor, or a classical ``controller`` commanding velocities."""

    predictor: str | None = None
    oracle: bool = False  # ground-truth tracks and groups instead of perception (an ablation)
    controller: str | None = None
    paper_robot: bool = False  # the social planner as on the paper's robot: our additions forced off
    time_aware: bool = False  # ours: the local planner of TIME_AWARE_LOCAL instead of CMU's
    least_force: bool = False  # ours: waypoints from the space-time search of planning.spacetime


# Ours: the local planner also sees where tracked people walk (LocalPlannerConfig.predict_people),
# takes the way that keeps furthest from everyone's predicted centre when every way crosses
# someone's, and keeps some speed through small turns where CMU's follower brakes
# (docs/navigation.md). group-navigan
# and its ablations drive with it since 2026-12-13 (fewer contacts, 200 paired episodes); direct
# and group-navigan-paper with CMU's. When every way is crossed it first stopped, then crept at
# 0.3 m/s (2026-12-13: success, two sets of 200 paired episodes); the latest-conflict fallback
# (2026-12-14) keeps it further from people (200 paired episodes). Since 2026-12-16 it also keeps
# out of the space between members of a group (the social planner's groups) and slows behind a
# crossing walker rather than turning to walk ahead of him (fewer group intrusions, a shorter
# path; 200 paired episodes, docs/results/ablations.md). Later that day it may also stop and
# wait (cap 0) and predicts group space 4 s ahead, so that it steps aside from a group walking
# toward it in time (group intrusions 0.135 → 0.02 per episode over the 200 paired episodes the
# horizon was chosen on, 0.08 → 0.055 over 200 held-out ones). The clearance fallback replaced
# the latest conflict on 2026-12-16 too: that one drove on, capped at 1 m/s, beside people it was
# about to touch (contacts 0.06 → 0 per episode over the same 200, 0.045 → 0.0125 over 400
# held-out ones). That night: after 2 s below 0.6 m/s, walkers going the robot's way no longer
# hold it back (it overtakes a slow one): 3 of the 5 misses over 800 paired episodes reach the
# goal, at one more intrusion; the rest differs by tenths of a second (docs/results/ablations.md).
TIME_AWARE_LOCAL = LocalPlannerConfig(predict_people=True, heading_slow_range=0.3, people_fallback="clearance",
                                      group_space=True, people_min_score=0.8, people_speeds=(1.0, 0.6, 0.3, 0.0),
                                      group_space_horizon=4.0, people_min_score_along_deg=45.0,
                                      people_min_score_along_after=2.0)


PLANNERS: dict[str, PlannerSpec] = {
    "direct": PlannerSpec(),  # the paper's "without social model"
    "direct-timed": PlannerSpec(time_aware=True),  # ablation: our local planner without the social model
    # the paper's system with group following and our time-aware local planner
    "group-navigan": PlannerSpec("group-navigan", time_aware=True),
    "group-navigan-paper": PlannerSpec("group-navigan", paper_robot=True),  # the paper's system as published
    # ablations of group-navigan, each changing one thing:
    "oracle-group-navigan": PlannerSpec("group-navigan", oracle=True, time_aware=True),  # perfect perception, groups
    "navigan": PlannerSpec("navigan", time_aware=True),  # pooling without groups
    "sgan": PlannerSpec("sgan", time_aware=True),  # a predictor that does not know the goal
    "cv": PlannerSpec("cv", time_aware=True),  # the robot's own constant-velocity extrapolation
    "least-force": PlannerSpec(least_force=True, time_aware=True),  # ours: the path that pushes people least
    "oracle-least-force": PlannerSpec(least_force=True, oracle=True, time_aware=True),  # its perception ablation
    **{name: PlannerSpec(controller=name) for name in CONTROLLERS},  # classical robots
}


def planner_spec(name: str) -> PlannerSpec:
    """``PLANNERS[name]``, or an error naming the valid planners."""
    if name not in PLANNERS:
        raise GroupnavError(f"unknown planner {name!r}; valid: {', '.join(PLANNERS)}")
    return PLANNERS[name]


def parse_planners(text: str) -> list[str]:
    """Comma-separated planner names, each checked against ``PLANNERS``."""
    names = [p.strip() for p in text.split(",") if p.strip()]
    unknown = [p for p in names if p not in PLANNERS]
    if unknown or not names:
        raise GroupnavError(f"unknown planner(s) {', '.join(unknown) or '(none given)'}; valid: {', '.join(PLANNERS)}")
    return names


def planner_local_config(planner: str) -> LocalPlannerConfig:
    """The local planner a planner drives with unless NavConfig.local says otherwise."""
    return TIME_AWARE_LOCAL if PLANNERS[planner].time_aware else LocalPlannerConfig()


@dataclass(frozen=True)
class NavConfig:
    planner: str = "direct"
    predictor_split: str = "univ"  # whose shipped weights the robot uses (UNIV: most groups)
    predictor_checkpoint: str | None = None  # a trained checkpoint instead of the shipped weights
    social: SocialPlannerConfig = SocialPlannerConfig()
    spacetime: SpaceTimeConfig = SpaceTimeConfig()  # the least-force planner's
    local: LocalPlannerConfig | None = None  # None: the planner's own (planner_local_config)
    detector: DetectorConfig = DetectorConfig()  # the perception's person detector
    counterfactual: bool = True  # also simulate the episode without the robot (disturbance)
    # s between the robot-free branches of disturbance_window (0: none; needs counterfactual)
    disturbance_window: float = 2.0
    stop_at_goal: bool = True


@dataclass(frozen=True)
class StepRecord:
    """What the stack saw and decided in one simulator step (for recorders such as MCAP)."""

    t: float
    scan: Scan
    tracks: list[Track]
    pose: np.ndarray  # the estimate the stack used (x, y, yaw)
    true_pose: np.ndarray
    goal: np.ndarray
    waypoint: np.ndarray  # map frame
    social_plan: Waypoint | None  # the social planner's latest output (None: no social planner)
    local_path: np.ndarray | None  # (P, 2) the local planner's chosen path, map frame (None: none)
    command: Command


@dataclass
class EpisodeResult:
    metrics: dict
    trace: EpisodeTrace
    waypoints: np.ndarray  # (T, 2) the waypoint in force at each step
    timing: dict
    # per step, where the tracks of the group being followed are ((K, 2), K = 0 when none):
    # what the robot believes it follows, from perception
    followed: list[np.ndarray] = field(default_factory=list)


def _rotate_to_robot(vectors: np.ndarray, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.asarray(vectors, float) @ np.array([[c, -s], [s, c]])


def _to_robot(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    return _rotate_to_robot(np.asarray(points, float) - pose[:2], pose[2])


def _to_map(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.asarray(points, float) @ np.array([[c, s], [-s, c]]) + pose[:2]


def followed_positions(plan: Waypoint | None, tracks: list[Track]) -> np.ndarray:
    """(K, 2) map positions of the tracks the plan follows that are still tracked now."""
    if plan is None or plan.followed_ids is None:
        return np.zeros((0, 2))
    ids = set(int(i) for i in plan.followed_ids)
    return np.array([t.position for t in tracks if t.id in ids], float).reshape(-1, 2)


def people_in_robot_frame(tracks: list[Track], pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tracks' positions and velocities (K, 2) each, robot frame."""
    if not tracks:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return (_to_robot(np.array([t.position for t in tracks], float), pose),
            _rotate_to_robot(np.array([t.velocity for t in tracks], float), pose[2]))


def group_rows(plan: Waypoint | None, tracks: list[Track]) -> np.ndarray | None:
    """The social planner's same-group pairs (``Waypoint.group_pairs``) as rows of ``tracks``
    (P, 2), pairs with a track no longer tracked left out; None without groups."""
    if plan is None or plan.group_pairs is None:
        return None
    if not tracks:
        return np.zeros((0, 2), int)
    match = np.asarray(plan.group_pairs)[..., None] == np.array([t.id for t in tracks], int)  # (P, 2, K)
    return match.argmax(axis=-1)[match.any(axis=-1).all(axis=-1)].reshape(-1, 2)


def obstacle_points(scan: Scan, social_plan: Waypoint | None, pose: np.ndarray, local: LocalPlanner) -> np.ndarray:
    """The scan's points and the social planner's virtual obstacles, robot frame. Virtual
    points within the clearance at the largest path scale (0.45 m · 1.25) of the robot are
    left out: every path starts there, so they would only stop the robot (a real return that
    close does, as it should)."""
    points = scan.points_sensor()
    if social_plan is None or social_plan.obstacles is None or not len(social_plan.obstacles):
        return points
    virtual = _to_robot(social_plan.obstacles, pose)
    reach = local.config.library.clearance * max(local.config.scales)
    return np.concatenate([points, virtual[np.hypot(virtual[:, 0], virtual[:, 1]) > reach]])


def oracle_tracks(records: list[GroundTruth], dt: float) -> list[Track]:
    """Perfect tracks of the walkers present now, from the simulator truth of every step so far:
    histories sampled every 0.4 s like the tracker's (held at the first sighting before it)."""
    now = records[-1]
    stride = int(round(STEP / dt))
    steps = len(records) - 1 - stride * np.arange(HISTORY - 1, -1, -1)  # record index per history row
    history = np.repeat(now.positions[:, None], HISTORY, axis=1)
    valid = np.zeros(len(now.ids), int)
    for row, k in enumerate(steps):  # 8 rows; each vectorised over walkers
        if k < 0:
            continue
        _, now_at, past_at = np.intersect1d(now.ids, records[k].ids, return_indices=True)
        history[now_at, row] = records[k].positions[past_at]
        valid[now_at] += 1
    first = np.minimum(HISTORY - valid, HISTORY - 1)  # rows before a walker's first sighting repeat it
    rows = np.maximum(np.arange(HISTORY)[None], first[:, None])
    history = np.take_along_axis(history, rows[..., None], axis=1)
    return [Track(int(i), now.t, p, v, np.zeros((2, 2)), h, int(n), float(n) * STEP, 0)
            for i, p, v, h, n in zip(now.ids, now.positions, now.velocities, history, valid)]


def _trace(records: list, dt: float, robot_radius: float, goal: np.ndarray) -> EpisodeTrace:
    ids = np.unique(np.concatenate([r.ids for r in records])) if records else np.zeros(0)
    xy = np.full((len(records), len(ids), 2), np.nan)
    radius = np.zeros(len(ids))
    group = np.full(len(ids), -1)
    for t, r in enumerate(records):  # one row per time step; the columns are vectorised
        cols = np.searchsorted(ids, r.ids)
        xy[t, cols] = r.positions
        radius[cols] = r.radii
        group[cols] = r.group
    robot = np.array([r.robot_pose[:2] for r in records])
    return EpisodeTrace(dt, robot, robot_radius, goal, xy, radius, group)


def _counterfactual(scenario: Scenario, seed: int, steps: int, ids: np.ndarray, initial: np.ndarray,
                    robot_xy: np.ndarray) -> np.ndarray:
    """Pedestrian positions (steps, N, 2) of the same seeded episode with the robot invisible.

    Respawns keep clear of where the robot was (``robot_xy`` (steps, 2)) as in the real run,
    so the holds the robot caused are not counted as its disturbance (arrivals still differ
    where the robot changed how a group walked). Only the walkers present at the start
    are compared: a respawned walker gets a new id in order of arrival, which differs once
    the robot has changed who arrives first.
    """
    world = World(replace(scenario, robot=replace(scenario.robot, visible=False)), seed=seed,
                  respawn_ghost=robot_xy[1:])
    compared = np.intersect1d(ids, initial)
    xy = np.full((steps, len(ids), 2), np.nan)
    for t in range(steps):
        gt = world.ground_truth()
        known = np.isin(gt.ids, compared)
        xy[t, np.searchsorted(ids, gt.ids[known])] = gt.positions[known]
        world.step(Command(0.0, 0.0))
    return xy


def _branch_ends(branches: list[tuple[int, World]], window: int, last: int, ids: np.ndarray,
                 robot_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Runs each branch (the step it starts at, a copy of the world then) on for ``window``
    steps, or to step ``last``, with the robot invisible (respawns keeping clear of where it
    was, as in ``_counterfactual``): the steps they end at (B,) and the positions there of
    the walkers ``ids`` (B, len(ids), 2), NaN where absent. Only walkers present at the
    branch's start are placed: an id given at a respawn within the window follows the order
    of arrivals, which the robot can change."""
    ends, xy = [], []
    for start, world in branches:
        end = min(start + window, last)
        if end <= start:
            continue
        present = world.crowd.ids.copy()
        world.scenario = replace(world.scenario, robot=replace(world.scenario.robot, visible=False))
        world.respawn_ghost = robot_xy[1:]
        for _ in range(end - start):
            world.step(Command(0.0, 0.0))
        gt = world.ground_truth()
        known = np.isin(gt.ids, present)
        row = np.full((len(ids), 2), np.nan)
        row[np.searchsorted(ids, gt.ids[known])] = gt.positions[known]
        ends.append(end)
        xy.append(row)
    return np.array(ends, int), np.array(xy, float).reshape(len(ends), len(ids), 2)


def score_records(scenario: Scenario, seed: int, records: list[GroundTruth], robot_radius: float, goal: np.ndarray,
                  counterfactual: bool = True, branches: list[tuple[int, World]] = (), window: int = 0
                  ) -> tuple[EpisodeTrace, dict]:
    """The trace of an episode's ground truth (one record per step) and its metrics, with the
    robot-free counterfactual of the same seed unless ``counterfactual`` is false, and the
    windowed disturbance when ``branches`` (step, copy of the world then) are given, each run
    on for ``window`` steps."""
    trace = _trace(records, scenario.dt, robot_radius, goal)
    ids = np.unique(np.concatenate([r.ids for r in records])) if records else np.zeros(0, int)
    if counterfactual:
        trace.counterfactual_ped_xy = _counterfactual(scenario, seed, len(records), ids, records[0].ids,
                                                     trace.robot_xy)
    if branches:
        trace.branch_end, trace.branch_ped_xy = _branch_ends(list(branches), window, len(records) - 1, ids,
                                                             trace.robot_xy)
    return trace, episode_metrics(trace)


def run_episode(scenario: Scenario, seed: int, config: NavConfig = NavConfig(),
                on_step: Callable[[StepRecord], None] | None = None) -> EpisodeResult:
    """One episode; ``on_step`` receives a :class:`StepRecord` every simulator step. The
    stack runs on one thread, as on the robot's one core (the small per-cycle tensors only
    lose from threads, badly so on a loaded machine)."""
    planner_spec(config.planner)
    if config.disturbance_window < 0:
        raise GroupnavError(f"disturbance_window must be >= 0 s, got {config.disturbance_window}")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _run_episode(scenario, seed, config, on_step)
    finally:
        torch.set_num_threads(threads)


def _run_episode(scenario: Scenario, seed: int, config: NavConfig, on_step) -> EpisodeResult:
    world = World(scenario, seed=seed)
    goal = world.robot_goal.copy()
    spec = PLANNERS[config.planner]
    perception = Perception(world.prior_map(), config.detector)
    local = LocalPlanner(config.local or planner_local_config(config.planner))
    controller = None
    if spec.controller is not None:
        controller = CONTROLLERS[spec.controller](world.prior_map(), world.robot.limits, world.dt)
    social = None
    if spec.predictor is not None:
        predictor = build_predictor(spec.predictor, config.predictor_split, config.predictor_checkpoint)
        social_config = config.social
        if spec.paper_robot:
            social_config = replace(social_config, follow_groups=False, predicted_obstacles=False,
                                    group_space_obstacles=False)
        social = SocialPlanner(predictor, social_config, seed=seed)
    least_force = None
    if spec.least_force:
        least_force = SpaceTimePlanner(world.prior_map(), world.robot.limits.radius, config.spacetime)
    history = RobotHistory()
    waypoint, social_plan = goal, None
    next_plan = 0.0
    records, waypoints, followed = [], [], []
    window = int(round(config.disturbance_window / world.dt)) if config.counterfactual else 0
    branches = []  # (step, a copy of the world then): the windowed disturbance's robot-free branches
    cost = {"perception": 0.0, "social": 0.0, "local": 0.0}
    per_step = []  # the whole stack's time per step, for medians
    steps = 0
    while not world.done:
        records.append(world.ground_truth())
        if window and steps % window == 0:
            branches.append((steps, copy.deepcopy(world)))
        t0 = time.perf_counter()
        scan = world.scan()
        tracks = perception.step(scan)
        if spec.oracle:
            tracks = oracle_tracks(records, world.dt)
        t1 = time.perf_counter()
        pose = scan.pose  # the state estimate, never the true pose
        history.add(world.t, pose[:2])
        if social is not None and world.t >= next_plan - 1e-9:
            oracle_groups = records[-1].group if spec.oracle else None
            social_plan = social.plan(world.t, history.samples(world.t), tracks, goal, oracle_groups)
            waypoint = social_plan.position
            next_plan += config.social.period
        elif least_force is not None and world.t >= next_plan - 1e-9:
            social_plan = least_force.plan(world.t, pose[:2], tracks, goal)
            waypoint = social_plan.position
            next_plan += config.spacetime.period
        t2 = time.perf_counter()
        local_path = None
        if controller is not None:
            command = controller.command(world.t, pose, (world.robot.v, world.robot.omega), goal, tracks, scan)
        else:
            plan = local.plan(obstacle_points(scan, social_plan, pose, local), _to_robot(waypoint, pose),
                              people_in_robot_frame(tracks, pose) if local.config.predict_people else None,
                              group_rows(social_plan, tracks) if local.config.group_space else None)
            command = local.follow(plan, _to_robot(goal, pose), world.dt,
                                   None if social_plan is None else social_plan.speed_limit)
            local_path = None if plan.path is None else _to_map(plan.path, pose)
        t3 = time.perf_counter()
        cost["perception"] += t1 - t0
        cost["social"] += t2 - t1
        cost["local"] += t3 - t2
        per_step.append(t3 - t0)
        waypoints.append(np.asarray(waypoint, float))
        followed.append(followed_positions(social_plan, tracks))
        if on_step is not None:
            on_step(StepRecord(world.t, scan, tracks, pose, world.robot.pose.copy(), goal, np.asarray(waypoint, float),
                               social_plan, local_path, command))
        world.step(command)
        steps += 1
        if config.stop_at_goal and world.robot_at_goal():
            records.append(world.ground_truth())
            waypoints.append(np.asarray(waypoint, float))
            followed.append(followed[-1])
            break
    trace, metrics = score_records(scenario, seed, records, world.robot.limits.radius, goal, config.counterfactual,
                                   branches, window)
    timing = {k: 1e3 * v / max(steps, 1) for k, v in cost.items()}
    timing["stack_ms_per_step"] = sum(timing.values())
    timing["stack_ms_median"] = 1e3 * float(np.median(per_step)) if per_step else 0.0
    return EpisodeResult(metrics, trace, np.array(waypoints), timing, followed)
