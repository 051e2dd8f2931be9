"""Step by step, what the robot's local planner chose and what the robot did, over a window of one episode.

Usage: python experiments/trace_plans.py --planner P --seed N --start S --end S [--scenario S]
[--set K=V] [--json]

Each step from --start to --end (s): the robot's place, heading and command (v, yaw rate),
the direction of the local planner's chosen way (from the robot to the last point of the
chosen path, in degrees, map frame) and how far off the robot's heading it points, the
social planner's waypoint source, and the nearest tracked walker. The summary counts the
time the robot stood turning on the spot (v under STAND m/s, |yaw rate| over TURN rad/s)
and how often the chosen way swung from one side of the heading to the other (beyond ±SIDE
degrees): a robot that turns toward one way, then the other, while someone walks at it.
"""

from __future__ import annotations

import math

import numpy as np
from _episodes import add_window, check_window, episode_parser, episodes, print_report

from groupnav.nav.loop import StepRecord
from groupnav.sim.scenario import load_scenario

STAND = 0.05  # m/s
TURN = 0.5  # rad/s
SIDE = 20.0  # deg


def step_row(r: StepRecord) -> dict:
    x, y, yaw = (float(a) for a in r.true_pose)
    row = {
        "t": round(r.t, 2),
        "robot": [round(x, 2), round(y, 2)],
        "heading": round(math.degrees(yaw), 1),
        "v": round(r.command.v, 2),
        "omega": round(r.command.omega, 2),
        "way": None,
        "off": None,
        "source": r.plan.source if r.plan is not None else None,
        "nearest": None,
    }
    if r.local_path is not None and len(r.local_path):
        dx, dy = r.local_path[-1] - r.true_pose[:2]
        way = math.atan2(dy, dx)
        row["way"] = round(math.degrees(way), 1)
        row["off"] = round(math.degrees(math.remainder(way - yaw, math.tau)), 1)
    if r.tracks:
        gaps = np.hypot(*(np.array([t.position for t in r.tracks]) - r.true_pose[:2]).T)
        k = int(np.argmin(gaps))
        row["nearest"] = {
            "distance": round(float(gaps[k]), 2),
            "position": r.tracks[k].position.round(2).tolist(),
            "velocity": r.tracks[k].velocity.round(2).tolist(),
        }
    return row


def summary(rows: list[dict], dt: float) -> dict:
    spin = sum(r["v"] < STAND and abs(r["omega"]) > TURN for r in rows)
    sides = [math.copysign(1, r["off"]) for r in rows if r["off"] is not None and abs(r["off"]) > SIDE]
    return {
        "steps": len(rows),
        "turning_on_the_spot_s": round(spin * dt, 2),
        "side_changes": int(sum(a != b for a, b in zip(sides, sides[1:]))),
    }


def main() -> None:
    parser = episode_parser(__doc__.splitlines()[0], "print the summary and every step as JSON")
    add_window(parser)
    args = parser.parse_args()
    check_window(parser, args)
    scenario = load_scenario(args.scenario)
    rows: list[dict] = []
    [(_, result)] = episodes(
        scenario,
        args.planner,
        args.seed,
        1,
        args.set,
        lambda r: rows.append(step_row(r)) if args.start <= r.t <= args.end else None,
    )
    out = {
        "scenario": scenario.name,
        "planner": args.planner,
        "seed": args.seed,
        "summary": {
            **summary(rows, result.trace.dt),
            "success": bool(result.metrics["success"]),
            "collisions": int(result.metrics["collisions"]),
            "group_intrusions": int(result.metrics["group_intrusions"]),
        },
        "steps": rows,
    }
    print_report(out, args.json)


if __name__ == "__main__":
    main()
