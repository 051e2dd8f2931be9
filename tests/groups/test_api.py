import numpy as np
import pytest

from groupnav.errors import GroupnavError
from groupnav.groups import GroupTracker, detect_groups, groups_from_proba, predict_proba, same_group_matrix

T = 8
t = np.arange(T) * 0.4


def scene():
    walk = lambda start, v: np.asarray(start, float) + t[:, None] * np.asarray(v, float)
    return np.stack(
        [
            walk([0, 0], [1.2, 0]),
            walk([0, 0.7], [1.2, 0]),  # a pair side by side
            walk([10, -3], [0, 1.2]),  # loner crossing far away
            walk([-10, 10], [-1.0, 0.2]),  # loner
        ]
    )


def test_probabilities_shape_symmetry_and_groups():
    pos = scene()
    p = predict_proba(pos)
    assert p.shape == (4, 4)
    np.testing.assert_allclose(p, p.T)
    assert np.all(np.diag(p) == 0)
    assert p[0, 1] > 0.5 and p[0, 2] < 0.5 and p[2, 3] < 0.5
    labels = detect_groups(pos)
    assert labels[0] == labels[1] and len(set(labels.tolist())) == 3


def test_batched_with_padding_equals_single():
    pos = scene()
    batch = np.zeros((2, 4, T, 2))
    batch[0] = pos
    batch[1, :2] = pos[:2]
    mask = np.array([[1, 1, 1, 1], [1, 1, 0, 0]], bool)
    p = predict_proba(batch, mask)
    np.testing.assert_allclose(p[0], predict_proba(pos), atol=1e-6)  # float32 kernel sums
    np.testing.assert_allclose(p[1, :2, :2], predict_proba(pos[:2]), atol=1e-6)
    assert np.all(p[1, 2:] == 0) and np.all(p[1, :, 2:] == 0)
    np.testing.assert_array_equal(detect_groups(batch, mask)[1], [0, 0, -1, -1])


def test_groups_from_proba_is_transitive():
    p = np.zeros((4, 4))
    p[0, 1] = p[1, 0] = 0.9
    p[1, 2] = p[2, 1] = 0.6
    np.testing.assert_array_equal(groups_from_proba(p), [0, 0, 0, 1])
    np.testing.assert_array_equal(groups_from_proba(p, threshold=0.7), [0, 0, 1, 2])
    np.testing.assert_array_equal(
        same_group_matrix(np.array([0, 0, 1, -1])), [[0, 1, 0, 0], [1, 0, 0, 0], [0] * 4, [0] * 4]
    )


def test_group_ids_stable_over_time():
    tracker = GroupTracker()
    a = tracker.update(np.array([10, 11, 12, 13, 14]), np.array([0, 0, 1, 1, 2]))
    assert a[0] == a[1] and a[2] == a[3] and a[4] == -1
    # Group {12, 13} gains 14, {10, 11} loses 11 to loneliness: ids follow the members.
    b = tracker.update(np.array([10, 11, 12, 13, 14, 15]), np.array([0, 1, 2, 2, 2, 0]))
    assert b[2] == b[3] == b[4] == a[2]
    assert b[0] == b[5] == a[0] and b[1] == -1
    c = tracker.update(np.array([20, 21]), np.array([0, 0]))
    assert c[0] not in (a[0], a[2])


def test_bad_shapes():
    with pytest.raises(GroupnavError, match="positions must be"):
        predict_proba(np.zeros((4, 8)))
    with pytest.raises(GroupnavError, match="mask must be"):
        predict_proba(np.zeros((4, 8, 2)), mask=np.ones(3, bool))


def test_dt_override_equals_model_with_that_step():
    from dataclasses import replace

    from groupnav.groups import default_model

    pos = scene()
    pos[1] += t[:, None] * [0.3, 0.0]  # the pair drifts apart: speeds matter
    model = default_model()
    np.testing.assert_allclose(predict_proba(pos, dt=0.667), predict_proba(pos, model=replace(model, dt=0.667)))
    assert not np.allclose(predict_proba(pos, dt=0.667), predict_proba(pos))


def test_empty_single_and_missing_agents():
    assert predict_proba(np.zeros((0, T, 2))).shape == (0, 0)
    assert detect_groups(np.zeros((0, T, 2))).shape == (0,)
    np.testing.assert_array_equal(detect_groups(np.zeros((1, T, 2))), [0])
    pos = scene()
    pos[2] = np.nan  # an agent with no observation is treated as padding
    assert np.all(predict_proba(pos)[2] == 0)
    assert detect_groups(pos)[2] == -1
