"""Drive the robot through the paper's scene with the social planner, through the Python API.

    python examples/navigate_paper_scene.py [--planner group-navigan] [--seed 3] [--out out/example]

Prints the episode's metrics and writes the trajectory figure.
"""

import argparse
from pathlib import Path

from groupnav.nav.loop import NavConfig, run_episode
from groupnav.sim.scenario import load_scenario
from groupnav.viz.episode import plot_trajectories

parser = argparse.ArgumentParser()
parser.add_argument("--planner", default="group-navigan")
parser.add_argument("--seed", type=int, default=3)
parser.add_argument("--out", default="out/example")
args = parser.parse_args()

scenario = load_scenario("paper-6groups")  # or a TOML file of your own
result = run_episode(scenario, args.seed, NavConfig(planner=args.planner))
for key, value in result.metrics.items():
    print(f"{key:28s} {value}")
Path(args.out).mkdir(parents=True, exist_ok=True)
print(plot_trajectories({args.planner: result.trace}, Path(args.out) / "trajectories.png", scenario.segments()))
