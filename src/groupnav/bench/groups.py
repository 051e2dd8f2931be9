"""Group-classifier speed: pair probabilities for 50 tracks (1225 pairs) of 8 samples, one thread;
and the same-group matrix of one robot scene of 31 agents, batched API against the one-scene
fast path (``groupnav.groups.fast``)."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from groupnav.groups.api import detect_groups, predict_proba, same_group_matrix
from groupnav.groups.fast import scene_same_group
from groupnav.groups.model import default_model

N_TRACKS = 50
WINDOW = 8
REPEATS = 200


def synthetic_scene(rng: np.random.Generator, n: int = N_TRACKS, window: int = WINDOW) -> np.ndarray:
    """(n, window, 2) walkers at 1.0–1.5 m/s in a 20 m × 20 m square, about half in pairs/triples,
    so that a realistic share of pairs falls inside the classifier's distance gate."""
    leaders = rng.uniform(-10, 10, size=(n, 2))
    heading = rng.uniform(-np.pi, np.pi, size=n)
    follow = rng.random(n) < 0.5
    leader_of = np.where(follow, np.maximum(np.arange(n) - 1, 0), np.arange(n))
    start = leaders[leader_of] + follow[:, None] * rng.normal(0, 0.6, size=(n, 2))
    heading = heading[leader_of] + rng.normal(0, 0.1, size=n)
    speed = rng.uniform(1.0, 1.5, size=n)
    velocity = speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    t = np.arange(window) * 0.4
    return start[:, None, :] + t[None, :, None] * velocity[:, None, :] + rng.normal(0, 0.03, size=(n, window, 2))


def _median_seconds(fn, repeats: int = REPEATS) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def run() -> dict:
    rng = np.random.default_rng(0)
    positions = synthetic_scene(rng)
    model = default_model()
    ungated = dataclasses.replace(model, gate_distance=np.inf)
    n_pairs = N_TRACKS * (N_TRACKS - 1) // 2
    rows, cols = np.triu_indices(N_TRACKS, 1)
    distance = np.linalg.norm(positions[rows, -1] - positions[cols, -1], axis=1)
    with threadpool_limits(1):
        figures: dict[str, Any] = {
            "pairs": n_pairs,
            "pairs_inside_gate": int(np.sum(distance <= model.gate_distance)),
            "support_vectors": len(model.support_vectors),
            "predict_proba_median_s": _median_seconds(lambda: predict_proba(positions, model=model)),
            "predict_proba_all_pairs_scored_median_s": _median_seconds(lambda: predict_proba(positions, model=ungated)),
            "detect_groups_median_s": _median_seconds(lambda: detect_groups(positions, model=model)),
        }
        batch = np.stack([synthetic_scene(rng, 20) for _ in range(64)])
        figures["batch_64x20_predict_proba_median_s"] = _median_seconds(
            lambda: predict_proba(batch, model=model), repeats=20
        )
        scene = synthetic_scene(rng, 31)
        figures["one_scene_31_same_group_median_s"] = {
            "batched": _median_seconds(lambda: same_group_matrix(detect_groups(scene, model=model))),
            "fast": _median_seconds(lambda: scene_same_group(scene, model=model)),
        }
    figures["target_s"] = 0.002
    return figures
