"""Social GAN windowing, held as padded arrays for vectorised models.

Protocol (design.md §2): the frames of a file are its sorted unique frame ids; a
window is ``obs_len + pred_len`` consecutive frames, starting at every frame
(skip 1); a pedestrian is kept only if present in every frame of the window; a
window is kept only if it keeps at least ``min_peds`` (2) pedestrians;
positions are rounded to 4 decimals. Pedestrians in a window are ordered by id,
as in Social GAN. Windows never span two files.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from groupnav.data.trajectories import TrajectoryFile, read_trajectory_file

# Social GAN's threshold on the quadratic-fit residual (x plus y) over the future.
NON_LINEAR_THRESHOLD = 0.002


@dataclass(frozen=True)
class WindowConfig:
    """Windowing parameters; the defaults are the 8 → 8 Social GAN protocol."""

    obs_len: int = 8  # observed steps (0.4 s each)
    pred_len: int = 8  # predicted steps
    skip: int = 1  # stride between window starts, in frames
    min_peds: int = 2  # a window needs at least this many full-length pedestrians
    decimals: int = 4  # Social GAN rounds coordinates to 4 decimals

    @property
    def seq_len(self) -> int:
        return self.obs_len + self.pred_len

    def __post_init__(self) -> None:
        for name in ("obs_len", "pred_len", "skip", "min_peds"):
            if getattr(self, name) < 1:
                raise ValueError(f"WindowConfig.{name} must be >= 1, got {getattr(self, name)}")
        if self.obs_len < 2:
            raise ValueError("WindowConfig.obs_len must be >= 2 (velocities need two samples)")


@dataclass
class Windows:
    """All windows of a set of files, padded to the largest window.

    ``traj[w, i]`` is pedestrian slot ``i`` of window ``w`` over all ``seq_len``
    steps; slots with ``mask`` False are padding (zeros) and must never influence
    real pedestrians.
    """

    traj: np.ndarray  # (W, N, T, 2) float64 absolute positions, metres
    mask: np.ndarray  # (W, N) bool, real pedestrians
    non_linear: np.ndarray  # (W, N) bool, Social GAN's non-linear flag
    ped_ids: np.ndarray  # (W, N) float64, ids from the file (NaN for padding)
    start_frame: np.ndarray  # (W,) float64, frame id of the first step
    file_index: np.ndarray  # (W,) int, index into ``files``
    files: list[Path]
    config: WindowConfig = field(default_factory=WindowConfig)

    @property
    def num_windows(self) -> int:
        return int(self.traj.shape[0])

    @property
    def num_peds(self) -> int:
        """Pedestrian-trajectories: real slots summed over windows."""
        return int(self.mask.sum())

    @property
    def obs(self) -> np.ndarray:
        return self.traj[:, :, : self.config.obs_len]

    @property
    def future(self) -> np.ndarray:
        return self.traj[:, :, self.config.obs_len :]

    def subset(self, index: np.ndarray | slice) -> Windows:
        """A selection of windows; padding is trimmed to the widest selected window."""
        mask = self.mask[index]
        width = max(int(mask.sum(axis=1).max(initial=0)), 1)
        return Windows(
            traj=self.traj[index][:, :width],
            mask=mask[:, :width],
            non_linear=self.non_linear[index][:, :width],
            ped_ids=self.ped_ids[index][:, :width],
            start_frame=self.start_frame[index],
            file_index=self.file_index[index],
            files=self.files,
            config=self.config,
        )


def ragged_arange(counts: np.ndarray) -> np.ndarray:
    """Concatenation of ``arange(c)`` for each count ``c``, without a Python loop."""
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    return np.arange(total, dtype=np.int64) - starts


def quadratic_residual(future: np.ndarray) -> np.ndarray:
    """Sum over x and y of the squared residual of a quadratic fit against step index.

    ``future`` is (..., T, 2); the fit is ``np.polyfit(t, ., 2)`` as in Social GAN,
    done for all trajectories at once with one projection matrix.
    """
    steps = future.shape[-2]
    t = np.arange(steps, dtype=np.float64)
    design = np.stack([t**2, t, np.ones_like(t)], axis=1)
    residual_maker = np.eye(steps) - design @ np.linalg.pinv(design)
    resid = np.einsum("st,...tc->...sc", residual_maker, future)
    return np.sum(resid**2, axis=(-2, -1))


def window_file(data: TrajectoryFile, config: WindowConfig = WindowConfig()) -> Windows:
    """Windows of one file.

    Runs of consecutive frames per pedestrian are found once; each run of length
    L ≥ T contributes the L − T + 1 windows it covers, so the work is linear in
    the output size rather than in frames × pedestrians.
    """
    rows = data.rows
    frames, frame_idx = np.unique(rows[:, 0], return_inverse=True)
    _, ped_idx = np.unique(rows[:, 1], return_inverse=True)
    order = np.lexsort((frame_idx, ped_idx))
    f_sorted, p_sorted = frame_idx[order], ped_idx[order]
    xy = np.round(rows[order, 2:4], config.decimals)
    ids = rows[order, 1]

    # Runs: same pedestrian, frame index increasing by exactly one.
    breaks = np.flatnonzero((np.diff(p_sorted) != 0) | (np.diff(f_sorted) != 1)) + 1
    run_start = np.concatenate([[0], breaks])
    run_len = np.diff(np.concatenate([run_start, [len(order)]]))
    seq_len = config.seq_len
    n_starts = np.maximum(run_len - seq_len + 1, 0)

    offset = ragged_arange(n_starts)
    row0 = np.repeat(run_start, n_starts) + offset  # first row of each (window, ped) pair
    start = f_sorted[row0]
    pair_ped = p_sorted[row0]
    keep_start = start % config.skip == 0
    row0, start, pair_ped = row0[keep_start], start[keep_start], pair_ped[keep_start]

    pair_order = np.lexsort((pair_ped, start))
    row0, start = row0[pair_order], start[pair_order]
    starts, first, counts = np.unique(start, return_index=True, return_counts=True)
    valid = counts >= config.min_peds
    win_of_pair = np.repeat(valid, counts)
    row0 = row0[win_of_pair]
    counts = counts[valid]
    starts = starts[valid]

    num_windows = len(starts)
    width = int(counts.max(initial=0))
    slot = ragged_arange(counts)
    win = np.repeat(np.arange(num_windows), counts)

    traj = np.zeros((num_windows, width, seq_len, 2))
    traj[win, slot] = xy[row0[:, None] + np.arange(seq_len)]
    mask = np.zeros((num_windows, width), dtype=bool)
    mask[win, slot] = True
    ped_ids = np.full((num_windows, width), np.nan)
    ped_ids[win, slot] = ids[row0]
    non_linear = np.zeros((num_windows, width), dtype=bool)
    non_linear[mask] = quadratic_residual(traj[mask][:, config.obs_len :]) >= NON_LINEAR_THRESHOLD
    return Windows(
        traj=traj,
        mask=mask,
        non_linear=non_linear,
        ped_ids=ped_ids,
        start_frame=frames[starts] if num_windows else np.zeros(0),
        file_index=np.zeros(num_windows, dtype=np.int64),
        files=[data.path],
        config=config,
    )


def concatenate(parts: Sequence[Windows]) -> Windows:
    """Windows of several files in one padded set (padding widened to the widest)."""
    if not parts:
        raise ValueError("concatenate needs at least one Windows")
    config = parts[0].config
    width = max(max(p.traj.shape[1] for p in parts), 1)

    def widen(a: np.ndarray, fill: float | bool) -> np.ndarray:
        pad = [(0, 0), (0, width - a.shape[1])] + [(0, 0)] * (a.ndim - 2)
        return np.pad(a, pad, constant_values=fill)

    files: list[Path] = []
    file_index = []
    for part in parts:
        file_index.append(part.file_index + len(files))
        files.extend(part.files)
    return Windows(
        traj=np.concatenate([widen(p.traj, 0.0) for p in parts]),
        mask=np.concatenate([widen(p.mask, False) for p in parts]),
        non_linear=np.concatenate([widen(p.non_linear, False) for p in parts]),
        ped_ids=np.concatenate([widen(p.ped_ids, np.nan) for p in parts]),
        start_frame=np.concatenate([p.start_frame for p in parts]),
        file_index=np.concatenate(file_index),
        files=files,
        config=config,
    )


def load_windows(paths: Sequence[str | os.PathLike], config: WindowConfig = WindowConfig()) -> Windows:
    """Read, validate and window each file; windows of all files in one padded set."""
    return concatenate([window_file(read_trajectory_file(p), config) for p in paths])
