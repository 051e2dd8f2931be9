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

from dataclasses import dataclass, field

import numpy as np
from scipy.special import logsumexp

REDUCTIONS = ("k1", "scene_min", "per_ped")
KDE_LOG_DENSITY_FLOOR = -20.0  # Trajectron++'s lower bound on log p: one hopeless step costs at most 20 nats
KDE_VARIANCE_FLOOR = (
    1e-6  # m², added to the kernel covariance: identical samples (a standing walker's CV-S) stay defined
)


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

    def __iadd__(self, other: ErrorSums) -> ErrorSums:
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


def kde_log_density(samples: np.ndarray, future: np.ndarray, variance_floor: float = KDE_VARIANCE_FLOOR) -> np.ndarray:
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
