"""The paper's Table I layout: models × ETH/HOTEL/UNIV/ZARA1/ZARA2/AVG, ADE/FDE in metres.

Our rows are measured by ``evaluate_split``; reference rows are the published
figures of design.md §3, always labelled as such.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from tqdm import tqdm

from groupnav.data.splits import SPLITS, load_split
from groupnav.data.windows import WindowConfig
from groupnav.errors import GroupnavError, MissingWeights
from groupnav.eval.prediction import average_over_splits
from groupnav.groups.model import DEFAULT_MODEL_PATH, default_model, split_model, split_model_path
from groupnav.predict.base import Predictor
from groupnav.predict.baselines import NoisyHeadingCVPredictor, tune_heading_noise
from groupnav.predict.evaluate import FUTURE_GOALS, evaluate_predictor
from groupnav.predict.registry import build_predictor, model_spec
from groupnav.predict.weights import shipped_weights

SPLIT_TITLES = {"eth": "ETH", "hotel": "HOTEL", "univ": "UNIV", "zara1": "ZARA1", "zara2": "ZARA2"}
REDUCTION_TITLES = {"k1": "K=1", "scene_min": "best of {k}, scene-min", "per_ped": "best of {k}, per-ped min"}

# Published figures, 8 → 8, K = 20 scene-min unless the label says otherwise (design.md §3).
REFERENCE_ROWS_8: list[tuple[str, dict[str, tuple[float, float]]]] = [
    (
        "Linear (SGAN paper)",
        {
            "eth": (0.84, 1.60),
            "hotel": (0.35, 0.60),
            "univ": (0.56, 1.01),
            "zara1": (0.41, 0.74),
            "zara2": (0.53, 0.95),
            "avg": (0.54, 0.98),
        },
    ),
    (
        "Constant velocity, deterministic",
        {
            "eth": (0.67, 1.36),
            "hotel": (0.26, 0.48),
            "univ": (0.31, 0.67),
            "zara1": (0.25, 0.54),
            "zara2": (0.21, 0.45),
            "avg": (0.34, 0.70),
        },
    ),
    (
        "SGAN 20V-20, paper",
        {
            "eth": (0.61, 1.22),
            "hotel": (0.48, 0.95),
            "univ": (0.36, 0.75),
            "zara1": (0.21, 0.42),
            "zara2": (0.27, 0.54),
            "avg": (0.39, 0.78),
        },
    ),
    (
        "SGAN 20V-20, released models",
        {
            "eth": (0.58, 1.14),
            "hotel": (0.36, 0.71),
            "univ": (0.34, 0.70),
            "zara1": (0.21, 0.41),
            "zara2": (0.21, 0.43),
            "avg": (0.34, 0.68),
        },
    ),
    (
        "SGAN 20V-20, released models, per-ped min",
        {
            "eth": (0.49, 0.95),
            "hotel": (0.27, 0.53),
            "univ": (0.17, 0.31),
            "zara1": (0.13, 0.23),
            "zara2": (0.13, 0.24),
            "avg": (0.24, 0.45),
        },
    ),
    (
        "Navi-GAN (Group-Navi paper)",
        {
            "eth": (0.95, 1.64),
            "hotel": (0.43, 0.74),
            "univ": (0.85, 1.36),
            "zara1": (0.40, 0.66),
            "zara2": (0.47, 0.72),
            "avg": (0.62, 1.02),
        },
    ),
    (
        "Group-Navi GAN (paper; oracle goal)",
        {
            "eth": (1.33, 1.98),
            "hotel": (0.39, 0.93),
            "univ": (0.29, 0.68),
            "zara1": (0.21, 0.40),
            "zara2": (0.30, 0.85),
            "avg": (0.50, 0.96),
        },
    ),
]

# The paper's "group percentage" column
PAPER_GROUP_PERCENT = {"eth": 18, "hotel": 19, "univ": 73, "zara1": 70, "zara2": 69, "avg": 50}


def group_percentages(data_dir: str | os.PathLike | None = None) -> dict[str, float]:
    """Share (%) of the pedestrians labelled as walking in a group in each split's test
    sequence (``groupnav groups stats``), and their mean."""
    from groupnav.data.paths import data_subdir
    from groupnav.groups.data import SPLIT_SEQUENCE, load_sequences

    sequences = load_sequences(data_subdir("groups", data_dir))
    pct = {split: 100.0 * sequences[seq].labelled_fraction() for split, seq in SPLIT_SEQUENCE.items()}
    pct["avg"] = float(np.mean(list(pct.values())))
    return pct


def no_windows_error(where: str, config: WindowConfig) -> GroupnavError:
    """The error for test data (``where``: the splits or files) without a window of ``config``'s length."""
    return GroupnavError(
        f"{where}: no test window of {config.seq_len} consecutive frames with >= "
        f"{config.min_peds} full-length pedestrians (--obs-len plus --pred-len too long?)"
    )


def evaluate_split(
    model: str,
    split: str | None,
    config: WindowConfig,
    num_samples: int,
    seed: int,
    goal_mode: str,
    data_dir: str | os.PathLike | None = None,
    windows=None,
    checkpoint: str | None = None,
    tune_on_val: bool = False,
) -> dict:
    """One model on one split's test part (or on ``windows``): the ``predict eval`` JSON.

    ``tune_on_val`` (CV-S only): its heading noise is first chosen on the split's
    validation windows (``tune_heading_noise``), never on the test part.
    """
    if windows is None:
        assert split is not None, "give the split or its windows"
        windows = load_split(split, "test", config, data_dir)
        if windows.num_windows == 0:
            raise no_windows_error(f"split(s) {split}", config)
    checkpoint = protocol_checkpoint(model, split, config, checkpoint)
    tuning: dict | None = None
    predictor: Predictor
    if tune_on_val:
        if model != "cv-s" or split is None:
            raise GroupnavError(
                "--tune-on-val tunes CV-S's heading noise on a split's validation files: "
                "use it with --model cv-s --split S"
            )
        degrees, scores = tune_heading_noise(load_split(split, "val", config, data_dir), num_samples, seed)
        predictor = NoisyHeadingCVPredictor(degrees)
        tuning = {"heading_std_deg": degrees, "val_per_ped_ade": {str(d): v for d, v in scores.items()}}
    else:
        predictor = build_predictor(model, split, checkpoint)
    group_model, group_model_name = None, None
    if getattr(predictor, "uses_groups", False):
        group_model = split_model(split) if split is not None else default_model()
        group_model_name = (split_model_path(split) if split is not None else DEFAULT_MODEL_PATH).name
    sums = evaluate_predictor(
        predictor, windows, num_samples, goal_mode, np.random.default_rng(seed), group_model=group_model, kde=True
    )
    out: dict[str, object] = {
        "model": model,
        "split": split,
        "obs_len": config.obs_len,
        "pred_len": config.pred_len,
        "samples": num_samples if predictor.stochastic else 1,
        "goal": goal_mode,
        "sequences": sums.sequences,
        "peds": sums.peds,
        **sums.means(),
        "kde_nll": sums.kde_nll(),
    }
    if goal_mode in FUTURE_GOALS:
        out["reads_future"] = FUTURE_GOALS[goal_mode]
    if group_model_name:
        out["group_model"] = group_model_name
    if tuning:
        out["tuned_on_val"] = tuning
    return out


def protocol_checkpoint(model: str, split: str | None, config: WindowConfig, checkpoint: str | None) -> str | None:
    """The checkpoint a neural model loads for ``config``'s obs → pred protocol: ``checkpoint``
    or the split's shipped one; one of another protocol or missing is refused by name."""
    if not model_spec(model).neural or (checkpoint is None and split is None):
        return checkpoint
    from groupnav.predict.checkpoint import load_checkpoint

    if checkpoint is not None:
        path = Path(checkpoint)
    else:
        assert split is not None  # returned above otherwise
        path = shipped_weights(model, split, config.obs_len, config.pred_len)
    if checkpoint is None and not path.is_file():
        raise MissingWeights(
            f"no shipped {model} weights for split {split!r} at {config.obs_len} → {config.pred_len} steps "
            f"({path.name}); train them with `groupnav predict train --model {model} --split {split} "
            f"--set obs_len={config.obs_len} --set pred_len={config.pred_len}` and pass --checkpoint"
        )
    load_checkpoint(path, model_type=model, protocol={"obs_len": config.obs_len, "pred_len": config.pred_len})
    return str(path)


def build_table(
    models: list[str],
    config: WindowConfig,
    num_samples: int = 20,
    seed: int = 0,
    goal_modes: dict[str, list[str]] | None = None,
    data_dir: str | os.PathLike | None = None,
    progress: bool = True,
) -> dict:
    """Every model on every split; deterministic models give one row, stochastic ones
    a K = 1, a scene-min and a per-ped row; goal-conditioned ones a block per goal mode."""
    goal_modes = goal_modes or {}
    windows = {s: load_split(s, "test", config, data_dir) for s in SPLITS}
    empty = [s for s, w in windows.items() if w.num_windows == 0]
    if empty:
        raise no_windows_error(f"split(s) {', '.join(empty)}", config)
    jobs = [(m, g, s) for m in models for g in goal_modes.get(m, ["none"]) for s in SPLITS]
    results: dict[tuple[str, str], dict[str, dict | None]] = {}
    missing: list[str] = []
    for model, goal, split in tqdm(jobs, desc="table", disable=not progress, leave=False):
        try:
            entry = evaluate_split(model, split, config, num_samples, seed, goal, windows=windows[split])
        except MissingWeights as exc:  # a model not trained for every split: its cell stays empty
            entry = None
            missing.append(str(exc))
        results.setdefault((model, goal), {})[split] = entry
    rows = []
    for (model, goal), per_split in results.items():
        done = {s: e for s, e in per_split.items() if e is not None}
        if not done:
            continue
        stochastic = next(iter(done.values()))["samples"] > 1
        avg = average_over_splits(done) if len(done) == len(SPLITS) else None
        for reduction in ("k1", "scene_min", "per_ped") if stochastic else ("k1",):
            rows.append(
                {
                    "source": "ours",
                    "model": model,
                    "goal": goal,
                    **({"reads_future": FUTURE_GOALS[goal]} if goal in FUTURE_GOALS else {}),
                    "metric": reduction,
                    "samples": num_samples if stochastic else 1,
                    "splits": {s: (done[s][reduction] if s in done else None) for s in SPLITS},
                    "avg": None if avg is None else avg[reduction],
                }
            )
    reference = []
    if config.obs_len == 8 and config.pred_len == 8:
        for label, figures in REFERENCE_ROWS_8:
            reference.append(
                {
                    "source": "reference",
                    "model": label,
                    "splits": {
                        s: ({"ade": figures[s][0], "fde": figures[s][1]} if s in figures else None) for s in SPLITS
                    },
                    "avg": {"ade": figures["avg"][0], "fde": figures["avg"][1]},
                }
            )
    try:
        groups = group_percentages(data_dir)
    except GroupnavError as exc:  # the group annotations are a separate download
        groups = None
        missing.append(f"group percentages: {exc}")
    return {
        "obs_len": config.obs_len,
        "pred_len": config.pred_len,
        "samples": num_samples,
        "seed": seed,
        "rows": rows,
        "reference": reference,
        "group_percent": groups,
        "paper_group_percent": PAPER_GROUP_PERCENT,
        "missing": list(dict.fromkeys(missing)),
    }


def _cell(figure: dict | None) -> str:
    return "—" if figure is None else f"{figure['ade']:.2f} / {figure['fde']:.2f}"


def table_markdown(table: dict) -> str:
    header = ["source", "model", "metric", *SPLIT_TITLES.values(), "AVG"]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    for row in table["rows"]:
        metric = REDUCTION_TITLES[row["metric"]].format(k=row["samples"])
        if row["goal"] != "none":
            metric += f", goal {row['goal']}" + (" (reads the future)" if row["goal"] in FUTURE_GOALS else "")
        cells = [_cell(row["splits"][s]) for s in SPLITS] + [_cell(row["avg"])]
        lines.append("| " + " | ".join(["**ours**", row["model"], metric, *cells]) + " |")
    for row in table["reference"]:
        cells = [_cell(row["splits"][s]) for s in SPLITS] + [_cell(row["avg"])]
        lines.append("| " + " | ".join(["reference", row["model"], "published", *cells]) + " |")
    for source, label, pct in (
        ("**ours**", "group % (labelled, `groups stats`)", table.get("group_percent")),
        ("reference", "group % (Group-Navi paper)", table.get("paper_group_percent")),
    ):
        if pct:
            cells = [f"{pct[s]:.0f} %" for s in (*SPLITS, "avg")]
            lines.append("| " + " | ".join([source, label, "pedestrians in groups", *cells]) + " |")
    title = (
        f"ADE / FDE in metres, {table['obs_len']} → {table['pred_len']} steps of 0.4 s, "
        f"seed {table['seed']}. **ours** = measured by `groupnav predict table`; "
        "reference = published figures (design.md §3), not measured here."
    )
    notes = "".join(f"\n- not shown: {m}" for m in table.get("missing", []))
    return title + "\n\n" + "\n".join(lines) + "\n" + (f"\nEmpty cells:{notes}\n" if notes else "")
