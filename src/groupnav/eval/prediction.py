"""Trajectory-prediction metrics shared by every model: ADE/FDE for K samples.

Three reductions over the K samples, all reported (design.md §2):

- ``k1``: the first sample alone (the deterministic / single-shot figure);
- ``scene_min``: Social GAN's best-of-K, per window the sample whose error summed
  over the window's pedestrians is lowest (ADE and FDE chosen independently);
- ``per_ped``: best-of-K chosen for each pedestrian separately (most later papers).

Errors are accumulated as sums so that chunks, files and splits combine exactly;
the figure is the mean over all test pedestrians (ADE also over the steps).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

REDUCTIONS = ("k1", "scene_min", "per_ped")


@dataclass
class ErrorSums:
    """Summed ADE and FDE per reduction, and how many pedestrians they cover."""

    peds: int = 0
    sequences: int = 0
    ade: dict[str, float] = field(default_factory=lambda: dict.fromkeys(REDUCTIONS, 0.0))
    fde: dict[str, float] = field(default_factory=lambda: dict.fromkeys(REDUCTIONS, 0.0))

    def __iadd__(self, other: "ErrorSums") -> "ErrorSums":
        self.peds += other.peds
        self.sequences += other.sequences
        for r in REDUCTIONS:
            self.ade[r] += other.ade[r]
            self.fde[r] += other.fde[r]
        return self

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


def average_over_splits(per_split: dict[str, dict[str, dict[str, float]]]) -> dict[str, dict[str, float]]:
    """The AVG column: unweighted mean over splits of each split's mean (as in the papers)."""
    splits = list(per_split.values())
    return {
        r: {m: float(np.mean([s[r][m] for s in splits])) for m in ("ade", "fde")}
        for r in REDUCTIONS
        if all(r in s for s in splits)
    }


GOAL_MODES = ("none", "oracle", "cv", "destination")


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


def evaluate_predictor(
    predictor,
    windows,
    num_samples: int = 20,
    goal_mode: str = "none",
    rng: np.random.Generator | None = None,
    chunk_windows: int = 256,
    progress: bool = False,
) -> ErrorSums:
    """Run ``predictor`` over all windows in chunks (bounded memory) and sum the errors.

    A deterministic predictor is asked for one sample: its K samples are identical,
    so every reduction equals K = 1.
    """
    from tqdm import tqdm

    k = num_samples if predictor.stochastic else 1
    total = ErrorSums()
    starts = range(0, windows.num_windows, chunk_windows)
    for start in tqdm(starts, desc=f"eval {predictor.name}", unit="chunk", disable=not progress, leave=False):
        part = windows.subset(slice(start, start + chunk_windows))
        goals = goals_for(part, goal_mode)
        extra = {}
        if getattr(predictor, "uses_groups", False):  # the group flags at each file's real step, as in training
            from groupnav.predict.neural import windows_same_group

            extra["same_group"] = windows_same_group(part)
        samples = predictor.predict(part.obs, part.mask, part.config.pred_len, k, goals=goals, rng=rng, **extra)
        total += error_sums(np.asarray(samples), part.future, part.mask)
    return total
