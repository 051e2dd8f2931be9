"""What the episode-analysis scripts share: their command-line options and episode loop."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable, Iterator
from dataclasses import replace

from groupnav.cli.args import seed_arg
from groupnav.cli.nav import _nav_config
from groupnav.nav.loop import EpisodeResult, StepRecord, run_episode
from groupnav.report import print_json
from groupnav.sim.scenario import Scenario


def episode_parser(description: str, json_help: str) -> argparse.ArgumentParser:
    """--planner, --scenario, --seed, --episodes, --set (as ``nav run``'s) and --json; a script
    adds its own."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--planner", default="direct")
    parser.add_argument("--scenario", default="paper-6groups")
    parser.add_argument("--seed", type=seed_arg, default=0)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--set", action="append", default=[], metavar="social.KEY=VALUE|local.KEY=VALUE")
    parser.add_argument("--json", action="store_true", help=json_help)
    return parser


def add_window(parser: argparse.ArgumentParser) -> None:
    """--start and --end (s) of a window of one episode (--seed): for the tracing scripts."""
    parser.add_argument("--start", type=float, default=0.0, metavar="S")
    parser.add_argument("--end", type=float, default=math.inf, metavar="S")
    parser.set_defaults(episodes=1)


def check_window(parser: argparse.ArgumentParser, args: argparse.Namespace, one_episode: bool = True) -> None:
    """Exit 2 unless ``add_window``'s options trace a non-empty window of one episode (of at
    least one with ``one_episode`` False)."""
    if args.episodes != 1 if one_episode else args.episodes < 1:
        parser.error(
            f"--episodes: this script traces {'one episode (--seed)' if one_episode else 'at least one'}, "
            f"got {args.episodes}"
        )
    if not args.start < args.end:
        parser.error(f"--start must be before --end, got {args.start} and {args.end}")


def episodes(
    scenario: Scenario,
    planner: str,
    seed: int,
    count: int,
    overrides: list[str] = (),
    on_step: Callable[[StepRecord], None] | None = None,
) -> Iterator[tuple[int, EpisodeResult]]:
    """(seed, result) of seeds seed … seed + count − 1, without the counterfactual run;
    ``overrides`` as ``nav run --set``; ``on_step`` as ``run_episode``'s."""
    config = replace(
        _nav_config(argparse.Namespace(planner=planner, checkpoint=None, set=list(overrides))), counterfactual=False
    )
    for s in range(seed, seed + count):
        yield s, run_episode(scenario, s, config, on_step)


def print_report(out: dict, as_json: bool) -> None:
    """All of ``out`` as JSON with --json, else its "summary" only."""
    if as_json:
        print_json(out)
    else:
        print(json.dumps(out["summary"], indent=2))
