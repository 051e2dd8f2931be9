"""The one-scene fast path computes what the torch generators compute."""

import numpy as np
import pytest
import torch
from threadpoolctl import threadpool_info

from groupnav.predict.batching import make_batch
from groupnav.predict.fast import FastGenerator, _Pool, scene_noise
from groupnav.predict.neural import GeneratorPredictor, build_networks, load_predictor, model_config
from groupnav.predict.weights import WEIGHTS_DIR

VARIANTS = [
    ("sgan", {}),
    ("sgan", {"noise_type": "ped"}),
    ("sgan-p", {}),
    ("navigan", {}),
    ("navigan", {"mix": "sum", "noise_type": "global"}),
    ("group-navigan", {}),
]
SHIPPED = [("sgan", "eth"), ("sgan-p", "zara1"), ("navigan", "univ"), ("group-navigan", "univ")]

pytestmark = pytest.mark.usefixtures("kernel_path")  # compiled and numpy paths (tests/conftest.py)


def scene(n, seed):
    """Walkers 10 m from the origin (float32 rounding of absolute positions matters there),
    a quarter of them standing (undefined headings), random group flags and goals."""
    rng = np.random.default_rng(seed)
    obs = np.cumsum(rng.normal(0, 0.3, size=(n, 8, 2)), axis=1) + rng.uniform(-10, 10, size=(n, 1, 2))
    stand = rng.random(n) < 0.25
    obs[stand] = obs[stand, -1:]
    same = rng.random((n, n)) < 0.3
    return obs, obs[:, -1] + rng.normal(0, 2, size=(n, 2)), same | same.T


def torch_displacements(generator, obs, goals, same, k, seed):
    batch = make_batch(
        obs[None],
        np.ones((1, len(obs)), bool),
        8,
        with_future=False,
        goals=goals[None] if getattr(generator, "uses_goals", False) else None,
        same_group=same[None],
    )
    with torch.inference_mode():
        return generator(batch, k, torch.Generator().manual_seed(seed)).numpy()


def random_generator(model, overrides):
    """Untrained weights doubled, so that many gates saturate and pool features are large."""
    torch.manual_seed(0)
    g = build_networks(model_config(model, overrides))[0].eval()
    with torch.no_grad():
        for p in g.parameters():
            p.mul_(2)
    return g


@pytest.mark.parametrize("model,overrides", VARIANTS)
@pytest.mark.parametrize("n,k", [(1, 1), (2, 20), (7, 1), (31, 1), (31, 20)])
def test_same_displacements_as_the_torch_generator(model, overrides, n, k):
    g = random_generator(model, overrides)
    obs, goals, same = scene(n, seed=n + k)
    expected = torch_displacements(g, obs, goals, same, k, seed=3)
    noise = scene_noise(k, n, g.config.noise_dim, g.config.noise_type, torch.Generator().manual_seed(3))
    got = FastGenerator(g).displacements(obs, noise, goals, same)
    assert got.shape == expected.shape == (k, n, 8, 2)
    np.testing.assert_allclose(got, expected, atol=1e-5, rtol=0)


@pytest.mark.skipif(not WEIGHTS_DIR.is_dir(), reason="shipped weights missing")
@pytest.mark.parametrize("model,split", SHIPPED)
@pytest.mark.parametrize("padded", [True, False])
def test_shipped_models_predict_the_same_positions(model, split, padded):
    """End to end through ``predict``: same rng, same samples; padding with junk ignored;
    group flags from the classifier when not given."""
    fast = load_predictor(model, split)
    reference = GeneratorPredictor(model, fast.generator)
    assert fast.fast is not None and reference.fast is None
    obs, goals, _ = scene(12, seed=1)
    mask = np.ones(12, bool)
    mask[[3, 7]] = not padded
    obs[~mask] = 1e3
    for k in (1, 20):
        a = fast.predict(obs[None], mask[None], 8, k, goals=goals[None], rng=np.random.default_rng(5))
        b = reference.predict(obs[None], mask[None], 8, k, goals=goals[None], rng=np.random.default_rng(5))
        assert a.shape == b.shape == (k, 1, 12, 8, 2)
        np.testing.assert_allclose(a, b, atol=1e-5, rtol=0)
        assert np.all(a[:, 0, ~mask] == 0)


def test_several_scenes_and_unsupported_models_take_the_torch_path():
    g = random_generator("sgan-p", {"pool_every_step": True})
    assert not FastGenerator.supports(g)
    assert GeneratorPredictor("sgan-p", g, fast=True).fast is None
    predictor = GeneratorPredictor("sgan", random_generator("sgan", {}), fast=True)
    obs = np.stack([scene(4, seed=s)[0] for s in (1, 2)])
    mask = np.ones((2, 4), bool)
    a = predictor.predict(obs, mask, 8, 3, rng=np.random.default_rng(0))
    b = GeneratorPredictor("sgan", predictor.generator).predict(obs, mask, 8, 3, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(a, b)


def test_same_result_whatever_the_thread_settings():
    """torch's kernels with one torch thread, numpy's with more; BLAS counts are restored."""
    g = random_generator("group-navigan", {})
    obs, goals, same = scene(31, seed=4)
    noise = scene_noise(20, 31, 8, "ped", torch.Generator().manual_seed(0))
    fast = FastGenerator(g)
    threads = torch.get_num_threads()
    blas_before = [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"]
    try:
        torch.set_num_threads(1)
        one = fast.displacements(obs, noise, goals, same)
        torch.set_num_threads(2)
        two = fast.displacements(obs, noise, goals, same)
    finally:
        torch.set_num_threads(threads)
    np.testing.assert_allclose(one, two, atol=1e-6, rtol=0)
    assert [lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"] == blas_before


@pytest.mark.parametrize("density", [0.02, 0.1, 0.5])
def test_weighted_pool_skips_only_pairs_that_cannot_win(density):
    """Group pooling computes only the pairs of positive weight when they are few; the result
    equals the dense pool with every pair weighted (negative cosines included)."""
    g = random_generator("group-navigan", {})
    pool = _Pool(g.pool)
    rng = np.random.default_rng(0)
    h = rng.normal(size=(31, g.config.encoder_h_dim)).astype(np.float32)
    pos = rng.normal(0, 3, size=(31, 2)).astype(np.float32)
    weight = (rng.uniform(-1, 1, size=(31, 31)) * (rng.random((31, 31)) < density)).astype(np.float32)
    np.fill_diagonal(weight, 1)
    with torch.inference_mode():
        hidden = torch.from_numpy(h)
        pair_i, pair_j = (torch.from_numpy(a.ravel()) for a in np.indices((31, 31)))
        feats = g.pool.pair_features(hidden, torch.from_numpy(pos), pair_i, pair_j).view(31, 31, -1)
        expected = (feats * torch.from_numpy(weight)[:, :, None]).max(dim=1).values.numpy()
    np.testing.assert_allclose(pool(h, pos, weight), expected, atol=1e-5, rtol=0)
