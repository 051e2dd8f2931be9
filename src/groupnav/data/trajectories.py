"""Reading Social GAN format trajectory files: ``frame  pedestrian  x  y`` per line.

Every line is validated; a malformed file stops with ``FILE:LINE: ...``. Order of
the lines does not matter (windowing sorts), but a (frame, pedestrian) pair may
appear only once, because the windowing could not tell which row is right.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from groupnav.errors import DataFormatError, GroupnavError

# m: scenes are tens of metres across; beyond this a coordinate is a corrupt value, and its
# squares (distances, losses) would overflow to inf.
MAX_COORDINATE = 1e6


@dataclass(frozen=True)
class TrajectoryFile:
    """One parsed file: rows in file order, columns frame, pedestrian id, x, y (metres)."""

    path: Path
    rows: np.ndarray  # (R, 4) float64

    @property
    def num_frames(self) -> int:
        return int(np.unique(self.rows[:, 0]).size)

    @property
    def num_peds(self) -> int:
        return int(np.unique(self.rows[:, 1]).size)


def _parse_line(path: Path, lineno: int, line: str) -> tuple[float, float, float, float]:
    fields = line.split()
    expected = "expected 4 numeric columns (frame ped x y)"
    if len(fields) != 4:
        raise DataFormatError(f"{path}:{lineno}: {expected}, got {len(fields)} column(s): {line.strip()!r}")
    try:
        values = tuple(float(f) for f in fields)
    except ValueError:
        raise DataFormatError(f"{path}:{lineno}: {expected}, got {line.strip()!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise DataFormatError(f"{path}:{lineno}: {expected} with finite values, got {line.strip()!r}")
    if abs(values[2]) > MAX_COORDINATE or abs(values[3]) > MAX_COORDINATE:
        raise DataFormatError(
            f"{path}:{lineno}: {expected} with coordinates within ±{MAX_COORDINATE:g} m, got {line.strip()!r}"
        )
    return values  # type: ignore[return-value]


def read_trajectory_file(path: str | os.PathLike) -> TrajectoryFile:
    """Parse and validate one file (tab- or whitespace-separated); blank lines are allowed."""
    path = Path(path)
    stat = _stat(path)
    return _read_cached(path.resolve(), stat.st_mtime_ns, stat.st_size)


def _stat(path: Path) -> os.stat_result:
    try:
        return path.stat()
    except FileNotFoundError:
        raise GroupnavError(f"{path}: no such trajectory file") from None


@lru_cache(maxsize=64)
def _read_cached(path: Path, mtime_ns: int, size: int) -> TrajectoryFile:
    # Cached by (path, mtime, size): each scene's file is part of four training sets.
    values: list[tuple[float, float, float, float]] = []
    linenos: list[int] = []
    with path.open("r", encoding="utf-8", errors="replace") as handle:
        for lineno, line in enumerate(handle, start=1):
            if line.strip():
                values.append(_parse_line(path, lineno, line))
                linenos.append(lineno)
    if not values:
        raise DataFormatError(f"{path}:1: expected 4 numeric columns (frame ped x y), got an empty file")
    rows = np.asarray(values, dtype=np.float64)
    _check_duplicates(path, rows, np.asarray(linenos))
    rows.setflags(write=False)
    return TrajectoryFile(path=path, rows=rows)


def _check_duplicates(path: Path, rows: np.ndarray, linenos: np.ndarray) -> None:
    order = np.lexsort((rows[:, 1], rows[:, 0]))
    keys = rows[order, :2]
    dup = np.flatnonzero(np.all(keys[1:] == keys[:-1], axis=1))
    if dup.size:
        first, second = sorted((linenos[order[dup[0]]], linenos[order[dup[0] + 1]]))
        frame, ped = keys[dup[0]]
        raise DataFormatError(
            f"{path}:{second}: duplicate row for frame {frame:g}, pedestrian {ped:g} "
            f"(first at line {first}); {dup.size} duplicate (frame, pedestrian) pair(s) in the file"
        )
