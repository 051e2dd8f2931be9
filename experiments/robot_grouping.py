"""How often the group classifier puts the robot (agent 0) in a group during episodes.

Usage: python experiments/robot_grouping.py [SEED ...]

With Group-Navi GAN the robot's own path hears other agents only through group
pooling, so if the robot is never grouped its force branch pools only itself.
"""

from __future__ import annotations

import sys

import groupnav.predict.neural as neural
from groupnav.nav.loop import NavConfig, run_episode
from groupnav.sim.scenario import load_scenario


def main(seeds: list[int]) -> None:
    grouped: list[bool] = []
    classify = neural.same_group_flags

    def recording(obs, mask, dt=None):
        flags = classify(obs, mask, dt)
        grouped.append(bool(flags[0, 0].any()))
        return flags

    neural.same_group_flags = recording  # observe the planner's own calls
    for seed in seeds:
        grouped.clear()
        run_episode(
            load_scenario("paper-6groups"), seed, NavConfig(planner="group-navigan-paper", counterfactual=False)
        )
        print(f"seed {seed}: robot in a group at {sum(grouped)} of {len(grouped)} planning calls")


if __name__ == "__main__":
    main([int(s) for s in sys.argv[1:]] or [0, 1, 2])
