import numpy as np
import pytest

from groupnav.groups.metrics import group_correctness, group_mitre, mitre, pairwise_prf


def test_pairwise():
    r = pairwise_prf([1, 1, 0, 0, 1], [1, 0, 1, 0, 1])
    assert r == {"precision": pytest.approx(2 / 3), "recall": pytest.approx(2 / 3), "f1": pytest.approx(2 / 3)}


def test_mitre_hand_computed():
    # truth {a b c} {d e}; predicted {a b} {c d e}
    truth = np.array([0, 0, 0, 1, 1])
    pred = np.array([0, 0, 1, 1, 1])
    r = mitre(truth, pred)
    # recall: ({abc}: 3 - 2) + ({de}: 2 - 1) = 2 of (2 + 1) = 3; precision: ({ab}: 1) + ({cde}: 3 - 2) = 2 of 3
    assert r["recall"] == pytest.approx(2 / 3)
    assert r["precision"] == pytest.approx(2 / 3)


def test_group_mitre_counts_singletons():
    # truth {a b} {c} {d}; predicted {a b c} {d}
    truth = np.array([0, 0, 1, 2])
    pred = np.array([0, 0, 0, 1])
    r = group_mitre(truth, pred)
    # virtual c' (c alone in truth) and d' (alone in both).
    # truth {a b} {c c'} {d d'}: recall links 1 + 1 + 1 = 3; pred splits {c c'} -> 2 cells: hits 1 + 0 + 1 = 2
    # pred {a b c} {c'} {d d'}: precision links 2 + 0 + 1 = 3; truth splits {a b c} -> 2 cells: hits 1 + 0 + 1 = 2
    assert r["recall"] == pytest.approx(2 / 3)
    assert r["precision"] == pytest.approx(2 / 3)
    perfect = group_mitre(np.array([0, 1, 2]), np.array([5, 6, 7]))
    assert perfect == {"precision": 1.0, "recall": 1.0, "f1": 1.0}
    assert mitre(np.array([0, 1, 2]), np.array([5, 6, 7]))["f1"] == 0.0  # plain MITRE ignores loners


def test_group_correctness():
    # truth {a b c} {d e} {f}; predicted {a b} {c} {d e f}
    truth = np.array([0, 0, 0, 1, 1, 2])
    pred = np.array([0, 0, 1, 2, 2, 2])
    exact = group_correctness(truth, pred, 1.0)
    assert exact == {"precision": 0.0, "recall": 0.0, "f1": 0.0}
    loose = group_correctness(truth, pred, 2 / 3)
    # {a b c} found by {a b} (2 of 3, no false member); {d e} needs both and at most 0 extra: not found.
    assert loose["recall"] == pytest.approx(1 / 2)
    assert loose["precision"] == pytest.approx(1 / 2)
