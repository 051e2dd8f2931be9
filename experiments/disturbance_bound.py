"""How little any robot could disturb the crowd: a clairvoyant, holonomic robot's disturbance.

Usage: python experiments/disturbance_bound.py [--scenario S] [--seed N] [--episodes N]
[--deadline S] [--replan S] [--forecast true|cv] [--cell M] [--layer S] [--samples K]
[--margin M] [--time-weight W] [--window S] [--json]

The robot sees the future: every ``--replan`` seconds it copies the world, runs the copy
on with the robot invisible (the crowd's future as it would be from now without it),
and searches a space-time grid (``--cell`` m, layers of ``--layer`` s, any speed up to
the robot's top speed in any direction, no acceleration or turning limits) for the path
to the goal, arriving within ``--deadline`` s of the start, that minimises the social
force it would exert on the walkers (the simulator's own Moussaïd interaction,
integrated over time: the velocity it would push into them) while keeping ``--margin``
m from each. It drives that path in the real episode, where the crowd reacts to it, and
the episode is scored like any planner's (``groupnav.eval.navigation``). With
``--forecast cv`` it plans instead on each walker going on at its present velocity: a
robot with perfect perception but no foresight.

Knowing the future, holonomic and minimising the crowd model's own force, this robot is
far better placed than any planner driving the real robot from its scans. Its
disturbance estimates the least a robot can achieve; it is not a proof (the search is on
a grid and minimises force, not the deviation the metric measures). Set
``MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=2000000000`` in the environment:
otherwise glibc maps and unmaps every large temporary array, which more than doubles
the run time.
"""

from __future__ import annotations

import argparse
import copy
import math
from dataclasses import asdict, dataclass, replace

import numpy as np
from _episodes import print_report
from tqdm import tqdm

from groupnav.cli.args import seed_arg
from groupnav.core.forces import SocialForceParams
from groupnav.core.motion import Command
from groupnav.nav.loop import score_records
from groupnav.planning.spacetime import robot_force
from groupnav.sim.scenario import Scenario, load_scenario
from groupnav.sim.world import World


def robot_free_future(world: World, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Every walker row's position and velocity (steps + 1, N, 2) from ``world``'s present on,
    with the robot made invisible (respawns reuse their rows, so N stays fixed)."""
    ahead = copy.deepcopy(world)
    ahead.scenario = replace(ahead.scenario, robot=replace(ahead.scenario.robot, visible=False))
    pos, vel = [], []
    for _ in range(steps + 1):
        pos.append(ahead.crowd.pos.copy())
        vel.append(ahead.crowd.vel.copy())
        ahead.step(Command(0.0, 0.0))
    return np.array(pos), np.array(vel)


@dataclass(frozen=True)
class Search:
    """The space-time search: grid cell (m), seconds between layers, force samples per layer,
    least planned gap to a walker (m), and the cost of a second (m/s of force integral)."""

    cell: float = 0.2
    layer: float = 0.5
    samples: int = 2
    margin: float = 0.2
    time_weight: float = 0.0


def plan_path(
    scenario: Scenario,
    start: np.ndarray,
    pos: np.ndarray,
    vel: np.ndarray,
    radius: np.ndarray,
    layers: int,
    search: Search,
    params: SocialForceParams,
) -> tuple[np.ndarray, float] | None:
    """Grid positions at every layer (K + 1, 2), K ≤ ``layers``, of the least-force path from
    ``start`` (a grid point) to the goal through the walkers' future ``pos``, ``vel``
    (layers · steps per layer + 1, N, 2), and its force integral (m/s); ``None`` if no
    path reaches the goal in time."""
    rs = scenario.robot
    dt, cell, layer = scenario.dt, search.cell, search.layer
    per_layer = int(round(layer / dt))
    lo = rs.radius + 0.1
    xs = np.arange(lo, scenario.area[0] - lo + 1e-9, cell)
    ys = np.arange(lo, scenario.area[1] - lo + 1e-9, cell)
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), -1)  # (X, Y, 2)
    nx, ny = grid.shape[:2]
    reach = rs.max_speed * layer / cell
    r = int(math.floor(reach))
    offsets = np.array([(i, j) for i in range(-r, r + 1) for j in range(-r, r + 1) if i * i + j * j <= reach**2])
    start_cell = tuple(np.round((start - lo) / cell).astype(int))
    goal_cells = np.linalg.norm(grid - np.array(rs.goal), axis=-1) <= 0.3 - 1e-6
    if goal_cells[start_cell]:
        return start[None], 0.0
    cost = np.full((nx, ny), np.inf)
    cost[start_cell] = 0.0
    choice = np.zeros((layers, nx, ny), np.int8)
    sub = np.linspace(0, per_layer, search.samples, endpoint=False).astype(int) + per_layer // (2 * search.samples)
    best, best_layer, best_cell = np.inf, None, None
    for k in range(layers):
        new = np.full_like(cost, np.inf)
        for m, (i, j) in enumerate(offsets):
            v = np.array([i, j]) * cell / layer
            leave = (slice(max(0, -i), nx - max(0, i)), slice(max(0, -j), ny - max(0, j)))
            enter = (slice(max(0, i), nx - max(0, -i)), slice(max(0, j), ny - max(0, -j)))
            src = grid[leave]
            total = cost[leave] + search.time_weight * layer
            for s in sub:  # the force at a few of the layer's steps stands for all of them
                step = k * per_layer + s
                total = total + robot_force(
                    src + s * dt * v,
                    np.broadcast_to(v, src.shape),
                    pos[step],
                    vel[step],
                    radius,
                    rs.radius,
                    search.margin,
                    params,
                ) * (layer / search.samples)
            better = total < new[enter]
            new[enter][better] = total[better]
            choice[k][enter][better] = m
        cost = new
        arrive = np.where(goal_cells, cost, np.inf)
        if arrive.min() < best:
            best, best_layer = float(arrive.min()), k + 1
            best_cell = np.array(np.unravel_index(np.argmin(arrive), arrive.shape))
    if best_layer is None:
        return None
    cells = [best_cell]
    for k in range(best_layer - 1, -1, -1):
        cells.append(cells[-1] - offsets[choice[k][tuple(cells[-1])]])
    cells = np.array(cells[::-1])
    return grid[cells[:, 0], cells[:, 1]], best


def constant_velocity_future(world: World, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """What a robot that knows only the walkers' present positions and velocities would
    forecast: each walking on at its current velocity (steps + 1, N, 2)."""
    t = np.arange(steps + 1)[:, None, None] * world.dt
    return world.crowd.pos[None] + t * world.crowd.vel[None], np.repeat(world.crowd.vel[None], steps + 1, 0)


FORECASTS = {"true": robot_free_future, "cv": constant_velocity_future}


def run_clairvoyant(
    scenario: Scenario,
    seed: int,
    deadline: float,
    replan: float,
    forecast: str,
    search: Search,
    params: SocialForceParams,
    window: float = 2.0,
) -> dict:
    """Drives the robot along least-force paths (linear between layers), planned at the start
    and again every ``replan`` s (0: never) on the ``forecast`` of the crowd as it is then,
    and scores the episode with its robot-free counterfactual and, every ``window`` s (0:
    none), robot-free branches (``disturbance_window``), as ``run_episode`` does."""
    world = World(scenario, seed=seed, params=params)
    per_layer = int(round(search.layer / scenario.dt))
    every = int(round(replan / search.layer)) if replan > 0 else None
    total_layers = int(deadline / search.layer)
    records, path, at, forces = [], None, 0, []
    every_window = int(round(window / scenario.dt))
    branches = []  # (step, a copy of the world then), as in run_episode
    for k in range(total_layers):
        if path is None or (every and k % every == 0) or at + 1 >= len(path):
            layers = total_layers - k
            pos, vel = FORECASTS[forecast](world, layers * per_layer)
            planned = plan_path(scenario, world.robot.position, pos, vel, world.crowd.radius, layers, search, params)
            if planned is None:
                return {"seed": seed, "planned": False, "at_s": round(world.t, 2)}
            path, plan_force = planned
            forces.append(plan_force)
            at = 0
            if len(path) == 1:
                break
        a, b = path[at], path[at + 1]
        at += 1
        move = (b - a) / per_layer
        speed = float(np.linalg.norm(move)) / scenario.dt
        yaw = math.atan2(move[1], move[0]) if speed > 1e-9 else world.robot.pose[2]
        for s in range(per_layer):
            if every_window and len(records) % every_window == 0:
                branches.append((len(records), copy.deepcopy(world)))
            records.append(world.ground_truth())
            world.robot.pose[:] = (*(a + s * move), yaw)
            world.robot.v, world.robot.omega = speed, 0.0
            world.step(Command(speed, 0.0))
            if world.robot_at_goal():
                break
        if world.robot_at_goal():
            break
    records.append(world.ground_truth())
    trace, m = score_records(
        scenario,
        seed,
        records,
        world.robot.limits.radius,
        world.robot_goal.copy(),
        branches=branches,
        window=every_window,
    )
    speed = np.linalg.norm(np.diff(trace.robot_xy, axis=0), axis=1) / trace.dt
    return {
        "seed": seed,
        "planned": True,
        "plans": len(forces),
        "first_plan_force_integral": forces[0],
        "still_time_frac": float((speed < 0.1).mean()),
        **{
            k: m[k]
            for k in (
                "success",
                "collisions",
                "min_gap",
                "disturbance",
                "disturbance_window",
                "time_to_goal",
                "group_intrusions",
                "path_ratio",
                "personal_time_frac",
            )
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-6groups")
    parser.add_argument("--seed", type=seed_arg, default=0)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--deadline", type=float, default=28.0, help="arrive within this many seconds")
    parser.add_argument("--replan", type=float, default=2.0, help="seconds between plans (0: plan once)")
    parser.add_argument(
        "--forecast",
        choices=sorted(FORECASTS),
        default="true",
        help="plan on the crowd's true robot-free future, or on each walker's present velocity",
    )
    parser.add_argument("--cell", type=float, default=Search.cell, help="grid cell (m)")
    parser.add_argument("--layer", type=float, default=Search.layer, help="seconds between grid layers")
    parser.add_argument(
        "--samples", type=int, default=Search.samples, help="steps per layer at which the force is evaluated"
    )
    parser.add_argument("--margin", type=float, default=Search.margin, help="least gap to any walker in the plan (m)")
    parser.add_argument(
        "--time-weight", type=float, default=Search.time_weight, help="cost of a second, in m/s of force integral"
    )
    parser.add_argument(
        "--window",
        type=float,
        default=2.0,
        help="seconds between the robot-free branches of disturbance_window (0: none)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary and every episode as JSON")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    per_layer = round(args.layer / scenario.dt)
    if args.cell <= 0 or per_layer < 1 or abs(per_layer * scenario.dt - args.layer) > 1e-9:
        parser.error(f"--cell must be > 0 and --layer a multiple of the scenario's step ({scenario.dt} s)")
    if not 1 <= args.samples <= per_layer or args.deadline <= 0 or args.replan < 0 or args.window < 0:
        parser.error(
            f"--samples must be 1 … {per_layer} (steps per layer), --deadline > 0, --replan ≥ 0 and --window ≥ 0"
        )
    if args.replan > 0 and (
        round(args.replan / args.layer) < 1 or abs(round(args.replan / args.layer) * args.layer - args.replan) > 1e-9
    ):
        parser.error(f"--replan must be 0 or a multiple of --layer ({args.layer} s)")
    search = Search(args.cell, args.layer, args.samples, args.margin, args.time_weight)
    params = SocialForceParams()
    rows = [
        run_clairvoyant(scenario, seed, args.deadline, args.replan, args.forecast, search, params, args.window)
        for seed in tqdm(range(args.seed, args.seed + args.episodes), desc="episodes")
    ]
    ok = [r for r in rows if r["planned"]]

    def mean(key: str) -> float | None:
        x = [r[key] for r in ok if r[key] is not None]
        return float(np.mean(x)) if x else None

    summary = {
        "scenario": scenario.name,
        "seeds": [args.seed, args.seed + args.episodes - 1],
        "deadline_s": args.deadline,
        "replan_s": args.replan,
        "forecast": args.forecast,
        **asdict(search),
        "planned": len(ok),
        "episodes": len(rows),
        "success_rate": mean("success"),
        "window_s": args.window,
        **{
            k: mean(k)
            for k in (
                "disturbance",
                "disturbance_window",
                "collisions",
                "time_to_goal",
                "group_intrusions",
                "path_ratio",
                "still_time_frac",
                "personal_time_frac",
            )
        },
    }
    print_report({"summary": summary, "episodes": rows}, args.json)


if __name__ == "__main__":
    main()
