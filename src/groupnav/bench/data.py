"""Data benchmark: reading + windowing all five splits at 8+8, and CV evaluation on them.

Targets (issue 2): loading and windowing under 10 s, CV on all five test sets
under 5 s. The ratio column relates each stage to plain file parsing measured in
the same process, so it travels between machines better than seconds do.
"""

from __future__ import annotations

import time

import numpy as np

from groupnav.data import trajectories
from groupnav.data.splits import PARTS, SPLITS, load_split, split_files
from groupnav.data.windows import WindowConfig
from groupnav.predict.baselines import ConstantVelocityPredictor
from groupnav.predict.evaluate import evaluate_predictor


def run() -> dict:
    config = WindowConfig(obs_len=8, pred_len=8)
    trajectories._read_cached.cache_clear()
    paths = sorted({p for s in SPLITS for part in PARTS for p in split_files(s, part)})
    t0 = time.perf_counter()
    for p in paths:
        trajectories.read_trajectory_file(p)
    parse_s = time.perf_counter() - t0

    trajectories._read_cached.cache_clear()
    t0 = time.perf_counter()
    windows = {(s, part): load_split(s, part, config) for s in SPLITS for part in PARTS}
    load_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    cv = ConstantVelocityPredictor()
    for s in SPLITS:
        evaluate_predictor(cv, windows[(s, "test")], num_samples=1, rng=np.random.default_rng(0))
    eval_s = time.perf_counter() - t0
    return {
        "files": len(paths),
        "windows": sum(w.num_windows for w in windows.values()),
        "parse_all_files_s": parse_s,
        "load_and_window_5_splits_s": load_s,
        "load_and_window_target_s": 10.0,
        "load_vs_parse_ratio": load_s / parse_s,
        "cv_eval_5_splits_s": eval_s,
        "cv_eval_target_s": 5.0,
    }
