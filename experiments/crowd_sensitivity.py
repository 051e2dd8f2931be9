"""How far the crowd's walk drifts when one walker starts a hair off: the disturbance metric's floor.

Usage: python experiments/crowd_sensitivity.py [--scenario S] [--seed N] [--episodes N]
[--nudge M[,M...]] [--walkers K] [--at S] [--window S] [--duration S]
[--set crowd.KEY=VALUE ...] [--json]

Per seed, the robot-free episode (the robot invisible and parked: the counterfactual
``nav run`` compares against) is run as it is and again with ``--walkers`` walkers, drawn
at random, moved ``--nudge`` metres in a random direction ``--at`` s into the episode,
nothing else changed. The second run is scored against the first exactly as the
``disturbance`` metric scores an episode against its counterfactual (the walkers present
at the start, over ``--duration`` s, about as long as an episode lasts until the robot
arrives), and as ``disturbance_window`` would read a branch from the nudge: the walkers'
mean distance ``--window`` s after it. The crowd model is deterministic, so any deviation is the nudge, amplified by
the walkers' reactions to each other: what a robot that changed people's walk by no more
than that, once, would read.

Not at 0 s: the walkers start in exact formations with velocities exactly toward their
goals, where (by an ad-hoc check of the first step) the Moussaïd interaction's side (the sign of its angle) is undecided for a
walker right behind another; a nudge then picks the side, which no robot does, since the
first step decides it in every run alike.

``--set crowd.KEY=VALUE`` changes a constant of the crowd model (any
``SocialForceParams`` field) in both runs, to see which of its terms amplify: e.g.
``--set crowd.gaze_factor=0`` walks without the groups' gaze force.
"""

from __future__ import annotations

import argparse
from dataclasses import fields, replace

import numpy as np
from _episodes import print_report
from tqdm import tqdm

from groupnav.cli.args import seed_arg
from groupnav.core.forces import SocialForceParams
from groupnav.core.motion import Command
from groupnav.errors import GroupnavError
from groupnav.eval.navigation import EpisodeTrace, disturbance, mean_ci95, window_disturbance
from groupnav.overrides import parse_overrides, settable_fields
from groupnav.sim.scenario import Scenario, load_scenario
from groupnav.sim.world import World


def robot_free_walk(
    scenario: Scenario,
    seed: int,
    steps: int,
    nudge: tuple[int, float] | None = None,
    at: int = 0,
    params: SocialForceParams | None = None,
) -> np.ndarray:
    """Positions (steps, N, 2) of the walkers present at the start of the robot-free episode,
    NaN where absent; with ``nudge`` (walkers, metres), that many walkers of the crowd
    before step ``at`` are moved that far (drawn from ``seed``: the same walkers and
    directions for every size); ``params`` the crowd model's constants (None: its defaults)."""
    world = World(replace(scenario, robot=replace(scenario.robot, visible=False)), params=params, seed=seed)
    ids = world.ground_truth().ids.copy()
    xy = np.full((steps, len(ids), 2), np.nan)
    for t in range(steps):
        if nudge is not None and t == at:
            world.crowd.pos += nudges(len(world.crowd.pos), *nudge, np.random.default_rng(seed))
        gt = world.ground_truth()
        known = np.isin(gt.ids, ids)
        xy[t, np.searchsorted(ids, gt.ids[known])] = gt.positions[known]
        world.step(Command(0.0, 0.0))
    return xy


def nudges(count: int, walkers: int, size: float, rng: np.random.Generator) -> np.ndarray:
    """(count, 2) displacements: ``size`` m in a random direction for ``walkers`` random rows."""
    out = np.zeros((count, 2))
    rows = rng.choice(count, size=min(walkers, count), replace=False)
    angle = rng.uniform(0.0, 2.0 * np.pi, len(rows))
    out[rows] = size * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    return out


def deviation(scenario: Scenario, base: np.ndarray, nudged: np.ndarray, end: int) -> tuple[float, float]:
    """The ``disturbance`` metric of the nudged walk against the unnudged one (m), and the
    walkers' mean distance between the two at step ``end`` (a ``disturbance_window`` branch)."""
    trace = EpisodeTrace(
        scenario.dt,
        np.zeros((len(nudged), 2)),
        0.0,
        np.zeros(2),
        nudged,
        np.zeros(nudged.shape[1]),
        np.full(nudged.shape[1], -1),
    )
    trace.counterfactual_ped_xy = base
    trace.branch_end, trace.branch_ped_xy = np.array([end]), base[end][None]
    return float(disturbance(trace)["position_deviation"]), float(window_disturbance(trace))


def parse_sizes(text: str) -> list[float]:
    try:
        sizes = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise GroupnavError(f"--nudge: expected comma-separated metres, got {text!r}") from None
    if not sizes or min(sizes) <= 0:
        raise GroupnavError(f"--nudge: expected sizes > 0, got {text!r}")
    return sizes


def crowd_params(items: list[str]) -> SocialForceParams:
    """SocialForceParams with ``crowd.KEY=VALUE`` overrides."""
    values = parse_overrides(
        items, settable_fields(SocialForceParams, "crowd."), "crowd.KEY=VALUE", "SocialForceParams"
    )
    return SocialForceParams(**{key.removeprefix("crowd."): value for key, value in values.items()})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper-6groups")
    parser.add_argument("--seed", type=seed_arg, default=0)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--nudge", default="0.001,0.01,0.1", help="comma-separated nudge sizes (m)")
    parser.add_argument("--walkers", type=int, default=1, help="walkers nudged per episode")
    parser.add_argument("--at", type=float, default=2.0, help="seconds into the episode of the nudge")
    parser.add_argument("--window", type=float, default=2.0, help="seconds after the nudge of the second figure")
    parser.add_argument("--duration", type=float, default=24.0, help="seconds compared (about an episode's length)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="crowd.KEY=VALUE",
        help="a crowd model constant (SocialForceParams field) for both runs; repeatable",
    )
    parser.add_argument("--json", action="store_true", help="print the summary and every episode as JSON")
    args = parser.parse_args()
    try:
        sizes = parse_sizes(args.nudge)
        params = crowd_params(args.set)
        if args.walkers < 1 or args.episodes < 1 or not 0 <= args.at < args.at + args.window <= args.duration:
            raise GroupnavError(
                "--walkers and --episodes must be >= 1, --at >= 0, --window > 0 and --at + --window at most --duration"
            )
        scenario = load_scenario(args.scenario)
    except GroupnavError as err:
        parser.exit(2, f"error: {err}\n")
    steps = int(round(min(args.duration, scenario.duration) / scenario.dt))
    at = int(round(args.at / scenario.dt))
    end = min(at + int(round(args.window / scenario.dt)), steps - 1)
    rows = []
    for seed in tqdm(range(args.seed, args.seed + args.episodes), desc="episodes"):
        base = robot_free_walk(scenario, seed, steps, params=params)
        row = {"seed": seed}
        for size in sizes:
            walk = robot_free_walk(scenario, seed, steps, (args.walkers, size), at, params)
            row[str(size)], row[f"{size} window"] = deviation(scenario, base, walk, end)
        rows.append(row)
    summary = {
        "scenario": args.scenario,
        "seeds": [args.seed, args.seed + args.episodes - 1],
        "walkers": args.walkers,
        "at_s": at * scenario.dt,
        "window_s": (end - at) * scenario.dt,
        "crowd": {
            f.name: getattr(params, f.name) for f in fields(params) if getattr(params, f.name) != f.default
        },  # the constants --set changed
        "duration_s": steps * scenario.dt,
        "deviation": {},
        "window": {},
    }
    for size in sizes:
        for key, column in (("deviation", str(size)), ("window", f"{size} window")):
            values = np.array([r[column] for r in rows])
            summary[key][str(size)] = {
                **mean_ci95(list(values)),
                "median": float(np.median(values)),
                "max": float(values.max()),
            }
    print_report({"summary": summary, "episodes": rows}, args.json)


if __name__ == "__main__":
    main()
