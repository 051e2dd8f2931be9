"""How often the group classifier puts the robot (agent 0) in a group during episodes.

    python experiments/robot_grouping.py [--planner group-intent] [--scenario paper-2groups] [--seeds 0 1 2 3 4]

Group-aware models hear others' groups through I_ij; the robot falls in with a group by
the model only if the classifier groups it with one. Counted over the distinct plans of
each episode (the plan's I_ij, row 0).
"""

from __future__ import annotations

import argparse

import numpy as np

from groupnav.nav.loop import NavConfig, run_episode
from groupnav.sim.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--planner", default="group-intent")
    parser.add_argument("--scenario", default="paper-2groups")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    total = grouped = 0
    for seed in args.seeds:
        plans: dict[int, bool] = {}

        def hook(record, plans: dict[int, bool] = plans) -> None:  # this episode's
            plan = record.plan
            if plan is not None and plan.same_group is not None and id(plan) not in plans:
                plans[id(plan)] = bool(np.asarray(plan.same_group)[0, 1:].any())

        run_episode(scenario, seed, NavConfig(planner=args.planner, counterfactual=False), on_step=hook)
        print(f"seed {seed}: robot in a group in {sum(plans.values())} of {len(plans)} plans")
        total, grouped = total + len(plans), grouped + sum(plans.values())
    print(f"all: {grouped} of {total} plans ({100 * grouped / max(total, 1):.1f} %)")


if __name__ == "__main__":
    main()
