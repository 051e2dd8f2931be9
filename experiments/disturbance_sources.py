"""Where a planner's pedestrian disturbance comes from, against a robot that never moves.

Usage: python experiments/disturbance_sources.py --planner P [--scenario S] [--seed N]
[--episodes N] [--near M] [--json]

Per seed, the planner's episode and its robot-free counterfactual give each walker's
mean deviation (the ``disturbance`` metric averages it over walkers). Each walker is
"near" when it came within ``--near`` metres (centre distance) of the robot at some
step. The same seed is then run with the robot parked at its start (the local
planner's top speed 0) for as long as the planner's episode lasted: what the metric
reads for a robot that only stands there, that is, how much of the figure is the
crowd's sensitivity to a robot it merely sees rather than the robot's driving.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from _episodes import episode_parser, print_report

from groupnav.eval.navigation import counterfactual_deviation, disturbance
from groupnav.nav.loop import NavConfig, run_episode
from groupnav.nav.planners import planner_local_config
from groupnav.sim.scenario import load_scenario


def walker_deviation(trace) -> tuple[np.ndarray, np.ndarray]:
    """Each compared walker's mean deviation from its counterfactual (m) and its closest
    centre distance to the robot (m), the walkers ``disturbance`` averages over."""
    real, _, both, dev = counterfactual_deviation(trace)
    to_robot = np.linalg.norm(np.nan_to_num(real, nan=np.inf) - trace.robot_xy[: len(real), None], axis=-1)
    seen = both.sum(0)
    walkers = seen > 0
    closest = np.where(both, to_robot, np.inf).min(axis=0)
    return dev.sum(0)[walkers] / seen[walkers], closest[walkers]


def main() -> None:
    parser = episode_parser(__doc__.splitlines()[0], "print the summary and every episode as JSON")
    parser.add_argument("--near", type=float, default=3.0, metavar="M")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    parked_local = replace(planner_local_config("direct"), max_speed=0.0)
    rows, walkers = [], []
    for seed in range(args.seed, args.seed + args.episodes):
        trace = run_episode(scenario, seed, NavConfig(planner=args.planner)).trace
        length = len(trace.robot_xy) * trace.dt
        # half a step short of the episode's length: the same number of recorded steps
        parked = run_episode(
            replace(scenario, duration=length - 0.5 * trace.dt),
            seed,
            NavConfig(planner="direct", local=parked_local, stop_at_goal=False),
        ).trace
        dev, closest = walker_deviation(trace)
        walkers.append(np.stack([dev, closest], 1))
        rows.append(
            {
                "seed": seed,
                "seconds": length,
                "disturbance": disturbance(trace)["position_deviation"],
                "parked_disturbance": disturbance(parked)["position_deviation"],
                "parked_moved": float(np.linalg.norm(parked.robot_xy[-1] - parked.robot_xy[0])),
            }
        )
    allw = np.concatenate(walkers)
    near = allw[:, 1] <= args.near
    total = float(allw[:, 0].sum())
    summary = {
        "planner": args.planner,
        "scenario": scenario.name,
        "episodes": args.episodes,
        "near_m": args.near,
        "disturbance": float(np.mean([r["disturbance"] for r in rows])),
        "parked_disturbance": float(np.mean([r["parked_disturbance"] for r in rows])),
        "walkers": int(len(allw)),
        "near_fraction": float(near.mean()),
        "near_mean_deviation": float(allw[near, 0].mean()) if near.any() else None,
        "far_mean_deviation": float(allw[~near, 0].mean()) if (~near).any() else None,
        "near_share_of_total": float(allw[near, 0].sum() / total) if total > 0 else None,
    }
    print_report({"summary": summary, "episodes": rows}, args.json)


if __name__ == "__main__":
    main()
