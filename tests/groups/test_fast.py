"""One scene's same-group matrix: the fast path gives the batched API's answer."""

import numpy as np
import pytest

from groupnav.bench.groups import synthetic_scene
from groupnav.groups.api import detect_groups, groups_from_proba, predict_proba, same_group_matrix
from groupnav.groups.fast import connected, pair_proba, scene_same_group
from groupnav.groups.model import default_model
from groupnav.predict.neural import same_group_flags

pytestmark = pytest.mark.usefixtures("kernel_path")  # compiled and numpy paths (tests/conftest.py)


def reference(positions, mask=None, dt=None):
    return same_group_matrix(detect_groups(positions, mask, dt=dt)).astype(bool)


def scenes():
    """Walkers in pairs and triples (many groups), random-walk blobs (every pair inside
    the gate), and the degenerate sizes."""
    for seed in range(60):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(2, 40))
        yield synthetic_scene(rng, n) if seed % 2 else np.cumsum(rng.normal(0, 0.3, size=(n, 8, 2)), axis=1)
    yield np.zeros((0, 8, 2))
    yield synthetic_scene(np.random.default_rng(0), 1)


def test_same_flags_and_probabilities_as_the_batched_api():
    grouped = 0
    for pos in scenes():
        flags = scene_same_group(pos)
        np.testing.assert_array_equal(flags, reference(pos))
        grouped += flags.any()
        if len(pos):
            np.testing.assert_allclose(pair_proba(pos, default_model()), predict_proba(pos), atol=1e-5, rtol=0)
    assert grouped > 20


def test_padding_missing_samples_and_sample_interval():
    pos = synthetic_scene(np.random.default_rng(3), 12)
    mask = np.ones(12, bool)
    mask[[2, 5]] = False
    junk = pos.copy()
    junk[~mask] = 1e3
    np.testing.assert_array_equal(scene_same_group(junk, mask), reference(pos, mask))
    np.testing.assert_array_equal(scene_same_group(pos, dt=10 / 15), reference(pos, dt=10 / 15))
    holes = pos.copy()
    holes[4, :3] = np.nan  # a track that starts late: the batched path handles it
    np.testing.assert_array_equal(scene_same_group(holes), reference(holes))


def test_one_window_flags_come_from_the_fast_path():
    pos = synthetic_scene(np.random.default_rng(5), 20)[None]
    mask = np.ones((1, 20), bool)
    both = same_group_flags(np.concatenate([pos, pos]), np.concatenate([mask, mask]))
    np.testing.assert_array_equal(same_group_flags(pos, mask), both[:1])


@pytest.mark.parametrize("n", [1, 2, 9, 40])
def test_connected_is_same_component(n):
    rng = np.random.default_rng(n)
    adj = rng.random((n, n)) < 1.5 / n
    adj = (adj | adj.T) & ~np.eye(n, dtype=bool)
    p = np.where(adj, 0.9, 0.0)
    np.testing.assert_array_equal(connected(adj), same_group_matrix(groups_from_proba(p)).astype(bool))
