"""The trajectory library of the CMU-style local planner and its correspondence grid.

Paths are polar splines in three segments of ``segment_length``: the first ends at
one of 7 heading offsets (−27° … 27° in 9° steps: the 7 *groups*), the second and
third add 7 offsets each at 0.65× and 0.65²× that spacing, so 7³ = 343 paths.
Within a segment the polar angle moves from the segment's start angle to its end
angle with a smoothstep in radius, so consecutive segments join without a kink.

The correspondence grid maps each cell (robot frame, library scale 1) to every
path passing within ``clearance`` of it, together with the arc length at which
the path first comes that close, so that a path can be checked only up to a crop
distance (the planner's range) with one comparison. It is sparse (about a sixth
of the cell–path pairs touch), which keeps the per-cycle work small.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from groupnav.errors import check_ranges


@dataclass(frozen=True)
class LibraryConfig:
    """Shape of the library; defaults follow CMU's local planner (design.md §7)."""

    segment_length: float = 1.0  # m, three segments: 3 m paths
    first_spacing_deg: float = 9.0  # heading offsets −27° … 27° for the first segment
    offsets_per_segment: int = 7
    spacing_decay: float = 0.65  # later segments' spacing shrinks by this factor each
    sample_spacing: float = 0.01  # m between path samples
    clearance: float = 0.45  # m, an obstacle point this close to a path blocks it
    grid_resolution: float = 0.05  # m; the clearance is 9 cells, finer buys nothing
    arc_resolution: float = 0.05  # m, quantum of the stored first-contact arc length

    def __post_init__(self) -> None:
        check_ranges(
            self,
            "library",
            positive=(
                "segment_length",
                "offsets_per_segment",
                "spacing_decay",
                "sample_spacing",
                "clearance",
                "grid_resolution",
                "arc_resolution",
            ),
            non_negative=("first_spacing_deg",),
        )

    @property
    def path_length(self) -> float:
        return 3 * self.segment_length


@dataclass(frozen=True)
class PathLibrary:
    config: LibraryConfig
    paths: np.ndarray  # (343, S, 2) robot-frame points, x forward
    arc: np.ndarray  # (S,) arc length of each sample (same for every path)
    group: np.ndarray  # (343,) index of the first-segment offset, 0..6
    straight_on: np.ndarray  # (7,) per group, the path whose later segments add no offset
    end_direction: np.ndarray  # (343,) rad, polar angle of the path's end point
    grid_origin: np.ndarray  # (2,) lower-left corner of the grid
    grid_shape: tuple[int, int]
    # First contacts as a sparse cell → (path, arc) table: for cell c, entries
    # indptr[c]:indptr[c+1] of contact_path and contact_arc (arc in arc_resolution units).
    indptr: np.ndarray  # (cells + 1,) int64
    contact_path: np.ndarray  # (nnz,) int16
    contact_arc: np.ndarray  # (nnz,) uint8

    @property
    def num_paths(self) -> int:
        return int(self.paths.shape[0])

    def first_contact(self, cell: int, path: int) -> float | None:
        """Arc length (m) at which ``path`` first comes within the clearance of ``cell``."""
        lo, hi = self.indptr[cell], self.indptr[cell + 1]
        hit = np.flatnonzero(self.contact_path[lo:hi] == path)
        return None if not len(hit) else float(self.contact_arc[lo + hit[0]]) * self.config.arc_resolution

    def cell_index(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat cell index of each point and whether it lies on the grid."""
        ij = np.floor((points - self.grid_origin) / self.config.grid_resolution).astype(np.int64)
        inside = (
            (ij[..., 0] >= 0)
            & (ij[..., 0] < self.grid_shape[0])
            & (ij[..., 1] >= 0)
            & (ij[..., 1] < self.grid_shape[1])
        )
        flat = np.where(inside, ij[..., 0] * self.grid_shape[1] + ij[..., 1], 0)
        return flat, inside


def _offsets(config: LibraryConfig, level: int) -> np.ndarray:
    half = config.offsets_per_segment // 2
    spacing = np.deg2rad(config.first_spacing_deg) * config.spacing_decay**level
    return spacing * np.arange(-half, half + 1)


def _path_points(config: LibraryConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All paths as polar curves r ∈ [0, 3L], sampled by radius then resampled by arc length."""
    o1, o2, o3 = (_offsets(config, level) for level in range(3))
    a1, a2, a3 = np.meshgrid(o1, o2, o3, indexing="ij")
    knots = np.stack([np.zeros_like(a1), a1, a1 + a2, a1 + a2 + a3], axis=-1).reshape(-1, 4)  # (343, 4)
    group = np.repeat(np.arange(len(o1)), len(o2) * len(o3))
    fine = 4 * int(round(config.path_length / config.sample_spacing))
    r = np.linspace(0.0, config.path_length, fine + 1)
    seg = np.minimum((r / config.segment_length).astype(int), 2)
    u = r / config.segment_length - seg
    smooth = u * u * (3 - 2 * u)
    theta = knots[:, seg] + (knots[:, seg + 1] - knots[:, seg]) * smooth  # (343, fine+1)
    xy = np.stack([r * np.cos(theta), r * np.sin(theta)], axis=-1)
    # Resample each path at equal arc-length steps so "crop at distance d" means the same for all.
    seglen = np.linalg.norm(np.diff(xy, axis=1), axis=-1)
    s = np.concatenate([np.zeros((len(xy), 1)), np.cumsum(seglen, axis=1)], axis=1)
    arc = np.arange(0.0, config.path_length + 1e-9, config.sample_spacing)
    out = np.empty((len(xy), len(arc), 2))
    for c in range(2):  # two coordinates, not a loop over paths
        out[..., c] = _interp_rows(arc, s, xy[..., c])
    straight_on = np.flatnonzero((a2 == 0) & (a3 == 0)).astype(np.int64)  # one per group, in group order
    return out, arc, group, straight_on, knots[:, -1]


def _interp_rows(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Row-wise ``np.interp`` for monotone ``xp`` rows, vectorised with searchsorted on offsets."""
    rows = xp.shape[0]
    shift = (np.arange(rows) * (xp.max() + 1.0))[:, None]
    flat_xp = (xp + shift).ravel()
    query = np.minimum(x[None, :], xp[:, -1:]) + shift
    idx = np.clip(np.searchsorted(flat_xp, query.ravel()) - 1, 0, flat_xp.size - 2).reshape(rows, -1)
    x0, x1 = flat_xp[idx], flat_xp[idx + 1]
    f = fp.ravel()
    w = np.clip((query - x0) / np.maximum(x1 - x0, 1e-12), 0.0, 1.0)
    return f[idx] * (1 - w) + f[idx + 1] * w


@lru_cache(maxsize=4)
def build_library(config: LibraryConfig = LibraryConfig()) -> PathLibrary:
    """Build the library and its grid (about a second; cached per config)."""
    paths, arc, group, straight_on, end_direction = _path_points(config)
    res, clear = config.grid_resolution, config.clearance
    lo = paths.reshape(-1, 2).min(axis=0) - clear
    hi = paths.reshape(-1, 2).max(axis=0) + clear
    cells_x, cells_y = np.ceil((hi - lo) / res)
    shape = (int(cells_x), int(cells_y))
    num_cells = shape[0] * shape[1]
    # Path samples every arc_resolution suffice: the clearance spans 9 of them.
    step = max(1, int(round(config.arc_resolution / config.sample_spacing)))
    sub = paths[:, ::step]
    arc_q = np.arange(sub.shape[1], dtype=np.int64)  # first-contact arc in arc_resolution units
    # Every cell within the clearance of a sample lies in a fixed stencil around the
    # sample's own cell: enumerate (sample, stencil offset) pairs and keep the close ones.
    reach = int(np.ceil(clear / res)) + 1
    di, dj = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1), indexing="ij")
    stencil = np.stack([di.ravel(), dj.ravel()], axis=1)
    flat_samples = sub.reshape(-1, 2)
    base = np.floor((flat_samples - lo) / res).astype(np.int64)
    ij = base[:, None, :] + stencil[None]  # (samples, stencil, 2)
    inside = (ij[..., 0] >= 0) & (ij[..., 0] < shape[0]) & (ij[..., 1] >= 0) & (ij[..., 1] < shape[1])
    centre = lo + res * (ij + 0.5)
    close = inside & (np.linalg.norm(centre - flat_samples[:, None, :], axis=-1) <= clear)
    sample, offset = np.nonzero(close)
    cell_ids = ij[sample, offset, 0] * shape[1] + ij[sample, offset, 1]
    path_id, sample_in_path = np.divmod(sample, sub.shape[1])
    # Samples run path by path in increasing arc length, so the first occurrence of a
    # (cell, path) key is its first contact; np.unique also sorts the keys by cell.
    keys, first = np.unique(cell_ids * len(paths) + path_id, return_index=True)
    cell_of, path_of = np.divmod(keys, len(paths))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cell_of, minlength=num_cells))])
    arc_of = np.minimum(arc_q[sample_in_path[first]], 254).astype(np.uint8)
    return PathLibrary(
        config, paths, arc, group, straight_on, end_direction, lo, shape, indptr, path_of.astype(np.int16), arc_of
    )
