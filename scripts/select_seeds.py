"""Choose each split's shipped model among training seeds on validation; show every candidate's test figures.

Usage: python scripts/select_seeds.py CKPT [CKPT ...] [--install] [--json]

Each CKPT is a ``best.pt`` of ``groupnav predict train`` (a shipped weights file is one). Per model
and split the choice is the lowest best-of-20 scene-min ADE on the split's validation files, as
recorded in the checkpoint. The test figures (``groupnav predict eval``'s: K = 20, seed 0, the
oracle goal for goal-conditioned models, as in their validation) are printed for every candidate
so that the spread over seeds is visible; they play no part in the choice. ``--install`` copies
each chosen file over the package's shipped weights (atomically).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
from pathlib import Path

from groupnav.data.windows import WindowConfig
from groupnav.errors import GroupnavError
from groupnav.predict.checkpoint import load_checkpoint
from groupnav.predict.registry import model_spec
from groupnav.predict.tables import evaluate_split
from groupnav.predict.weights import shipped_weights


def candidate(path: Path) -> dict:
    try:
        state = load_checkpoint(path)
        protocol, config = state["data_protocol"], state["train_config"]
        val = state["metrics"]["val"]["scene_min"]
    except GroupnavError as exc:
        sys.exit(str(exc))
    except (KeyError, TypeError) as exc:
        sys.exit(f"{path}: a checkpoint without validation metrics ({type(exc).__name__}: {exc})")
    return {
        "path": str(path),
        "model": state["model_type"],
        "split": protocol["split"],
        "obs_len": protocol["obs_len"],
        "pred_len": protocol["pred_len"],
        "seed": config.get("seed"),
        "iteration": state["iteration"],
        "val": {"ade": val["ade"], "fde": val["fde"]},
    }


def _mean(figures: list[dict]) -> dict:
    return {k: sum(f[k] for f in figures) / len(figures) for k in ("ade", "fde")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", type=Path)
    parser.add_argument("--install", action="store_true", help="copy each chosen checkpoint over the shipped one")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    groups: dict[tuple, list[dict]] = {}
    for path in args.checkpoints:
        c = candidate(path)
        groups.setdefault((c["model"], c["split"], c["obs_len"], c["pred_len"]), []).append(c)
    chosen = []
    for (model, split, obs_len, pred_len), cands in groups.items():
        for c in cands:
            goal = "oracle" if model_spec(model).uses_goals else "none"
            test = evaluate_split(
                model, split, WindowConfig(obs_len=obs_len, pred_len=pred_len), 20, 0, goal, checkpoint=c["path"]
            )
            c["test"] = {k: test[k] for k in ("scene_min", "per_ped", "k1")}
        best = min(cands, key=lambda c: c["val"]["ade"])
        best["chosen"] = True
        chosen.append(best)
        if args.install:
            target = shipped_weights(model, split, obs_len, pred_len)
            if Path(best["path"]).resolve() != target.resolve():
                tmp = target.with_suffix(".tmp")
                shutil.copyfile(best["path"], tmp)
                os.replace(tmp, target)
    rows = [c for cands in groups.values() for c in cands]
    # the chosen models' mean test figure, and the mean over every candidate: what a seed gives on average
    means = {
        "chosen": _mean([c["test"]["scene_min"] for c in chosen]),
        "every_seed": _mean([_mean([c["test"]["scene_min"] for c in cands]) for cands in groups.values()]),
    }
    if args.json:
        print(json.dumps({"candidates": rows, "mean_test_scene_min": means}, indent=2))
        return
    print(
        "| model | split | seed | checkpoint | best at iteration | val scene-min ADE / FDE "
        "| test scene-min ADE / FDE | test per-ped min | test K = 1 | chosen |"
    )
    print("|" + " --- |" * 10)
    for c in rows:
        t = c["test"]
        print(
            f"| {c['model']} | {c['split']} | {c['seed']} | `{c['path']}` | {c['iteration']} "
            f"| {c['val']['ade']:.4f} / {c['val']['fde']:.4f} | "
            + " | ".join(f"{t[k]['ade']:.3f} / {t[k]['fde']:.3f}" for k in ("scene_min", "per_ped", "k1"))
            + f" | {'yes' if c.get('chosen') else ''} |"
        )
    print(
        f"\nmean test scene-min ADE / FDE over {len(chosen)} (model, split): chosen "
        f"{means['chosen']['ade']:.3f} / {means['chosen']['fde']:.3f}; every seed (each split's candidates "
        f"averaged first) {means['every_seed']['ade']:.3f} / {means['every_seed']['fde']:.3f}"
    )


if __name__ == "__main__":
    main()
