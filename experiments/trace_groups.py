"""The social planner's groups against the true ones, at each of its plans over a window of episodes.

Usage: python experiments/trace_groups.py --planner P --seed N [--episodes K] [--start S --end S]
[--scenario S] [--set K=V] [--radius M] [--json]

At each social plan from --start to --end (s), for the tracks within --radius of the robot:
the pairs the planner put in one group (``Waypoint.group_pairs``, track ids) and each
track's true group (that of the nearest walker in the simulator, if within MATCH m; −1
alone, null unmatched). ``missed`` are pairs of one true group the planner did not pair,
``false`` pairs it made across true groups; the summary counts both, the true pairs
(``together``) and the planned pairs between matched tracks over the window of each of
the --episodes (seeds N, N + 1, …), and the pair recall and precision they give. With
--json every plan is listed too, for one episode only.
"""

from __future__ import annotations

import numpy as np
from _episodes import add_window, check_window, episode_parser, episodes, print_report

from groupnav.nav.loop import StepRecord
from groupnav.sim.scenario import load_scenario

MATCH = 0.5  # m


def plan_row(r: StepRecord, radius: float) -> dict:
    near = [t for t in r.tracks if np.hypot(*(t.position - r.true_pose[:2])) <= radius]
    pairs = [] if r.plan.group_pairs is None else np.asarray(r.plan.group_pairs).tolist()
    return {
        "t": round(r.t, 2),
        "robot": r.true_pose[:2].round(2).tolist(),
        "source": r.plan.source,
        "tracks": [
            {
                "id": t.id,
                "position": t.position.round(2).tolist(),
                "velocity": t.velocity.round(2).tolist(),
                "history_valid": t.history_valid,
            }
            for t in near
        ],
        "pairs": [p for p in pairs if {p[0], p[1]} <= {t.id for t in near}],
    }


def add_truth(row: dict, walkers: np.ndarray, groups: np.ndarray) -> None:
    """Each track's true group from the walkers' positions (W, 2; NaN absent) at the row's step."""
    if not row["tracks"]:
        row.update(missed=[], false=[], together=0, planned=0)
        return
    pos = np.array([t["position"] for t in row["tracks"]])
    gap = np.hypot(*(pos[:, None] - walkers[None]).transpose(2, 0, 1))
    nearest = np.nanargmin(np.where(np.isnan(gap), np.inf, gap), axis=1)
    matched = gap[np.arange(len(pos)), nearest] <= MATCH
    truth = np.where(matched, groups[nearest], -2)  # −2: no walker within MATCH
    for t, g in zip(row["tracks"], truth):
        t["true_group"] = None if g == -2 else int(g)
    ids = np.array([t["id"] for t in row["tracks"]])
    i, j = np.triu_indices(len(ids), 1)
    paired = {tuple(sorted(p)) for p in row["pairs"]}
    together = (truth[i] == truth[j]) & (truth[i] >= 0)
    known = (truth[i] != -2) & (truth[j] != -2)
    planned = np.array([(min(a, b), max(a, b)) in paired for a, b in zip(ids[i], ids[j])], bool)
    row["missed"] = np.stack([ids[i], ids[j]], 1)[together & ~planned].tolist()
    row["false"] = np.stack([ids[i], ids[j]], 1)[known & ~together & planned].tolist()
    row["together"], row["planned"] = int(together.sum()), int((known & planned).sum())


def main() -> None:
    parser = episode_parser(__doc__.splitlines()[0], "print the summary and every plan as JSON")
    add_window(parser)
    parser.add_argument("--radius", type=float, default=6.0, metavar="M", help="tracks this near the robot (m)")
    parser.set_defaults(planner="group-navigan")
    args = parser.parse_args()
    check_window(parser, args, one_episode=args.json)  # --json lists every plan: of one episode only
    if args.radius <= 0:
        parser.error(f"--radius must be positive (m), got {args.radius}")
    scenario = load_scenario(args.scenario)
    rows: list[dict] = []
    seen = []  # the social plan last recorded: one row per plan, not per step
    intrusions = 0

    def on_step(r: StepRecord) -> None:
        if args.start <= r.t <= args.end and r.plan is not None and (not seen or seen[-1] is not r.plan):
            seen[:] = [r.plan]
            rows.append(plan_row(r, args.radius))

    scored = 0  # rows of the episodes before this one, already scored
    for _, result in episodes(scenario, args.planner, args.seed, args.episodes, args.set, on_step):
        trace = result.trace
        for row in rows[scored:]:
            add_truth(row, trace.ped_xy[min(int(round(row["t"] / trace.dt)), len(trace.ped_xy) - 1)], trace.ped_group)
        scored = len(rows)
        intrusions += int(result.metrics["group_intrusions"])
    if not rows:
        parser.error(
            "no social plan in the window: --planner needs a social planner (group-navigan, ...) "
            "and the window must fall within the episode"
        )
    missed, false = sum(len(r["missed"]) for r in rows), sum(len(r["false"]) for r in rows)
    together, planned = sum(r["together"] for r in rows), sum(r["planned"] for r in rows)
    out = {
        "scenario": scenario.name,
        "planner": args.planner,
        "seed": args.seed,
        "episodes": args.episodes,
        "summary": {
            "plans": len(rows),
            "missed_pairs": missed,
            "false_pairs": false,
            "true_pairs": together,
            "planned_pairs": planned,
            "pair_recall": 1 - missed / together if together else None,
            "pair_precision": 1 - false / planned if planned else None,
            "group_intrusions": intrusions,
        },
        "plans": rows,
    }
    print_report(out, args.json)


if __name__ == "__main__":
    main()
