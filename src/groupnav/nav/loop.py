"""The navigation loop: simulator → scan → perception → social planner → local planner → robot.

Rates as on the paper's robot: scans, tracking and local planning every
simulator step (0.1 s, 10 Hz), the social planner every 0.4 s (2.5 Hz). Nothing
here reads simulator ground truth except to record it for the metrics (and the
oracle ablations, which say so in their name).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import torch

from groupnav.errors import GroupnavError
from groupnav.eval.navigation import EpisodeTrace, episode_metrics
from groupnav.perception.pipeline import Perception
from groupnav.planning.local import LocalPlanner
from groupnav.planning.social import RobotHistory, SocialPlanner, SocialPlannerConfig
from groupnav.predict.registry import build_predictor
from groupnav.sim.robot import Command
from groupnav.sim.scenario import Scenario
from groupnav.sim.world import World

# planner name → predictor behind the social planner (None: head straight for the goal)
PLANNERS: dict[str, str | None] = {
    "direct": None,  # the paper's "without social model"
    "group-navigan": "group-navigan",  # the paper's system
    "navigan": "navigan",  # ablation: pooling without groups
    "sgan": "sgan",  # ablation: a predictor that does not know the goal
    "cv": "cv",  # ablation: the robot's own constant-velocity extrapolation
}


@dataclass(frozen=True)
class NavConfig:
    planner: str = "direct"
    predictor_split: str = "univ"  # whose shipped weights the robot uses (UNIV: most groups)
    social: SocialPlannerConfig = SocialPlannerConfig()
    counterfactual: bool = True  # also simulate the episode without the robot (disturbance)
    stop_at_goal: bool = True


@dataclass
class EpisodeResult:
    metrics: dict
    trace: EpisodeTrace
    waypoints: np.ndarray  # (T, 2) the waypoint in force at each step
    timing: dict


def _to_robot(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (np.asarray(points, float) - pose[:2]) @ np.array([[c, -s], [s, c]])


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


def _counterfactual(scenario: Scenario, seed: int, steps: int, ids: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """Pedestrian positions (steps, N, 2) of the same seeded episode with the robot invisible.

    Only the walkers present at the start are compared: a respawned walker gets a new
    id in order of arrival, which differs once the robot has changed who arrives first.
    """
    world = World(replace(scenario, robot=replace(scenario.robot, visible=False)), seed=seed)
    compared = np.intersect1d(ids, initial)
    xy = np.full((steps, len(ids), 2), np.nan)
    for t in range(steps):
        gt = world.ground_truth()
        known = np.isin(gt.ids, compared)
        xy[t, np.searchsorted(ids, gt.ids[known])] = gt.positions[known]
        world.step(Command(0.0, 0.0))
    return xy


def run_episode(scenario: Scenario, seed: int, config: NavConfig = NavConfig()) -> EpisodeResult:
    """One episode; the stack runs on one thread, as on the robot's one core (the small
    per-cycle tensors only lose from threads, badly so on a loaded machine)."""
    if config.planner not in PLANNERS:
        raise GroupnavError(f"unknown planner {config.planner!r}; valid: {', '.join(PLANNERS)}")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        return _run_episode(scenario, seed, config)
    finally:
        torch.set_num_threads(threads)


def _run_episode(scenario: Scenario, seed: int, config: NavConfig) -> EpisodeResult:
    world = World(scenario, seed=seed)
    goal = world.robot_goal.copy()
    perception = Perception(world.prior_map())
    local = LocalPlanner()
    predictor_name = PLANNERS[config.planner]
    social = None
    if predictor_name is not None:
        social = SocialPlanner(build_predictor(predictor_name, config.predictor_split), config.social, seed=seed)
    history = RobotHistory()
    waypoint = goal
    next_plan = 0.0
    records, waypoints = [], []
    cost = {"perception": 0.0, "social": 0.0, "local": 0.0}
    per_step = []  # the whole stack's time per step, for medians
    steps = 0
    while not world.done:
        records.append(world.ground_truth())
        t0 = time.perf_counter()
        scan = world.scan()
        tracks = perception.step(scan)
        t1 = time.perf_counter()
        pose = scan.pose  # the state estimate, never the true pose
        history.add(world.t, pose[:2])
        if social is not None and world.t >= next_plan - 1e-9:
            waypoint = social.plan(world.t, history.samples(world.t), tracks, goal).position
            next_plan += config.social.period
        t2 = time.perf_counter()
        plan = local.plan(scan.points_sensor(), _to_robot(waypoint, pose))
        command = local.follow(plan, _to_robot(goal, pose), world.dt)
        t3 = time.perf_counter()
        cost["perception"] += t1 - t0
        cost["social"] += t2 - t1
        cost["local"] += t3 - t2
        per_step.append(t3 - t0)
        waypoints.append(np.asarray(waypoint, float))
        world.step(command)
        steps += 1
        if config.stop_at_goal and world.robot_at_goal():
            records.append(world.ground_truth())
            waypoints.append(np.asarray(waypoint, float))
            break
    trace = _trace(records, world.dt, world.robot.limits.radius, goal)
    if config.counterfactual:
        ids = np.unique(np.concatenate([r.ids for r in records]))
        trace.counterfactual_ped_xy = _counterfactual(scenario, seed, len(records), ids, records[0].ids)
    metrics = episode_metrics(trace)
    timing = {k: 1e3 * v / max(steps, 1) for k, v in cost.items()}
    timing["stack_ms_per_step"] = sum(timing.values())
    timing["stack_ms_median"] = 1e3 * float(np.median(per_step)) if per_step else 0.0
    return EpisodeResult(metrics, trace, np.array(waypoints), timing)
