"""Training the pairwise SVM: subsample pair-frames, choose C and γ by grouped CV, Platt-calibrate.

Pair-frames of one track pair are nearly copies of each other, so folds are whole
sequences (or contiguous time blocks when training inside one sequence) and a few
thousand subsampled pairs carry the information; that keeps a training under a minute
on one core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import f1_score
from sklearn.model_selection import cross_val_predict
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from groupnav.errors import GroupnavError, check_ranges
from groupnav.groups.features import FeatureConfig
from groupnav.groups.model import PairClassifier


@dataclass(frozen=True)
class TrainConfig:
    """n_pairs: pair-frames subsampled for training, split evenly over the training parts;
    positive_shares: share of same-group pairs in that subsample, searched like C and γ
    (the classes are very unbalanced and the best prior differs between scenes);
    n_validation: natural-distribution pairs per held-out part that score each setting;
    gate_distance: m, pairs farther apart are neither trained on nor scored (p = 0; it
    keeps > 99 % of positive pair-frames except in students03's large groups);
    C_grid, gamma_grid: RBF hyperparameters (γ on standardised features)."""

    n_pairs: int = 3000
    positive_shares: tuple[float, ...] = (0.15, 0.3, 0.5)
    n_validation: int = 2000
    seed: int = 0
    gate_distance: float = 5.0
    C_grid: tuple[float, ...] = (1.0, 10.0)
    gamma_grid: tuple[float, ...] = (0.05, 0.2)

    def __post_init__(self) -> None:
        check_ranges(self, "groups", positive=("n_pairs", "n_validation", "gate_distance"))
        if not self.positive_shares or not all(0 < s < 1 for s in self.positive_shares):
            raise GroupnavError(f"groups.positive_shares must lie in (0, 1), got {self.positive_shares}")


def subsample(
    features: list[np.ndarray],
    labels: list[np.ndarray],
    n: int,
    share: float | None,
    gate: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gated pairs drawn evenly from each part (``share`` of positives, or the natural mix
    when None); returns (X, y, part index)."""
    per_part = n // len(features)
    if per_part < 1 or (share is not None and not 1 <= round(per_part * share) < per_part):
        least = len(features) * (2 if share is None else max(2, math.ceil(0.5 / min(share, 1 - share))))
        raise GroupnavError(
            f"{n} pairs over {len(features)} sequences leave none of a class in some sequence"
            f"{'' if share is None else f' at a same-group share of {share}'}: use at least {least}"
        )
    xs, ys, parts = [], [], []
    for k, (x, y) in enumerate(zip(features, labels)):
        inside = x[:, 0] <= gate
        if share is None:
            pick = _draw(rng, np.flatnonzero(inside), per_part)
        else:
            n_pos = round(per_part * share)
            pick = np.concatenate(
                [
                    _draw(rng, np.flatnonzero(inside & y), n_pos),
                    _draw(rng, np.flatnonzero(inside & ~y), per_part - n_pos),
                ]
            )
        xs.append(x[pick])
        ys.append(y[pick])
        parts.append(np.full(len(pick), k))
    return np.concatenate(xs), np.concatenate(ys), np.concatenate(parts)


def _svm(C: float, gamma: float):
    return make_pipeline(StandardScaler(), SVC(kernel="rbf", C=C, gamma=gamma, cache_size=200))


def fit_classifier(
    features: list[np.ndarray],
    labels: list[np.ndarray],
    config: TrainConfig = TrainConfig(),
    feature_config: FeatureConfig = FeatureConfig(),
    meta: dict | None = None,
) -> PairClassifier:
    """Fit on parts (sequences, or time blocks of one sequence), each a CV fold.

    Every (share, C, γ) is scored by the worst held-out part's F1 of ``decision ≥ 0`` on
    its natural-distribution pairs (scenes disagree on what close, slow pairs are, and
    the mean let one scene's convention win); the best is refitted on all parts and its out-of-fold
    decision values fit the Platt sigmoid, so p ≥ 0.5 matches the chosen operating point.
    """
    if len(features) < 2:
        raise GroupnavError("training needs at least two parts (sequences or time blocks) for grouped CV")
    if not any(y.any() for y in labels) or all(y.all() for y in labels):
        raise GroupnavError("training pairs hold only one class; need grouped and ungrouped pairs")
    rng = np.random.default_rng(config.seed)
    Xv, yv, part_v = subsample(features, labels, config.n_validation * len(features), None, config.gate_distance, rng)
    samples = {
        s: subsample(features, labels, config.n_pairs, s, config.gate_distance, rng) for s in config.positive_shares
    }
    scores = {}
    for share, (X, y, part) in samples.items():
        for C in config.C_grid:
            for gamma in config.gamma_grid:
                fold_f1 = []
                for k in range(len(features)):
                    train, val = part != k, part_v == k
                    if not y[train].any() or not yv[val].any():
                        continue
                    pred = _svm(C, gamma).fit(X[train], y[train]).decision_function(Xv[val]) >= 0
                    fold_f1.append(f1_score(yv[val], pred, zero_division=0.0))
                scores[(share, C, gamma)] = float(np.min(fold_f1)) if fold_f1 else 0.0
    share, C, gamma = max(scores, key=scores.__getitem__)
    X, y, part = samples[share]
    best = _svm(C, gamma).fit(X, y)
    decision = cross_val_predict(_svm(C, gamma), X, y, cv=list(_folds(part)), method="decision_function")
    platt = LogisticRegression(C=1e6).fit(decision[:, None], y)
    scaler, svc = best.named_steps["standardscaler"], best.named_steps["svc"]
    info = {
        "C": C,
        "gamma": gamma,
        "positive_share": share,
        "cv_min_f1": scores[(share, C, gamma)],
        "n_pairs": int(len(y)),
        "seed": config.seed,
    }
    return PairClassifier(
        mean=scaler.mean_,
        scale=scaler.scale_,
        support_vectors=svc.support_vectors_,
        dual_coef=svc.dual_coef_[0],
        intercept=float(svc.intercept_[0]),
        kernel="rbf",
        gamma=gamma,
        platt_a=float(platt.coef_[0, 0]),
        platt_b=float(platt.intercept_[0]),
        gate_distance=config.gate_distance,
        dt=feature_config.dt,
        heading_speed=feature_config.heading_speed,
        meta=dict(meta or {}, **info),
    )


def _draw(rng: np.random.Generator, candidates: np.ndarray, n: int) -> np.ndarray:
    return rng.choice(candidates, size=min(n, len(candidates)), replace=False)


def _folds(part: np.ndarray):
    for k in np.unique(part):
        yield np.flatnonzero(part != k), np.flatnonzero(part == k)
