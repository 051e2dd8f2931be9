"""What the episode-analysis scripts share: their command-line options and episode loop."""

from __future__ import annotations

import argparse
import json
from typing import Iterator

from groupnav.nav.loop import EpisodeResult, NavConfig, run_episode
from groupnav.report import print_json
from groupnav.sim.scenario import Scenario


def episode_parser(description: str, json_help: str) -> argparse.ArgumentParser:
    """--planner, --scenario, --seed, --episodes and --json; a script adds its own."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--planner", default="direct")
    parser.add_argument("--scenario", default="paper-6groups")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--json", action="store_true", help=json_help)
    return parser


def episodes(scenario: Scenario, planner: str, seed: int, count: int) -> Iterator[tuple[int, EpisodeResult]]:
    """(seed, result) of seeds seed … seed + count − 1, without the counterfactual run."""
    for s in range(seed, seed + count):
        yield s, run_episode(scenario, s, NavConfig(planner=planner, counterfactual=False))


def print_report(out: dict, as_json: bool) -> None:
    """All of ``out`` as JSON with --json, else its "summary" only."""
    if as_json:
        print_json(out)
    else:
        print(json.dumps(out["summary"], indent=2))
