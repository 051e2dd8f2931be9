"""Evaluation protocols for the pair classifiers on the five labelled sequences.

``loso``: train on four sequences, test on the fifth. ``temporal``: inside each sequence,
train on pair-frames whose window ends in the first half of the samples (CV folds:
contiguous time blocks), test on the second half. SPENCER needs no training and is
scored on exactly the same test pair-frames.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from groupnav.errors import GroupnavError
from groupnav.groups.data import SPLIT_SEQUENCE, LabelledSequence
from groupnav.groups.metrics import group_correctness, group_mitre, pairwise_prf
from groupnav.groups.model import PairClassifier, split_model
from groupnav.groups.pairs import PairFrames, sequence_pair_frames
from groupnav.groups.spencer import spencer_proba
from groupnav.groups.train import TrainConfig, fit_classifier

PROTOCOLS = ("loso", "temporal")
MODELS = ("spencer", "svm", "shipped")
METRICS = ("pair_frame", "window_pairwise", "group_mitre", "correctness_1", "correctness_2_3")


@dataclass(frozen=True)
class EvalConfig:
    """threshold: p at or above which a pair is linked; time_blocks: CV folds inside the
    training half under ``temporal``."""

    threshold: float = 0.5
    time_blocks: int = 3

    def __post_init__(self) -> None:
        if not 0 <= self.threshold <= 1 or self.time_blocks < 2:
            raise GroupnavError(
                f"groups: threshold must be a probability in [0, 1] and time_blocks at least 2, "
                f"got {self.threshold} and {self.time_blocks}"
            )


def frame_partitions(
    seq: LabelledSequence, pf: PairFrames, linked: np.ndarray, samples: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """True and predicted partitions of every (pedestrian, sample) node at the chosen samples.

    Returns frame-specific label arrays (truth, predicted) and the pedestrian of each node;
    predicted groups are connected components of the linked pair-frames.
    """
    present = seq.present & samples[None, :]
    agent, t = np.nonzero(present)
    node = np.full(present.shape, -1)
    node[agent, t] = np.arange(len(agent))
    n_p = len(seq.ids)
    alone = np.where(seq.group[agent] >= 0, seq.group[agent], seq.group.max(initial=-1) + 1 + agent)
    truth = t.astype(np.int64) * (2 * n_p + 1) + alone
    edge = linked & samples[pf.t]
    a, b = node[pf.i[edge], pf.t[edge]], node[pf.j[edge], pf.t[edge]]
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(len(agent), len(agent)))
    _, predicted = connected_components(graph, directed=False)
    return truth, predicted, agent


def score(seq: LabelledSequence, pf: PairFrames, proba: np.ndarray, samples: np.ndarray, threshold: float) -> dict:
    """All metrics of one sequence's test samples (boolean (T,) mask ``samples``)."""
    test = samples[pf.t]
    linked = proba >= threshold
    truth, predicted, _ = frame_partitions(seq, pf, linked, samples)
    return {
        "pair_frame": pairwise_prf(pf.label[test], linked[test]),
        "window_pairwise": pairwise_prf(pf.label[test & pf.full_window], linked[test & pf.full_window]),
        "group_mitre": group_mitre(truth, predicted),
        "correctness_1": group_correctness(truth, predicted, 1.0),
        "correctness_2_3": group_correctness(truth, predicted, 2.0 / 3.0),
        "counts": {
            "pair_frames": int(test.sum()),
            "positive_pair_frames": int(pf.label[test].sum()),
            "window_pairs": int((test & pf.full_window).sum()),
            "excluded_nan_tracks": seq.excluded.get("nan_tracks", 0),
        },
    }


def _time_blocks(pf: PairFrames, train: np.ndarray, blocks: int) -> list[np.ndarray]:
    t_train = pf.t[train]
    edges = np.quantile(t_train, np.linspace(0, 1, blocks + 1)[1:-1])
    which = np.searchsorted(edges, t_train, side="right")
    return [np.flatnonzero(train)[which == b] for b in range(blocks)]


def evaluate(
    sequences: dict[str, LabelledSequence],
    protocol: str,
    model: str,
    train_config: TrainConfig = TrainConfig(),
    config: EvalConfig = EvalConfig(),
    progress: Callable[[str], None] | None = None,
) -> dict:
    """The issue's JSON: per-sequence metrics and their mean over sequences."""
    if protocol not in PROTOCOLS:
        raise GroupnavError(f"unknown protocol {protocol!r}; valid: {', '.join(PROTOCOLS)}")
    if model not in MODELS:
        raise GroupnavError(f"unknown model {model!r}; valid: {', '.join(MODELS)}")
    if model == "shipped" and protocol != "loso":
        raise GroupnavError("the shipped per-split models are leave-one-sequence-out models: use --protocol loso")
    split_of = {seq: split for split, seq in SPLIT_SEQUENCE.items()}
    pfs = {name: sequence_pair_frames(seq) for name, seq in sequences.items()}
    results, models = {}, {}
    for name, seq in sequences.items():
        pf = pfs[name]
        n_t = seq.positions.shape[1]
        samples = np.ones(n_t, bool) if protocol == "loso" else np.arange(n_t) >= n_t // 2
        if model == "spencer":
            proba = spencer_proba(pf.spencer)
        elif model == "shipped":
            clf = split_model(split_of[name])
            models[name] = clf.meta
            proba = clf.predict_proba(pf.features)
        else:
            if protocol == "loso":
                parts = [pfs[k] for k in sequences if k != name]
                X, y = [p.features for p in parts], [p.label for p in parts]
            else:
                blocks = _time_blocks(pf, ~samples[pf.t], config.time_blocks)
                X, y = [pf.features[b] for b in blocks], [pf.label[b] for b in blocks]
            clf = fit_classifier(X, y, train_config, meta={"test": name, "protocol": protocol})
            models[name] = clf.meta
            proba = clf.predict_proba(pf.features)
        results[name] = score(seq, pf, proba, samples, config.threshold)
        if progress:
            progress(f"{name}: pair-frame F1 {results[name]['pair_frame']['f1']:.3f}")
    mean = {
        metric: {k: float(np.mean([results[n][metric][k] for n in results])) for k in ("precision", "recall", "f1")}
        for metric in METRICS
    }
    out = {"protocol": protocol, "model": model, "threshold": config.threshold, "sequences": results, "mean": mean}
    if models:
        out["training"] = models
    return out


def predicted_fraction(seq: LabelledSequence, proba: np.ndarray, pf: PairFrames, threshold: float) -> float:
    """Share of pedestrians in a predicted group in at least half of their samples."""
    samples = np.ones(seq.positions.shape[1], bool)
    _, predicted, agent = frame_partitions(seq, pf, proba >= threshold, samples)
    _, inverse, counts = np.unique(predicted, return_inverse=True, return_counts=True)
    in_group = counts[inverse] >= 2
    share = np.bincount(agent, weights=in_group, minlength=len(seq.ids)) / np.maximum(
        np.bincount(agent, minlength=len(seq.ids)), 1
    )
    return float(np.mean(share >= 0.5))


def statistics(sequences: dict[str, LabelledSequence], model: PairClassifier | None, threshold: float = 0.5) -> dict:
    """Labelled and predicted group fractions per sequence (``model`` None: SPENCER)."""
    out = {}
    for name, seq in sequences.items():
        pf = sequence_pair_frames(seq)
        proba = spencer_proba(pf.spencer) if model is None else model.predict_proba(pf.features)
        out[name] = {
            "labelled_fraction": seq.labelled_fraction(),
            "predicted_fraction": predicted_fraction(seq, proba, pf, threshold),
            "pedestrians": len(seq.ids),
            "excluded_nan_tracks": seq.excluded.get("nan_tracks", 0),
        }
    return out
