"""Group-labelled ETH/UCY sequences: ``obsmat.txt`` + ``groups.txt`` to tracks on a time grid.

Each sequence becomes a grid of ``P`` tracks × ``T`` samples 0.4 s apart (NaN where a
pedestrian is absent) plus one merged group id per track. Group lines that share a
member are merged with union-find, so pair labels are transitive.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.cluster.hierarchy import DisjointSet

from groupnav.errors import DataFormatError, GroupnavError

SEQUENCES = ("eth", "hotel", "zara01", "zara02", "students03")
# The labelled sequence behind each ETH/UCY leave-one-out split's test scene (UNIV's other
# test file, students001, has no labels).
SPLIT_SEQUENCE = {"eth": "eth", "hotel": "hotel", "univ": "students03", "zara1": "zara01", "zara2": "zara02"}
STEP_S = 0.4  # annotation interval of every sequence (info.txt of ETH/HOTEL; UCY at 2.5 Hz)
OBSMAT_COLUMNS = 8  # frame id x z y vx vz vy
MAX_GAP_STEPS = 10_000  # a longer jump between frame ids is a broken file, not a pause


@dataclass
class LabelledSequence:
    """One sequence on a regular time grid.

    ``positions`` / ``velocities`` are (P, T, 2) in metres and m/s (NaN where absent),
    ``group`` is (P,) with -1 for pedestrians who walk alone, ``frames`` (T,) the video
    frame of each sample (-1 for filled gaps), ``excluded`` counts what the loader dropped.
    """

    name: str
    ids: np.ndarray
    frames: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    group: np.ndarray
    step_s: float = STEP_S
    excluded: dict[str, int] = field(default_factory=dict)

    @property
    def present(self) -> np.ndarray:
        """(P, T) True where the pedestrian is annotated."""
        return np.isfinite(self.positions).all(-1)

    def labelled_fraction(self) -> float:
        """Share of pedestrians who belong to a group of two or more (Table I's column)."""
        return float(np.mean(self.group >= 0)) if len(self.group) else 0.0


def read_groups_file(path: Path) -> list[list[int]]:
    """Member-id lists, one per non-blank line; a leading count line (students03) is skipped.

    Line 1 is taken as a count only when it holds one integer equal to the number of the
    group lines that follow, so a real one-member first line is never lost.
    """
    rows: list[tuple[int, list[int]]] = []
    for lineno, line in enumerate(Path(path).read_text().splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        try:
            values = [float(tok) for tok in tokens]
        except ValueError as exc:
            raise DataFormatError(
                f"{path}:{lineno}: expected pedestrian ids separated by spaces, got {line.strip()!r}"
            ) from exc
        if any(not v.is_integer() or v < 0 for v in values):
            raise DataFormatError(f"{path}:{lineno}: ids must be non-negative integers, got {line.strip()!r}")
        rows.append((lineno, [int(v) for v in values]))
    if rows and len(rows[0][1]) == 1 and rows[0][1][0] == len(rows) - 1:
        rows = rows[1:]
    return [members for _, members in rows]


def merge_groups(lines: list[list[int]]) -> dict[int, int]:
    """Union-find over group lines: id -> group index (0, 1, ...), for groups of 2 or more."""
    members = sorted({i for line in lines for i in line})
    sets = DisjointSet(members)
    for line in lines:
        for other in line[1:]:
            sets.merge(line[0], other)
    groups = sorted((sorted(s) for s in sets.subsets() if len(s) >= 2), key=lambda s: s[0])
    return {i: g for g, subset in enumerate(groups) for i in subset}


def read_obsmat(path: Path) -> np.ndarray:
    """(rows, 8) float array; a line with the wrong field count or a non-number names its line."""
    rows = []
    for lineno, line in enumerate(Path(path).read_text().splitlines(), start=1):
        tokens = line.split()
        if not tokens:
            continue
        if len(tokens) != OBSMAT_COLUMNS:
            raise DataFormatError(
                f"{path}:{lineno}: expected {OBSMAT_COLUMNS} fields (frame id x z y vx vz vy), got {len(tokens)}"
            )
        try:
            rows.append([float(tok) for tok in tokens])
        except ValueError as exc:
            raise DataFormatError(f"{path}:{lineno}: non-numeric field in {line.strip()!r}") from exc
    if not rows:
        raise DataFormatError(f"{path}: no observations")
    return np.asarray(rows)


def _time_index(frames: np.ndarray, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Sample index of each unique frame: consecutive at the modal step, gaps kept as gaps."""
    unique = np.unique(frames)
    if len(unique) == 1:
        return unique, np.zeros(1, dtype=int)
    diffs = np.diff(unique)
    values, counts = np.unique(diffs, return_counts=True)  # the modal step, in memory of the diffs
    step = values[counts.argmax()]
    if step <= 0:
        raise DataFormatError(f"{path}: frame ids must be integers that increase by a regular step")
    gaps = np.maximum(1, np.rint(diffs / step))
    if gaps.max() > MAX_GAP_STEPS:
        k = int(gaps.argmax())
        raise DataFormatError(
            f"{path}: frame ids jump from {unique[k]:.0f} to {unique[k + 1]:.0f}, "
            f"{gaps[k]:.0f} steps of {step:.0f}: expected a recording with regular frames "
            f"(gaps of at most {MAX_GAP_STEPS} steps)"
        )
    index = np.concatenate([[0], np.cumsum(gaps.astype(int))])
    return unique, index


def load_sequence(folder: str | Path, name: str | None = None) -> LabelledSequence:
    """Read one sequence folder; warns about label ids without a track, drops NaN tracks."""
    folder = Path(folder)
    name = name or folder.name
    obs_path, groups_path = folder / "obsmat.txt", folder / "groups.txt"
    for path in (obs_path, groups_path):
        if not path.is_file():
            raise GroupnavError(f"sequence {name!r}: missing {path}")
    obs = read_obsmat(obs_path)
    frames, ids = obs[:, 0], obs[:, 1]
    if np.any(frames != np.rint(frames)) or np.any(ids != np.rint(ids)):
        raise DataFormatError(f"{obs_path}: frame and pedestrian ids must be integers")
    xy, vxy = obs[:, [2, 4]], obs[:, [5, 7]]

    track_ids, track_of_row = np.unique(ids.astype(int), return_inverse=True)
    bad_track = np.zeros(len(track_ids), dtype=bool)
    np.logical_or.at(bad_track, track_of_row, ~np.isfinite(np.hstack([xy, vxy])).all(1))
    keep_row = ~bad_track[track_of_row]

    unique_frames, sample_of_frame = _time_index(frames, obs_path)
    t_of_row = sample_of_frame[np.searchsorted(unique_frames, frames)]
    n_t = int(sample_of_frame[-1]) + 1
    grid_frames = np.full(n_t, -1, dtype=int)
    grid_frames[sample_of_frame] = unique_frames.astype(int)

    kept_ids = track_ids[~bad_track]
    new_index = np.cumsum(~bad_track) - 1
    p_of_row = new_index[track_of_row][keep_row]
    t_rows = t_of_row[keep_row]
    positions = np.full((len(kept_ids), n_t, 2), np.nan)
    velocities = np.full((len(kept_ids), n_t, 2), np.nan)
    duplicate = np.zeros((len(kept_ids), n_t), dtype=int)
    np.add.at(duplicate, (p_of_row, t_rows), 1)
    if np.any(duplicate > 1):
        p, t = np.argwhere(duplicate > 1)[0]
        raise DataFormatError(f"{obs_path}: pedestrian {kept_ids[p]} appears twice in frame {grid_frames[t]}")
    positions[p_of_row, t_rows] = xy[keep_row]
    velocities[p_of_row, t_rows] = vxy[keep_row]

    lines = read_groups_file(groups_path)
    labelled_ids = sorted({i for line in lines for i in line})
    missing = sorted(set(labelled_ids) - set(track_ids.tolist()))
    if missing:
        warnings.warn(
            f"{groups_path}: {len(missing)} id(s) absent from {obs_path.name}: {missing}",
            stacklevel=2,
        )
    membership = merge_groups(lines)
    group = np.array([membership.get(int(i), -1) for i in kept_ids], dtype=int)
    return LabelledSequence(
        name=name,
        ids=kept_ids,
        frames=grid_frames,
        positions=positions,
        velocities=velocities,
        group=group,
        excluded={"nan_tracks": int(bad_track.sum()), "missing_label_ids": len(missing)},
    )


def load_sequences(groups_dir: str | Path, names: tuple[str, ...] = SEQUENCES) -> dict[str, LabelledSequence]:
    """All named sequences under a ``groups/`` data folder."""
    groups_dir = Path(groups_dir)
    missing = [n for n in names if not (groups_dir / n).is_dir()]
    if missing:
        raise GroupnavError(
            f"{groups_dir}: missing sequence folder(s) {', '.join(missing)} "
            f"(expected {', '.join(names)}, each with obsmat.txt and groups.txt)"
        )
    return {n: load_sequence(groups_dir / n, n) for n in names}
