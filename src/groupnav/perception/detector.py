"""Scan → person detections: prior-map subtraction, clustering, cluster centres with a size filter.

Clustering links consecutive returns (in beam order) that are closer than
``eps`` and takes the connected runs as clusters (jump-distance segmentation,
the usual first stage of 2D-laser people detectors); the full circle's last and
first runs are joined when they touch. For a scan this is the partition of
``sklearn.cluster.DBSCAN(eps, min_samples=1)`` except where a body is cut in
two by a nearer object (DBSCAN could rejoin the halves across the gap, here
they stay apart and usually fail the size filter); it costs about 25 µs per
scan where DBSCAN costs 2.4 ms and a KD-tree plus ``csgraph`` labelling about
0.6 ms (measured on 225 points, see docs/sim.md). Small clusters are dropped
by ``min_points``.

A beam sees only the near side of a body, so the mean of a cluster's points
lies short of the body's centre; for a circle of radius r seen from afar it
lies ``π r / 4`` short. The centre is therefore pushed away from the sensor by
``π/8 × width``, with the width measured across the line of sight (≈ 2 r), which
removes that bias for round bodies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from groupnav.perception.types import Detection, PriorMap, Scan


@dataclass(frozen=True)
class DetectorConfig:
    """Detection settings (metres).

    ``map_tolerance``: returns closer than this to the prior map are static.
    ``max_range``: returns beyond it are ignored. ``eps``: clustering radius
    (larger than the beam spacing at ``max_range``, smaller than the gap
    between people walking side by side). A cluster is a person candidate if it
    has at least ``min_points`` returns and a width in [``min_width``, ``max_width``].
    ``merge_radius`` (for a lidar at leg height, about 0.45 m) joins kept
    clusters whose centres are closer than that into one person at their mean.
    """

    map_tolerance: float = 0.2
    max_range: float = 20.0
    eps: float = 0.15
    min_points: int = 3
    min_width: float = 0.05
    max_width: float = 0.9
    centre_correction: bool = True
    merge_radius: float | None = None  # m: join clusters this close into one person (legs); None: off


_TRIG: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _beam_trig(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """cos and sin of the beam angles, cached for the last angle array seen (scans share it)."""
    hit = _TRIG.get("last")
    if hit is None or hit[0] is not angles:
        hit = _TRIG["last"] = (angles, np.cos(angles), np.sin(angles))
    return hit[1], hit[2]


def foreground_points(scan: Scan, prior_map: PriorMap, config: DetectorConfig) -> np.ndarray:
    """Map-frame returns within ``max_range`` that the prior map does not explain ``(K, 2)``."""
    near = scan.ranges <= config.max_range
    r = scan.ranges[near]
    cos, sin = _beam_trig(scan.angles)
    c, s = math.cos(scan.pose[2]), math.sin(scan.pose[2])
    ca, sa = cos[near], sin[near]
    pts = np.stack([scan.pose[0] + r * (ca * c - sa * s), scan.pose[1] + r * (sa * c + ca * s)], axis=1)
    if len(pts) == 0:
        return pts
    return pts[~prior_map.near(pts, config.map_tolerance)]


def cluster(points: np.ndarray, eps: float, closed: bool = True) -> np.ndarray:
    """Cluster label per point of a beam-ordered scan (runs of neighbours closer than ``eps``).

    ``closed``: the scan covers the full circle, so its last and first points are neighbours.
    """
    if len(points) == 0:
        return np.zeros(0, int)
    step = np.diff(points, axis=0)
    labels = np.concatenate([[0], np.cumsum(step[:, 0] ** 2 + step[:, 1] ** 2 > eps * eps)])
    if closed and labels[-1] > 0 and np.sum((points[-1] - points[0]) ** 2) <= eps * eps:
        labels[labels == labels[-1]] = 0
    return labels


def detect(scan: Scan, prior_map: PriorMap, config: DetectorConfig | None = None) -> list[Detection]:
    """Person detections in the map frame for one scan."""
    config = config or DetectorConfig()
    pts = foreground_points(scan, prior_map, config)
    if len(pts) == 0:
        return []
    labels = cluster(pts, config.eps, closed=len(scan.angles) * (scan.angles[1] - scan.angles[0]) > 2 * math.pi - 1e-6)
    k = labels.max() + 1
    count = np.bincount(labels, minlength=k)  # a run merged across the wrap leaves an empty label
    centre = np.stack([np.bincount(labels, pts[:, 0], k), np.bincount(labels, pts[:, 1], k)], axis=1)
    centre /= np.maximum(count, 1)[:, None]
    # extents across and along the line of sight: a body's visible arc spans its
    # full width across the beam and about a radius along it
    away = centre - scan.pose[:2]
    away /= np.maximum(np.sqrt((away * away).sum(1)), 1e-9)[:, None]
    rel = pts - centre[labels]
    u = away[labels]
    along = rel[:, 0] * u[:, 0] + rel[:, 1] * u[:, 1]
    across = rel[:, 1] * u[:, 0] - rel[:, 0] * u[:, 1]
    width, depth = _extent(across, labels, k), _extent(along, labels, k)
    keep = ((count >= config.min_points) & (width >= config.min_width) & (width <= config.max_width)
            & (depth <= config.max_width))
    centre, width, count, away = centre[keep], width[keep], count[keep], away[keep]
    if config.centre_correction:
        centre = centre + (math.pi / 8.0) * width[:, None] * away
    if config.merge_radius is not None and len(centre) > 1:
        centre, width, count = _merge(centre, width, count, config.merge_radius)
    return [Detection(c, float(w), int(n)) for c, w, n in zip(centre, width, count)]


def _merge(centre: np.ndarray, width: np.ndarray, count: np.ndarray, radius: float):
    """Joins clusters within ``radius`` of each other (e.g. two legs): mean centre, overall width."""
    d = np.sqrt(((centre[:, None] - centre[None]) ** 2).sum(-1))
    n, labels = connected_components(csr_matrix(d < radius), directed=False)
    size = np.bincount(labels, minlength=n)
    merged = np.stack([np.bincount(labels, centre[:, 0], n), np.bincount(labels, centre[:, 1], n)], 1) / size[:, None]
    span = np.zeros(n)
    np.maximum.at(span, labels, np.sqrt(((centre - merged[labels]) ** 2).sum(1)) * 2 + width)
    return merged, span, np.bincount(labels, count, n).astype(int)


def _extent(values: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    hi = np.full(k, -np.inf)
    lo = np.full(k, np.inf)
    np.maximum.at(hi, labels, values)
    np.minimum.at(lo, labels, values)
    return hi - lo
