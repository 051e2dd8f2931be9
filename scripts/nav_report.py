"""Markdown table of `groupnav nav run --out DIR` summaries: mean [95 % CI] per planner.

Usage: python scripts/nav_report.py DIR SCENARIO PLANNER [PLANNER ...]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

KEYS = ["success_rate", "collisions_per_episode", "min_gap", "intimate_time_frac", "group_intrusions_per_episode",
        "group_intrusion_time_frac", "disturbance", "time_to_goal", "path_ratio"]


def cell(m: dict) -> str:
    if m["mean"] is None:
        return "—"
    return f"{m['mean']:.3g} [{m['ci95'][0]:.3g}, {m['ci95'][1]:.3g}]"


def main(folder: str, scenario: str, planners: list[str]) -> None:
    print("| planner (episodes) | " + " | ".join(KEYS) + " |")
    print("|" + "|".join(" --- " for _ in range(len(KEYS) + 1)) + "|")
    for planner in planners:
        s = json.loads((Path(folder) / f"{scenario}_{planner}_summary.json").read_text())
        print(f"| {planner} ({s['episodes']}) | " + " | ".join(cell(s["metrics"][k]) for k in KEYS) + " |")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3:])
