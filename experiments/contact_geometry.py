"""Where and how the robot touches people: the geometry of every contact start.

Usage: python experiments/contact_geometry.py --planner P [--scenario S] [--seed N]
[--episodes N] [--set K=V] [--json]

For each contact start (gap < 0, as the collision metric counts them) it records the
robot's speed, the person's bearing from the robot's heading (0° ahead, +90° on its
left), the person's speed and the closing speed along the line between them, and
whether the person walks in a group. A waypoint can only move the robot's path; a
contact at the robot's side by someone drifting into it at walking pace is the
local planner's to avoid.
"""

from __future__ import annotations

import numpy as np
from _episodes import episode_parser, episodes, print_report

from groupnav.eval.navigation import contact_starts, robot_gaps
from groupnav.sim.scenario import load_scenario

MOVING = 0.05  # m/s: below it the robot's heading (and the bearing) is undefined


def contacts(trace) -> list[dict]:
    starts = contact_starts(robot_gaps(trace))
    robot_vel = np.gradient(trace.robot_xy, trace.dt, axis=0)
    ped_vel = np.gradient(trace.ped_xy, trace.dt, axis=0)
    rows = []
    for t, j in zip(*np.nonzero(starts)):
        offset = trace.ped_xy[t, j] - trace.robot_xy[t]
        speed = float(np.hypot(*robot_vel[t]))
        bearing = None
        if speed >= MOVING:
            angle = np.arctan2(offset[1], offset[0]) - np.arctan2(robot_vel[t, 1], robot_vel[t, 0])
            bearing = float(np.degrees((angle + np.pi) % (2 * np.pi) - np.pi))
        rows.append(
            {
                "t": float(t * trace.dt),
                "robot_speed": speed,
                "bearing_deg": bearing,
                "ped_speed": float(np.hypot(*ped_vel[t, j])),
                "closing_speed": float(-np.dot(ped_vel[t, j] - robot_vel[t], offset) / np.linalg.norm(offset)),
                "in_group": bool(trace.ped_group[j] >= 0),
            }
        )
    return rows


def summary(rows: list[dict], episodes: int) -> dict:
    bearings = np.array([abs(r["bearing_deg"]) for r in rows if r["bearing_deg"] is not None])
    return {
        "episodes": episodes,
        "contacts": len(rows),
        "contacts_per_episode": len(rows) / episodes,
        "robot_standing": sum(r["bearing_deg"] is None for r in rows),
        "abs_bearing_deg": {
            "ahead_below_30": int((bearings < 30).sum()),
            "side_30_to_120": int(((bearings >= 30) & (bearings < 120)).sum()),
            "behind_120_and_more": int((bearings >= 120).sum()),
        },
        "median_robot_speed": float(np.median([r["robot_speed"] for r in rows])) if rows else None,
        "median_closing_speed": float(np.median([r["closing_speed"] for r in rows])) if rows else None,
        "with_group_members": sum(r["in_group"] for r in rows),
    }


def main() -> None:
    args = episode_parser(__doc__.splitlines()[0], "print the summary and every contact as JSON").parse_args()
    rows = []
    for seed, result in episodes(load_scenario(args.scenario), args.planner, args.seed, args.episodes, args.set):
        rows += [{"seed": seed, **r} for r in contacts(result.trace)]
    out = {
        "scenario": args.scenario,
        "planner": args.planner,
        "summary": summary(rows, args.episodes),
        "contacts": rows,
    }
    print_report(out, args.json)


if __name__ == "__main__":
    main()
