"""The same-group matrix I_ij of one scene, fast: the robot's case of ``detect_groups``.

On the robot the group classifier runs once per plan on one scene (1 + N agents, 8
samples). The batched API pays for its generality there: per-sample masks, scipy's
sparse connected components (0.5 ms whatever the scene), numpy's scalar float32 exp
over pairs × support vectors (1.0 ms for 465 pairs). For a scene whose real agents
are observed at every sample this module computes the same thing with

- the features of the pairs inside the classifier's gate only, by the batched path's
  own ``time_major_features``, or in one compiled loop (``groupnav.kernels``, with numba);
- the RBF SVM compiled likewise, else ``PairClassifier.decision_function`` with torch's
  vectorised exp (2.5 times numpy's) when torch runs on one thread (``groupnav.threads``);
- groups as the transitive closure of the p ≥ threshold graph by boolean matrix
  squaring (log2 N products of N × N matrices), which is "same connected component".

Scenes with a missing sample take the batched path.
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np
from scipy.special import expit

from groupnav.core import jit
from groupnav.groups import kernels
from groupnav.groups.api import DEFAULT_THRESHOLD, detect_groups, same_group_matrix
from groupnav.groups.features import N_FEATURES, agent_velocities, time_major_features
from groupnav.groups.model import PairClassifier, default_model
from groupnav.threads import exp_, one_blas_thread


def _exp(x: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``decision_function``'s ``exp(arg, out=arg)``, torch's vectorised kernel where it stays on one thread."""
    return exp_(out)


@lru_cache(maxsize=64)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(n, 1)


def pair_proba(positions: np.ndarray, model: PairClassifier, dt: float | None = None) -> np.ndarray:
    """p(same group) (P, P) of P agents observed at every sample, (P, T, 2); as
    ``predict_proba`` (the features to float64 rounding, the kernel sums to float32 rounding)."""
    config = model.feature_config if dt is None else replace(model.feature_config, dt=dt)
    positions = np.ascontiguousarray(positions, dtype=float)  # both paths in float64
    p, n_t = positions.shape[:2]
    rows, cols = _pairs(p)
    last = positions[:, -1]
    inside = np.hypot(last[cols, 0] - last[rows, 0], last[cols, 1] - last[rows, 1]) <= model.gate_distance
    rows, cols = rows[inside], cols[inside]
    proba = np.zeros((p, p))
    if not len(rows):
        return proba
    compiled = jit.AVAILABLE and model.kernel == "rbf"
    vel = agent_velocities(positions, np.ones((p, n_t), bool), config.dt)
    if compiled:
        feats = np.empty((len(rows), N_FEATURES))
        kernels.pair_features(positions, vel, rows, cols, config.dt, config.heading_speed, feats)
    else:
        pos_t, vel_t = positions.transpose(2, 1, 0), vel.transpose(2, 1, 0)  # (2, T, P): time-major
        dx, dy = pos_t[:, :, cols] - pos_t[:, :, rows]
        (ax, ay), (bx, by) = vel_t[:, :, rows], vel_t[:, :, cols]
        feats = time_major_features(dx, dy, ax, ay, bx, by, np.ones(dx.shape, bool), config)
    scored = feats[:, 0] <= model.gate_distance  # the classifier's own gate, as predict_proba applies it
    p_pairs = np.zeros(len(rows))
    if scored.any():
        if compiled:
            decision = np.empty(int(scored.sum()), np.float32)
            kernels.rbf_decision(
                feats[scored], model.mean, model.scale, model._sv_t32, model._dual32, model.gamma, decision
            )
            decision = decision.astype(float) + model.intercept
        else:
            decision = model.decision_function(feats[scored], exp=_exp)
        p_pairs[scored] = expit(model.platt_a * decision + model.platt_b)
    proba[rows, cols] = p_pairs
    proba[cols, rows] = p_pairs
    return proba


def connected(adjacency: np.ndarray) -> np.ndarray:
    """(P, P) bool: i ≠ j joined by a path of ``adjacency`` (symmetric bool) edges."""
    p = len(adjacency)
    eye = np.eye(p, dtype=bool)
    reach = adjacency | eye
    if reach.sum() > p:
        r = reach.astype(np.float32)  # path counts stay below 2**24: exact
        while True:  # each squaring doubles the path length covered: at most log2(P) rounds
            nxt = (r @ r) > 0
            if np.array_equal(nxt, reach):
                break
            reach = nxt
            r = nxt.astype(np.float32)
    return reach & ~eye


def scene_same_group(
    positions: np.ndarray,
    mask: np.ndarray | None = None,
    dt: float | None = None,
    model: PairClassifier | None = None,
    threshold: float = DEFAULT_THRESHOLD,
) -> np.ndarray:
    """I_ij (N, N) bool of one scene (N, T, 2) with real agents ``mask`` (N,): the same as
    ``same_group_matrix(detect_groups(positions, mask, threshold, model, dt))``."""
    model = model or default_model()
    positions = np.asarray(positions, dtype=float)
    agents = np.ones(len(positions), bool) if mask is None else np.asarray(mask, bool)
    real = positions[agents]
    if not np.isfinite(real).all():
        return same_group_matrix(detect_groups(positions, mask, threshold, model, dt)).astype(bool)
    out = np.zeros((len(positions),) * 2, bool)
    idx = np.flatnonzero(agents)
    with one_blas_thread():
        out[np.ix_(idx, idx)] = connected(pair_proba(real, model, dt) >= threshold)
    return out
