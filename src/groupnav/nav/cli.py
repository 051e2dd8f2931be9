"""``groupnav nav run``: navigation experiments in the simulator."""

from __future__ import annotations

import argparse

from groupnav.errors import GroupnavError
from groupnav.integrations.foxglove import McapRecorder
from groupnav.nav.experiments import run_experiment
from groupnav.nav.loop import PLANNERS, NavConfig, run_episode
from groupnav.report import markdown_table, print_json
from groupnav.sim.scenario import load_scenario


def _fmt(m: dict) -> str:
    if m["mean"] is None:
        return "—"
    lo, hi = m["ci95"]
    return f"{m['mean']:.3g} [{lo:.3g}, {hi:.3g}]"


def _cmd_run(args: argparse.Namespace) -> int:
    if args.planner not in PLANNERS:
        raise GroupnavError(f"unknown planner {args.planner!r}; valid: {', '.join(PLANNERS)}")
    if args.episodes < 1 or args.workers < 1:
        raise GroupnavError("--episodes and --workers must be >= 1")
    scenario = load_scenario(args.scenario)
    if args.mcap:  # the first seed's episode again (seeded episodes repeat exactly), recorded
        with McapRecorder(args.mcap, scenario.segments()) as recorder:
            run_episode(scenario, args.seed, NavConfig(planner=args.planner, counterfactual=False), on_step=recorder)
    summary = run_experiment(scenario, args.planner, args.episodes, args.seed, args.workers, args.out,
                             progress=not args.json)
    if args.mcap:
        summary["mcap"] = {"file": args.mcap, "seed": args.seed}
    if args.json:
        print_json(summary)
        return 0
    print(f"{summary['planner']} on {summary['scenario']}: {summary['episodes']} episodes "
          f"({summary['failed_episodes']} failed); mean [95 % CI]")
    print(markdown_table(["metric", "value"], [[k, _fmt(v)] for k, v in summary["metrics"].items()]))
    if args.out:
        print(f"per-episode records and summary in {args.out}")
    if args.mcap:
        print(f"episode of seed {args.seed} recorded in {args.mcap} (Foxglove)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    nav = subparsers.add_parser("nav", help="navigation experiments in the crowd simulator")
    sub = nav.add_subparsers(dest="nav_command", metavar="SUBCOMMAND", required=True)
    run = sub.add_parser("run", help="episodes of one planner on one scenario")
    run.add_argument("--scenario", required=True, help="built-in name or TOML file")
    run.add_argument("--planner", required=True, help=f"one of: {', '.join(PLANNERS)}")
    run.add_argument("--episodes", type=int, default=10)
    run.add_argument("--seed", type=int, default=0, help="episode k uses seed + k")
    run.add_argument("--workers", type=int, default=1, help="parallel episodes (joblib)")
    run.add_argument("--out", help="folder for per-episode JSONL and the summary")
    run.add_argument("--mcap", metavar="FILE", help="also record the first seed's episode for Foxglove "
                     "(needs groupnav[foxglove])")
    run.add_argument("--json", action="store_true", help="print the summary as JSON")
    run.set_defaults(func=_cmd_run)
