"""Trajectory-prediction metrics shared by every model: ADE/FDE for K samples.

Three reductions over the K samples, all reported (design.md §2):

- ``k1``: the first sample alone (the deterministic / single-shot figure);
- ``scene_min``: Social GAN's best-of-K, per window the sample whose error summed
  over the window's pedestrians is lowest (ADE and FDE chosen independently);
- ``per_ped``: best-of-K chosen for each pedestrian separately (most later papers).

Errors are accumulated as sums so that chunks, files and splits combine exactly;
the figure is the mean over all test pedestrians (ADE also over the steps).

Best-of-K rewards spread and K = 1 rewards collapse; ``kde_nll`` judges the K samples
as a distribution (``kde_log_density``, as Trajectron++ reports it).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.special import logsumexp

if TYPE_CHECKING:
    from groupnav.data.windows import Windows
    from groupnav.groups.model import PairClassifier

REDUCTIONS = ("k1", "scene_min", "per_ped")
KDE_LOG_DENSITY_FLOOR = -20.0  # Trajectron++'s lower bound on log p: one hopeless step costs at most 20 nats
KDE_VARIANCE_FLOOR = 1e-6  # m², added to the kernel covariance: identical samples (a standing walker's CV-S) stay defined


@dataclass
class ErrorSums:
    """Summed ADE and FDE per reduction, and how many pedestrians they cover; ``kde`` sums
    each pedestrian's KDE NLL over ``kde_peds`` pedestrians (0 when not computed)."""

    peds: int = 0
    sequences: int = 0
    ade: dict[str, float] = field(default_factory=lambda: dict.fromkeys(REDUCTIONS, 0.0))
    fde: dict[str, float] = field(default_factory=lambda: dict.fromkeys(REDUCTIONS, 0.0))
    kde: float = 0.0
    kde_peds: int = 0

    def __iadd__(self, other: "ErrorSums") -> "ErrorSums":
        self.peds += other.peds
        self.sequences += other.sequences
        for r in REDUCTIONS:
            self.ade[r] += other.ade[r]
            self.fde[r] += other.fde[r]
        self.kde += other.kde
        self.kde_peds += other.kde_peds
        return self

    def kde_nll(self) -> float | None:
        """Mean KDE NLL (nats) over the pedestrians, None where it was not computed."""
        return self.kde / self.kde_peds if self.kde_peds else None

    def means(self) -> dict[str, dict[str, float]]:
        """``{"k1": {"ade", "fde"}, "scene_min": {...}, "per_ped": {...}}`` in metres (NaN over
        no pedestrian: an error of nothing is not zero)."""
        n = self.peds or np.nan
        return {r: {"ade": self.ade[r] / n, "fde": self.fde[r] / n} for r in REDUCTIONS}


def displacement_errors(samples: np.ndarray, future: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample, per-pedestrian ADE and FDE, zero on padding.

    ``samples`` (K, W, N, T, 2) predicted positions, ``future`` (W, N, T, 2) ground
    truth, ``mask`` (W, N). Returns two (K, W, N) arrays.
    """
    if samples.ndim != 5 or samples.shape[1:] != future.shape:
        raise ValueError(f"samples must be (K, {', '.join(map(str, future.shape))}), got {samples.shape}")
    dist = np.linalg.norm(samples - future[None], axis=-1)  # (K, W, N, T)
    dist = np.where(mask[None, :, :, None], dist, 0.0)
    return dist.mean(axis=-1), dist[..., -1]


def error_sums(samples: np.ndarray, future: np.ndarray, mask: np.ndarray) -> ErrorSums:
    """All three reductions for one batch of windows."""
    ade, fde = displacement_errors(samples, future, mask)
    sums = ErrorSums(peds=int(mask.sum()), sequences=int(mask.any(axis=1).sum()))
    for name, err in (("ade", ade), ("fde", fde)):
        target = getattr(sums, name)
        target["k1"] = float(err[0].sum())
        target["scene_min"] = float(err.sum(axis=2).min(axis=0).sum())
        target["per_ped"] = float(err.min(axis=0).sum())
    return sums


def kde_log_density(
    samples: np.ndarray, future: np.ndarray, variance_floor: float = KDE_VARIANCE_FLOOR
) -> np.ndarray:
    """log p of the truth under a Gaussian KDE of the K samples, per pedestrian and step.

    ``samples`` (K, ..., 2), ``future`` (..., 2); returns (...). For each point the kernel
    covariance is scipy's ``gaussian_kde`` with Scott's rule: the samples' covariance
    (ddof 1) times K^(−1/3) (Scott's factor K^(−1/(d+4)) squared, d = 2), plus
    ``variance_floor`` · I; p is the mean of the K kernels at the truth.
    """
    k = samples.shape[0]
    if k < 2:
        raise ValueError("a KDE needs at least 2 samples")
    centred = samples - samples.mean(axis=0)
    scale = k ** (-1.0 / 3.0) / (k - 1)
    sxx = (centred[..., 0] ** 2).sum(0) * scale + variance_floor
    syy = (centred[..., 1] ** 2).sum(0) * scale + variance_floor
    sxy = (centred[..., 0] * centred[..., 1]).sum(0) * scale
    det = sxx * syy - sxy**2
    d = future[None] - samples
    # Mahalanobis distance with the analytic inverse of the 2 × 2 kernel covariance
    q = (syy * d[..., 0] ** 2 - 2 * sxy * d[..., 0] * d[..., 1] + sxx * d[..., 1] ** 2) / det
    return logsumexp(-0.5 * q, axis=0) - np.log(k) - np.log(2 * np.pi) - 0.5 * np.log(det)


def kde_nll_sum(samples: np.ndarray, future: np.ndarray, mask: np.ndarray) -> float:
    """Σ over real pedestrians of −mean over steps of max(log p, ``KDE_LOG_DENSITY_FLOOR``)
    (Trajectron++'s ``compute_kde_nll`` per pedestrian); shapes as ``displacement_errors``."""
    log_p = kde_log_density(samples[:, mask], future[mask])  # (P, T)
    return float(-np.maximum(log_p, KDE_LOG_DENSITY_FLOOR).mean(axis=-1).sum())


def average_over_splits(per_split: dict[str, dict[str, dict[str, float]]]) -> dict[str, dict[str, float]]:
    """The AVG column: unweighted mean over splits of each split's mean (as in the papers)."""
    splits = list(per_split.values())
    return {
        r: {m: float(np.mean([s[r][m] for s in splits])) for m in ("ade", "fde")}
        for r in REDUCTIONS
        if all(r in s for s in splits)
    }


GOAL_MODES = ("none", "oracle", "cv", "destination")
# Goal modes that read the test future: what each one looks at, for every table that shows them
FUTURE_GOALS = {
    "oracle": "reads the future: the goal is the true position at the horizon",
    "destination": "reads the future: the goal is the last position of the whole track",
}


def destination_goals(windows) -> np.ndarray:
    """Each pedestrian's last position in its file (W, N, 2): where it was walking to, the
    counterpart of a robot's navigation goal, usually beyond the prediction horizon."""
    from groupnav.data.trajectories import read_trajectory_file

    goals = np.zeros((*windows.mask.shape, 2))
    for f, path in enumerate(windows.files):  # a handful of files; vectorised within each
        rows = read_trajectory_file(path).rows
        rows = rows[np.lexsort((rows[:, 0], rows[:, 1]))]  # by id, then frame
        last = np.append(rows[1:, 1] != rows[:-1, 1], True)
        ids, final = rows[last, 1], rows[last, 2:4]
        here = windows.file_index == f
        slots = here[:, None] & windows.mask
        goals[slots] = final[np.searchsorted(ids, windows.ped_ids[slots])]
    return goals


def goals_for(windows, goal_mode: str) -> "np.ndarray | None":
    """Goals per agent: ``oracle`` = the true final position (the paper's protocol, an
    oracle), ``cv`` = constant-velocity extrapolation to the horizon (honest),
    ``destination`` = the last position of the pedestrian's whole track (a training goal
    that, like a robot's, says where to go but not where to be at the horizon)."""
    from groupnav.predict.base import constant_velocity_goal

    if goal_mode == "none":
        return None
    if goal_mode == "oracle":
        return windows.future[:, :, -1, :]
    if goal_mode == "cv":
        return constant_velocity_goal(windows.obs, windows.config.pred_len)
    if goal_mode == "destination":
        return destination_goals(windows)
    raise ValueError(f"unknown goal mode {goal_mode!r}; valid: {', '.join(GOAL_MODES)}")


def predicted_chunks(
    predictor,
    windows,
    num_samples: int = 20,
    goal_mode: str = "none",
    rng: np.random.Generator | None = None,
    chunk_windows: int = 256,
    progress: bool = False,
    group_model: PairClassifier | None = None,
    same_group: np.ndarray | None = None,
) -> Iterator[tuple[slice, Windows, np.ndarray]]:
    """``(index, windows part, samples (K, W', N', T, 2))`` for consecutive chunks of windows.

    A deterministic predictor is asked for one sample (its K samples are identical).
    Group-pooling predictors get I_ij from ``same_group`` (W, N, N) when given, else from
    ``group_model`` (a ``PairClassifier``; default the one trained on all five labelled
    sequences), each file at its real step, as in training.
    """
    from tqdm import tqdm

    k = num_samples if predictor.stochastic else 1
    starts = range(0, windows.num_windows, chunk_windows)
    for start in tqdm(starts, desc=f"eval {predictor.name}", unit="chunk", disable=not progress, leave=False):
        index = slice(start, start + chunk_windows)
        part = windows.subset(index)
        extra = {}
        if getattr(predictor, "uses_groups", False):
            if same_group is not None:
                width = part.mask.shape[1]
                extra["same_group"] = same_group[index][:, :width, :width]
            else:
                from groupnav.predict.neural import windows_same_group

                extra["same_group"] = windows_same_group(part, group_model)
        goals = goals_for(part, goal_mode)
        samples = predictor.predict(part.obs, part.mask, part.config.pred_len, k, goals=goals, rng=rng, **extra)
        yield index, part, np.asarray(samples)


def evaluate_predictor(predictor, windows, num_samples: int = 20, goal_mode: str = "none",
                       rng: np.random.Generator | None = None, kde: bool = False, **chunking) -> ErrorSums:
    """Run ``predictor`` over all windows in chunks (bounded memory) and sum the errors;
    ``chunking``: the other options of ``predicted_chunks``. Every reduction of a
    deterministic predictor equals K = 1. ``kde``: also sum the KDE NLL, where there
    are K ≥ 2 samples.
    """
    total = ErrorSums()
    for _, part, samples in predicted_chunks(predictor, windows, num_samples, goal_mode, rng, **chunking):
        sums = error_sums(samples, part.future, part.mask)
        if kde and len(samples) >= 2:
            sums.kde, sums.kde_peds = kde_nll_sum(samples, part.future, part.mask), sums.peds
        total += sums
    return total
