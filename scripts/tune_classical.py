"""Grid search of a classical robot's parameters on tuning seeds (never the reported seeds 0–19).

Usage: python scripts/tune_classical.py orca|social-force [--seed 1000] [--episodes 20]
       [--scenarios paper-2groups,paper-6groups] KEY=V1,V2 ...

Every combination of the given values (top-level fields of OrcaConfig or
SocialForceRobotConfig) runs the episodes on each scenario; one line per
combination: success rate, collisions, group intrusions per episode, disturbance
and time to goal, averaged over the scenarios.
"""

from __future__ import annotations

import argparse
import itertools
from dataclasses import replace
from functools import partial

import numpy as np

import groupnav.nav.planners as planners
from groupnav.cli.args import seed_arg
from groupnav.nav.experiments import run_experiment
from groupnav.planning.classical import (
    CONTROLLERS,
    OrcaConfig,
    OrcaController,
    SocialForceController,
    SocialForceRobotConfig,
)
from groupnav.sim.scenario import load_scenario

ROBOTS = {"orca": (OrcaController, OrcaConfig), "social-force": (SocialForceController, SocialForceRobotConfig)}
SHOWN = ["success_rate", "collisions_per_episode", "group_intrusions_per_episode", "disturbance", "time_to_goal"]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("robot", choices=list(ROBOTS))
    p.add_argument("--seed", type=seed_arg, default=1000)
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--scenarios", default="paper-2groups,paper-6groups")
    p.add_argument("grid", nargs="*", help="KEY=V1,V2,...")
    args = p.parse_intermixed_args()
    if args.seed < 20:
        raise SystemExit("seeds 0–19 are the reported ones: tune on others")
    cls, config_cls = ROBOTS[args.robot]
    keys = [g.split("=", 1)[0] for g in args.grid]
    values = [[float(v) for v in g.split("=", 1)[1].split(",")] for g in args.grid]
    scenarios = [load_scenario(s) for s in args.scenarios.split(",")]
    print(" ".join(keys + SHOWN), flush=True)
    for combo in itertools.product(*values):
        name = f"{args.robot}-tuning"
        CONTROLLERS[name] = partial(cls, config=replace(config_cls(), **dict(zip(keys, combo))))
        planners.PLANNERS[name] = planners.Planner(planners.classical(name), None)
        figures = [run_experiment(s, name, args.episodes, args.seed, progress=False)["metrics"] for s in scenarios]
        means = [np.mean([f[k]["mean"] for f in figures if f[k]["mean"] is not None]) for k in SHOWN]
        print(" ".join(f"{v:g}" for v in combo) + " " + " ".join(f"{m:.3f}" for m in means), flush=True)


if __name__ == "__main__":
    main()
