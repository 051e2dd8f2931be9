"""Every co-present pair at every sample of a labelled sequence, with its features and label.

A pair-frame (t, i, j) looks back over the ``window`` samples ending at t (causal, as on
the robot); samples before a track starts are masked, so early frames use what exists.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from groupnav.groups.data import LabelledSequence
from groupnav.groups.features import FeatureConfig, agent_velocities, pair_features
from groupnav.groups.spencer import spencer_features

WINDOW = 8  # samples (3.2 s at 0.4 s): the predictor's observation length
_CHUNK = 100_000


@dataclass
class PairFrames:
    """Arrays over K pair-frames: sample ``t``, tracks ``i < j``, ``label`` (same group),
    ``full_window`` (both present in all window samples), window ``features`` (K, F) and
    SPENCER's instantaneous ``spencer`` features (K, 3) from the data's own velocities."""

    t: np.ndarray
    i: np.ndarray
    j: np.ndarray
    label: np.ndarray
    full_window: np.ndarray
    features: np.ndarray
    spencer: np.ndarray


def co_present_pairs(present: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, i, j) of every pair i < j present at the same sample of a (P, T) mask."""
    ts, is_, js = [], [], []
    for t in range(present.shape[1]):
        idx = np.flatnonzero(present[:, t])
        a, b = np.triu_indices(len(idx), 1)
        ts.append(np.full(len(a), t))
        is_.append(idx[a])
        js.append(idx[b])
    return np.concatenate(ts), np.concatenate(is_), np.concatenate(js)


def sequence_pair_frames(
    seq: LabelledSequence, window: int = WINDOW, config: FeatureConfig = FeatureConfig()
) -> PairFrames:
    """All pair-frames of a sequence; features see positions only, as the API does."""
    present = seq.present
    t, i, j = co_present_pairs(present)
    offsets = np.arange(-(window - 1), 1)
    feats = []
    full = []
    for start in range(0, len(t), _CHUNK):
        sl = slice(start, start + _CHUNK)
        tt = t[sl, None] + offsets
        inside = tt >= 0
        tt = np.maximum(tt, 0)
        pi, pj = seq.positions[i[sl, None], tt], seq.positions[j[sl, None], tt]
        mi = present[i[sl, None], tt] & inside
        mj = present[j[sl, None], tt] & inside
        vi, vj = agent_velocities(pi, mi, config.dt), agent_velocities(pj, mj, config.dt)
        feats.append(pair_features(pi, vi, mi, pj, vj, mj, config))
        full.append((mi & mj).all(-1))
    spencer = spencer_features(seq.positions[i, t], seq.velocities[i, t], seq.positions[j, t], seq.velocities[j, t])
    label = (seq.group[i] == seq.group[j]) & (seq.group[i] >= 0)
    return PairFrames(t, i, j, label, np.concatenate(full), np.concatenate(feats), spencer)
