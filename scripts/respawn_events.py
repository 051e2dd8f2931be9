"""How many contacts and group intrusions involve walkers who had just (re)appeared.

Usage: python scripts/respawn_events.py --planner P [--scenario S]
[--respawn-clearance M] [--seed N] [--episodes N] [--recent S] [--json]

A walker who respawns gets a new ground-truth id, so the first step of its column in
the episode trace is when it appeared. A contact (gap < 0 starts) or a group intrusion
(the robot enters a group's space) counts as "recent" when a walker involved (the one
touched; for an intrusion, the youngest member present) appeared less than ``--recent``
seconds before, after the episode's start. ``--respawn-clearance`` overrides the
scenario's (0.1 m was paper-6groups' before 2026-12-13, when groups could appear beside
the robot: docs/navigation.md).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

import numpy as np

from groupnav.eval.navigation import group_spaces
from groupnav.nav.loop import NavConfig, run_episode
from groupnav.report import print_json
from groupnav.sim.scenario import load_scenario


def events(trace, recent: float) -> list[dict]:
    """Every contact start and intrusion entry, with the age (s) of the walkers involved."""
    present = np.isfinite(trace.ped_xy).all(-1)
    born = np.argmax(present, axis=0) * trace.dt  # s, per walker column
    rows = []
    gap = np.linalg.norm(trace.ped_xy - trace.robot_xy[:, None], axis=-1) - trace.robot_radius - trace.ped_radius[None]
    touching = np.nan_to_num(gap, nan=np.inf) < 0
    starts = touching & ~np.vstack([np.zeros_like(touching[:1]), touching[:-1]])
    for t, j in zip(*np.nonzero(starts)):
        rows.append({"kind": "contact", "t": float(t * trace.dt), "group": int(trace.ped_group[j]),
                     "age": float(t * trace.dt - born[j]), "respawned": bool(born[j] > 0)})
    gids, inside = group_spaces(trace)
    entries = inside & ~np.vstack([np.zeros_like(inside[:1]), inside[:-1]])
    for t, col in zip(*np.nonzero(entries)):
        members = np.flatnonzero((trace.ped_group == gids[col]) & present[t])
        youngest = members[np.argmax(born[members])]
        rows.append({"kind": "intrusion", "t": float(t * trace.dt), "group": int(gids[col]),
                     "age": float(t * trace.dt - born[youngest]), "respawned": bool(born[youngest] > 0)})
    for r in rows:
        r["recent"] = r["respawned"] and r["age"] < recent
    return rows


def summary(rows: list[dict], episodes: int) -> dict:
    out = {"episodes": episodes}
    for kind in ("contact", "intrusion"):
        mine = [r for r in rows if r["kind"] == kind]
        out[kind] = {"per_episode": len(mine) / episodes, "recent": sum(r["recent"] for r in mine),
                     "recent_share": sum(r["recent"] for r in mine) / len(mine) if mine else None}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planner", default="direct")
    parser.add_argument("--scenario", default="paper-6groups")
    parser.add_argument("--respawn-clearance", type=float, default=None, metavar="M")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--recent", type=float, default=4.0, metavar="S")
    parser.add_argument("--json", action="store_true", help="print the summary and every event as JSON")
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    if args.respawn_clearance is not None:
        scenario = replace(scenario, respawn_clearance=args.respawn_clearance)
    rows = []
    for seed in range(args.seed, args.seed + args.episodes):
        result = run_episode(scenario, seed, NavConfig(planner=args.planner, counterfactual=False))
        rows += [{"seed": seed, **r} for r in events(result.trace, args.recent)]
    out = {"scenario": scenario.name, "respawn_clearance": scenario.respawn_clearance, "planner": args.planner,
           "summary": summary(rows, args.episodes), "events": rows}
    if args.json:
        print_json(out)
    else:
        print(json.dumps(out["summary"], indent=2))


if __name__ == "__main__":
    main()
