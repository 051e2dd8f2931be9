"""Coherent-motion features of pedestrian pairs over an observation window.

All functions broadcast over leading axes, so one call covers every pair of every
window. Inputs are positions (..., T, 2) sampled ``dt`` apart with a validity mask
(..., T); velocities come from finite differences inside the window only, so live
tracks and Social GAN windows are treated alike.

Heading of a slow walker is noise (a standing person's velocity points anywhere), and
SPENCER's θ = 0 for slow tracks makes the feature depend on the world frame. Here the
heading difference is ``ω · (1 − cos Δθ)`` with ``ω = s² / (s² + s0²)`` of the slower
walker's speed ``s`` (s0 = ``FeatureConfig.heading_speed``): it fades to 0 for standing
pairs, whose similarity is carried by the velocity-difference and speed features instead.
Absolute speeds are deliberately not features: they describe the scene (students03
walks at half ETH's pace) more than the pair, and made leave-one-out results worse.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

FEATURE_NAMES = (
    "distance",  # m, at the last common sample (SPENCER)
    "speed_diff",  # |Δspeed| m/s, last common sample (SPENCER)
    "heading_diff",  # speed-weighted 1 − cos Δheading, last common sample (SPENCER, made sound)
    "distance_mean",  # m, over the window
    "distance_trend",  # m/s, least-squares slope of the distance
    "speed_diff_mean",  # m/s
    "velocity_diff_mean",  # ‖v_i − v_j‖ m/s: well defined for standing walkers
    "heading_diff_mean",  # speed-weighted 1 − cos Δheading
    "velocity_corr",  # Σ v_i·v_j / sqrt(Σ|v_i|² Σ|v_j|² + s0⁴), in (−1, 1)
    "side_by_side",  # speed-weighted |sin| of the offset against the common walking direction
    "distance_std",  # m: group members keep their spacing, passers-by do not
    "common_share",  # share of window samples where both are observed
)
N_FEATURES = len(FEATURE_NAMES)


@dataclass(frozen=True)
class FeatureConfig:
    """dt: seconds between samples (0.4 for ETH/UCY); heading_speed: s0 in m/s below which
    headings lose weight (0.3: slow shuffling still counts half at 0.3 m/s)."""

    dt: float = 0.4
    heading_speed: float = 0.3


def agent_velocities(positions: np.ndarray, valid: np.ndarray, dt: float) -> np.ndarray:
    """(..., T, 2) finite-difference velocities: central where both neighbours are valid,
    one-sided at the ends of the valid stretch, zero for an isolated sample."""
    if positions.shape[-2] > 1 and valid.all():  # every sample valid (a robot's scene): the same, directly
        step = (positions[..., 1:, :] - positions[..., :-1, :]) / dt
        vel = np.empty(np.broadcast_shapes(positions.shape, valid.shape + (2,)))
        vel[..., 0, :], vel[..., -1, :] = step[..., 0, :], step[..., -1, :]
        vel[..., 1:-1, :] = (step[..., :-1, :] + step[..., 1:, :]) / 2.0
        return vel
    pos = np.where(valid[..., None], positions, 0.0)
    step = (pos[..., 1:, :] - pos[..., :-1, :]) / dt
    ok = valid[..., 1:] & valid[..., :-1]
    back = np.zeros_like(pos)
    fwd = np.zeros_like(pos)
    nb = np.zeros(valid.shape)
    nf = np.zeros(valid.shape)
    back[..., 1:, :] = np.where(ok[..., None], step, 0.0)
    fwd[..., :-1, :] = back[..., 1:, :]
    nb[..., 1:] = ok
    nf[..., :-1] = ok
    return (back + fwd) / np.maximum(nb + nf, 1.0)[..., None]


def pair_features(
    pi: np.ndarray,
    vi: np.ndarray,
    mi: np.ndarray,
    pj: np.ndarray,
    vj: np.ndarray,
    mj: np.ndarray,
    config: FeatureConfig = FeatureConfig(),
) -> np.ndarray:
    """(..., N_FEATURES) features of pairs (i, j); positions/velocities (..., T, 2), masks (..., T).

    Averages run over the samples where both are valid; a pair with no common sample
    gets all-zero features (callers mask it out). Symmetric in i and j.
    """
    m = np.moveaxis(mi & mj, -1, 0)

    def comp(a: np.ndarray, k: int) -> np.ndarray:
        return np.where(m, np.moveaxis(a[..., k], -1, 0), 0.0)

    return time_major_features(
        comp(pj, 0) - comp(pi, 0),
        comp(pj, 1) - comp(pi, 1),
        comp(vi, 0),
        comp(vi, 1),
        comp(vj, 0),
        comp(vj, 1),
        m,
        config,
    )


def time_major_features(
    dx: np.ndarray,
    dy: np.ndarray,
    ax: np.ndarray,
    ay: np.ndarray,
    bx: np.ndarray,
    by: np.ndarray,
    m: np.ndarray,
    config: FeatureConfig = FeatureConfig(),
) -> np.ndarray:
    """``pair_features`` on time-major (T, ...) arrays: offset (dx, dy) = p_j − p_i, velocities
    (ax, ay) of i and (bx, by) of j, common mask m; values where m is False must be finite.

    This is the hot path of every prediction: time-major reductions over the short time
    axis are plain vector adds, and cos Δθ replaces an arctangent.
    """
    n_t = m.shape[0]
    count = m.sum(0)
    w = m * (1.0 / np.maximum(count, 1))
    s0sq = config.heading_speed**2

    # Per-sample quantities written into one block so that a single einsum averages them.
    q = np.empty((9,) + m.shape)
    dist, dspeed, dvel, heading, side, dot, si2, sj2, tt = q
    np.sqrt(dx * dx + dy * dy, out=dist)
    np.add(ax * ax, ay * ay, out=si2)
    np.add(bx * bx, by * by, out=sj2)
    si, sj = np.sqrt(si2), np.sqrt(sj2)
    np.abs(si - sj, out=dspeed)
    smin_sq = np.minimum(si2, sj2)
    np.add(ax * bx, ay * by, out=dot)
    np.multiply(smin_sq / (smin_sq + s0sq), 1.0 - dot / np.maximum(si * sj, 1e-12), out=heading)
    ex, ey = ax - bx, ay - by
    np.sqrt(ex * ex + ey * ey, out=dvel)
    wx, wy = ax + bx, ay + by
    walk_sq = wx * wx + wy * wy
    np.multiply(
        walk_sq / (walk_sq + 4 * s0sq), np.abs(dx * wy - dy * wx) / np.maximum(dist * np.sqrt(walk_sq), 1e-9), out=side
    )
    tt[...] = (np.arange(n_t) * config.dt).reshape((n_t,) + (1,) * (m.ndim - 1))
    means = np.einsum("qt...,t...->q...", q, w)
    mean_d, mean_t = means[0], means[8]

    centred = np.empty((2,) + m.shape)
    np.subtract(dist, mean_d, out=centred[0])
    np.subtract(tt, mean_t, out=centred[1])
    dc, tc = centred
    second = np.einsum("qt...,t...->q...", centred * np.stack([dc, tc]), w)  # var_d, var_t
    cov = np.einsum("t...,t...->...", dc * tc, w)
    var_t = second[1]
    trend = cov / np.where(var_t > 0, var_t, np.inf)
    corr = means[5] / np.sqrt(means[6] * means[7] + s0sq * s0sq)

    if m[-1].all():
        at_last = [dist[-1], dspeed[-1], heading[-1]]
    else:
        last = (n_t - 1 - np.argmax(m[::-1], axis=0))[None]
        at_last = [np.take_along_axis(a, last, axis=0)[0] * m.any(0) for a in (dist, dspeed, heading)]
    return np.stack(
        [
            *at_last,
            mean_d,
            trend,
            means[1],
            means[2],
            means[3],
            corr,
            means[4],
            np.sqrt(second[0]),
            count / n_t,
        ],
        axis=-1,
    )


@lru_cache(maxsize=64)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(n, 1)


def windows_pair_features(
    positions: np.ndarray,
    valid: np.ndarray,
    config: FeatureConfig = FeatureConfig(),
    max_distance: float = np.inf,
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """Features of the unordered pairs of (..., N, T, 2) windows that share a sample and are
    at most ``max_distance`` apart at their last common sample (the classifier's gate:
    farther pairs are never scored, so their features are not computed).

    Returns ``(features (S, F), selected (..., K) bool, (rows, cols))`` with
    K = N(N−1)/2, ``rows < cols`` the pair indices and S = ``selected.sum()``, the
    features listed in the order of ``np.nonzero(selected)``.
    """
    pos = np.where(valid[..., None], positions, 0.0)
    vel = agent_velocities(pos, valid, config.dt)
    rows, cols = _pairs(positions.shape[-3])

    # Time-major agent block (5, T, ..., N): x, y, vx, vy, valid; two gathers give all pairs.
    block = np.moveaxis(np.concatenate([pos, vel, valid[..., None]], axis=-1), (-1, -2), (0, 1))
    i_side, j_side = np.take(block, rows, axis=-1), np.take(block, cols, axis=-1)
    n_t = block.shape[1]
    m = (i_side[4] * j_side[4]).astype(bool)
    dx, dy = j_side[0] - i_side[0], j_side[1] - i_side[1]
    last = (n_t - 1 - np.argmax(m[::-1], axis=0))[None]
    d_last = np.hypot(np.take_along_axis(dx, last, 0), np.take_along_axis(dy, last, 0))[0]
    selected = m.any(0) & (d_last <= max_distance)
    if np.all(selected):
        pick = (slice(None),) + (Ellipsis,)
        shape = selected.shape + (N_FEATURES,)
    else:
        pick = (slice(None), selected)
        shape = (int(selected.sum()), N_FEATURES)
    m = m[pick]
    feats = time_major_features(
        dx[pick] * m, dy[pick] * m, i_side[2][pick], i_side[3][pick], j_side[2][pick], j_side[3][pick], m, config
    )
    return feats.reshape(shape), selected, (rows, cols)
