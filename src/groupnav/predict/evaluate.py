"""Running a predictor over windows of a data set: the goals it is given, the chunks it
predicts (bounded memory), the error sums of ``groupnav.eval.prediction``."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from groupnav.data.trajectories import read_trajectory_file
from groupnav.data.windows import Windows
from groupnav.eval.prediction import ErrorSums, error_sums, kde_nll_sum
from groupnav.groups.model import PairClassifier
from groupnav.predict.base import Predictor, constant_velocity_goal

GOAL_MODES = ("none", "oracle", "cv", "destination")
# Goal modes that read the test future: what each one looks at, for every table that shows them
FUTURE_GOALS = {
    "oracle": "reads the future: the goal is the true position at the horizon",
    "destination": "reads the future: the goal is the last position of the whole track",
}


def destination_goals(windows: Windows) -> np.ndarray:
    """Each pedestrian's last position in its file (W, N, 2): where it was walking to, the
    counterpart of a robot's navigation goal, usually beyond the prediction horizon."""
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


def goals_for(windows: Windows, goal_mode: str) -> np.ndarray | None:
    """Goals per agent: ``oracle`` = the true final position (the paper's protocol, an
    oracle), ``cv`` = constant-velocity extrapolation to the horizon (honest),
    ``destination`` = the last position of the pedestrian's whole track (a training goal
    that, like a robot's, says where to go but not where to be at the horizon)."""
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
    predictor: Predictor,
    windows: Windows,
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
        extra: dict = {}
        if predictor.uses_groups:
            if same_group is not None:
                width = part.mask.shape[1]
                extra["same_group"] = same_group[index][:, :width, :width]
            else:
                from groupnav.predict.neural import windows_same_group

                extra["same_group"] = windows_same_group(part, group_model)
        goals = goals_for(part, goal_mode)
        samples = predictor.predict(part.obs, part.mask, part.config.pred_len, k, goals=goals, rng=rng, **extra)
        yield index, part, np.asarray(samples)


def evaluate_predictor(
    predictor: Predictor,
    windows: Windows,
    num_samples: int = 20,
    goal_mode: str = "none",
    rng: np.random.Generator | None = None,
    kde: bool = False,
    **chunking,
) -> ErrorSums:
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
