"""Group-detection metrics on partitions given as label arrays (one label per element).

Partitions of many frames are scored in one call by making labels frame-specific
(elements of different frames never share a label); the sums then micro-average
over frames.
"""

from __future__ import annotations

import numpy as np


def prf(tp: float, fp: float, fn: float) -> dict[str, float]:
    """Precision, recall, F1 from counts (0 where undefined)."""
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"precision": float(precision), "recall": float(recall), "f1": float(f1)}


def pairwise_prf(truth: np.ndarray, predicted: np.ndarray) -> dict[str, float]:
    """Pairwise P/R/F1 of boolean same-group decisions over the same pairs."""
    truth, predicted = np.asarray(truth, bool), np.asarray(predicted, bool)
    return prf(np.sum(truth & predicted), np.sum(~truth & predicted), np.sum(truth & ~predicted))


def _links(labels: np.ndarray, other: np.ndarray) -> tuple[int, int]:
    """MITRE counts for one direction: (Σ_S |S| − |p(S)|, Σ_S |S| − 1) over the sets S of ``labels``."""
    n = len(labels)
    cells = len(np.unique(np.stack([labels, other]), axis=1).T) if n else 0
    return n - cells, n - len(np.unique(labels))


def mitre(truth: np.ndarray, predicted: np.ndarray) -> dict[str, float]:
    """MITRE link-based P/R/F1 (Vilain et al. 1995); singletons contribute nothing."""
    truth, predicted = np.asarray(truth), np.asarray(predicted)
    hit_r, need_r = _links(truth, predicted)
    hit_p, need_p = _links(predicted, truth)
    recall = hit_r / need_r if need_r else 0.0
    precision = hit_p / need_p if need_p else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"precision": float(precision), "recall": float(recall), "f1": float(f1)}


def _singletons(labels: np.ndarray) -> np.ndarray:
    _, inverse, counts = np.unique(labels, return_inverse=True, return_counts=True)
    return counts[inverse] == 1


def group_mitre(truth: np.ndarray, predicted: np.ndarray) -> dict[str, float]:
    """Group-MITRE (Solera et al. 2016): every element that is a singleton in either partition
    gets one virtual partner, joined to it where it is alone and alone elsewhere, so that
    getting loners right (or wrong) counts."""
    truth, predicted = np.asarray(truth), np.asarray(predicted)
    _, truth = np.unique(truth, return_inverse=True)
    _, predicted = np.unique(predicted, return_inverse=True)
    alone_t, alone_p = _singletons(truth), _singletons(predicted)
    virtual = np.flatnonzero(alone_t | alone_p)
    fresh = np.arange(len(virtual))
    truth_v = np.where(alone_t[virtual], truth[virtual], truth.max(initial=-1) + 1 + fresh)
    pred_v = np.where(alone_p[virtual], predicted[virtual], predicted.max(initial=-1) + 1 + fresh)
    return mitre(np.concatenate([truth, truth_v]), np.concatenate([predicted, pred_v]))


def group_correctness(truth: np.ndarray, predicted: np.ndarray, tolerance: float = 1.0) -> dict[str, float]:
    """Groups (2+ members) found at tolerance T (Setti et al. 2015): a true group G counts as
    found by a predicted group Ĝ holding at least ⌈T·|G|⌉ of its members and at most
    |G| − ⌈T·|G|⌉ others. Precision over predicted groups, recall over true groups."""
    truth, predicted = np.asarray(truth), np.asarray(predicted)
    _, t_inv, t_size = np.unique(truth, return_inverse=True, return_counts=True)
    _, p_inv, p_size = np.unique(predicted, return_inverse=True, return_counts=True)
    cells, overlap = np.unique(np.stack([t_inv, p_inv]), axis=1, return_counts=True)
    g, h = cells
    need = np.ceil(tolerance * t_size[g] - 1e-9)
    found = (t_size[g] >= 2) & (p_size[h] >= 2) & (overlap >= need) & (p_size[h] - overlap <= t_size[g] - need)
    n_true, n_pred = int(np.sum(t_size >= 2)), int(np.sum(p_size >= 2))
    tp_true = len(np.unique(g[found]))
    tp_pred = len(np.unique(h[found]))
    precision = tp_pred / n_pred if n_pred else 0.0
    recall = tp_true / n_true if n_true else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"precision": float(precision), "recall": float(recall), "f1": float(f1)}
