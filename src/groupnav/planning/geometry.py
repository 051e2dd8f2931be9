"""Geometry shared by the planners."""

from __future__ import annotations

import numpy as np

from groupnav.data.windows import ragged_arange


def points_along(a: np.ndarray, b: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points every ``spacing`` or closer along segments a–b (S, 2), both ends included; with
    each point's segment index and its fraction of the way from a to b."""
    n = np.ceil(np.linalg.norm(b - a, axis=1) / spacing).astype(np.int64) + 1
    seg = np.repeat(np.arange(len(a)), n)
    w = ragged_arange(n) / np.maximum(n[seg] - 1, 1)
    return a[seg] + w[:, None] * (b[seg] - a[seg]), seg, w
