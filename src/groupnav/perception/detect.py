"""Scan → person detections: prior-map subtraction, clustering, cluster centres with a size filter.

Clustering is DBSCAN with ``min_samples = 1`` (every point a core point), i.e.
the connected components of the ``eps``-neighbourhood graph, computed with a
scipy KD-tree and ``csgraph.connected_components``; small clusters are then
dropped by ``min_points``. This gives the same partition as
``sklearn.cluster.DBSCAN(eps, min_samples=1)`` at a fraction of its per-call
overhead (it runs on every scan at 10 Hz).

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
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from groupnav.perception.types import Detection, PriorMap, Scan


@dataclass(frozen=True)
class DetectorConfig:
    """Detection settings (metres).

    ``map_tolerance``: returns closer than this to the prior map are static.
    ``max_range``: returns beyond it are ignored. ``eps``: clustering radius
    (larger than the beam spacing at ``max_range``, smaller than the gap
    between people walking side by side). A cluster is a person candidate if it
    has at least ``min_points`` returns and a width in [``min_width``, ``max_width``].
    """

    map_tolerance: float = 0.2
    max_range: float = 20.0
    eps: float = 0.15
    min_points: int = 3
    min_width: float = 0.05
    max_width: float = 0.9
    centre_correction: bool = True


def foreground_points(scan: Scan, prior_map: PriorMap, config: DetectorConfig) -> np.ndarray:
    """Map-frame returns within ``max_range`` that the prior map does not explain ``(K, 2)``."""
    near = scan.ranges <= config.max_range
    r = scan.ranges[near]
    a = scan.angles[near] + scan.pose[2]
    pts = np.stack([scan.pose[0] + r * np.cos(a), scan.pose[1] + r * np.sin(a)], axis=1)
    if len(pts) == 0:
        return pts
    return pts[prior_map.distance(pts) > config.map_tolerance]


def cluster(points: np.ndarray, eps: float) -> np.ndarray:
    """Cluster label per point (connected components of the ``eps`` graph)."""
    n = len(points)
    if n == 0:
        return np.zeros(0, int)
    pairs = cKDTree(points).query_pairs(eps, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs), bool), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def detect(scan: Scan, prior_map: PriorMap, config: DetectorConfig | None = None) -> list[Detection]:
    """Person detections in the map frame for one scan."""
    config = config or DetectorConfig()
    pts = foreground_points(scan, prior_map, config)
    if len(pts) == 0:
        return []
    labels = cluster(pts, config.eps)
    k = labels.max() + 1
    count = np.bincount(labels, minlength=k)
    centre = np.stack([np.bincount(labels, pts[:, 0], k), np.bincount(labels, pts[:, 1], k)], axis=1)
    centre /= count[:, None]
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
    return [Detection(c, float(w), int(n)) for c, w, n in zip(centre, width, count)]


def _extent(values: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    hi = np.full(k, -np.inf)
    lo = np.full(k, np.inf)
    np.maximum.at(hi, labels, values)
    np.minimum.at(lo, labels, values)
    return hi - lo
