"""Markdown table of training runs: iterations, wall time, rate, best validation figure.

Usage: python scripts/training_report.py runs/sgan_eth runs/sgan_hotel ...
Reads each run folder's log.jsonl and last.pt (what `groupnav predict train` writes).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import torch


def row(run: Path) -> list[str]:
    log = [json.loads(line) for line in (run / "log.jsonl").read_text().splitlines() if line.strip()]
    last = torch.load(run / "last.pt", map_location="cpu", weights_only=True)
    best = torch.load(run / "best.pt", map_location="cpu", weights_only=True)
    cfg = last["train_config"]
    per_epoch = last["iteration"] / log[-1]["epoch"]
    elapsed = log[-1]["elapsed_s"]
    val = best["metrics"]["val"]["scene_min"]
    return [
        cfg["model"],
        cfg["split"],
        f"{last['iteration']} / {round(cfg['epochs'] * per_epoch)}",
        f"{elapsed / 60:.1f}",
        f"{last['iteration'] / elapsed:.2f}",
        str(best["iteration"]),
        f"{val['ade']:.3f} / {val['fde']:.3f}",
    ]


def main(paths: list[str]) -> None:
    header = [
        "model",
        "split",
        "iterations done / planned",
        "wall min",
        "it/s",
        "best at iteration",
        "best val scene-min ADE / FDE",
    ]
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join(" --- " for _ in header) + "|")
    for p in paths:
        print("| " + " | ".join(row(Path(p))) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
