"""SPENCER's pairwise group classifier (Linder & Arras lineage), reproduced from its closed form.

Kept as the published baseline, quirks included: it reads the current filtered
velocity of each track and sets the heading of a track slower than 0.1 m/s to 0
(world-frame dependent); ``groupnav.groups.features`` handles slow walkers soundly.
"""

from __future__ import annotations

import numpy as np

SLOW_SPEED = 0.1  # m/s: heading set to 0 below this
GATE_DISTANCE = 3.0  # m
GATE_SPEED = 1.0  # m/s
GATE_HEADING = np.pi / 4  # rad
GATED_PROBABILITY = 0.1
WEIGHTS = (3.0377, -1.8755, -0.5597, -0.9134)  # bias, d, |Δv|, |Δθ| of the linear ν-SVM
PLATT = (1.5532, 0.0124)  # p = 1 / (1 + exp(−a f − b))


def spencer_features(pi: np.ndarray, vi: np.ndarray, pj: np.ndarray, vj: np.ndarray) -> np.ndarray:
    """(..., 3): distance, |Δspeed|, |Δheading| from positions and velocities (..., 2)."""
    si, sj = np.hypot(vi[..., 0], vi[..., 1]), np.hypot(vj[..., 0], vj[..., 1])
    ti = np.where(si < SLOW_SPEED, 0.0, np.arctan2(vi[..., 1], vi[..., 0]))
    tj = np.where(sj < SLOW_SPEED, 0.0, np.arctan2(vj[..., 1], vj[..., 0]))
    dtheta = np.abs((ti - tj + np.pi) % (2 * np.pi) - np.pi)
    d = np.hypot(pj[..., 0] - pi[..., 0], pj[..., 1] - pi[..., 1])
    return np.stack([d, np.abs(si - sj), dtheta], axis=-1)


def spencer_proba(features: np.ndarray) -> np.ndarray:
    """Probability of the same group from ``spencer_features`` output, gates applied."""
    d, dv, dth = features[..., 0], features[..., 1], features[..., 2]
    f = WEIGHTS[0] + WEIGHTS[1] * d + WEIGHTS[2] * dv + WEIGHTS[3] * dth
    p = 1.0 / (1.0 + np.exp(-PLATT[0] * f - PLATT[1]))
    gated = (d > GATE_DISTANCE) | (dv > GATE_SPEED) | (dth > GATE_HEADING)
    return np.where(gated, GATED_PROBABILITY, p)
