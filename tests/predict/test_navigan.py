import numpy as np
import pytest
import torch

from groupnav.predict.batching import make_batch
from groupnav.predict.navigan import group_pool_weights
from groupnav.predict.neural import GeneratorPredictor, build_networks, model_config
from groupnav.predict.training import load_train_config, train


def walkers(headings_deg, speeds, n_obs=8):
    """One window; agent k starts at (k, 0) and walks at heading/speed (per 0.4 s step)."""
    traj = []
    for k, (deg, v) in enumerate(zip(headings_deg, speeds)):
        d = v * np.array([np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))])
        traj.append(np.array([k, 0.0]) + np.arange(n_obs)[:, None] * d)
    return np.array(traj)[None]


def test_group_mask_zeroes_non_members_and_weights_members_by_cos():
    # A, B walk east; C (A's group) walks at 60°; D walks east but is not in the group;
    # E (in the group) stands still: its heading is undefined, so the weight is I alone.
    obs = walkers([0, 0, 60, 0, 0], [0.5, 0.5, 0.5, 0.5, 0.0])
    same = np.zeros((1, 5, 5), bool)
    for i, j in [(0, 1), (0, 2), (1, 2), (0, 4), (1, 4), (2, 4)]:
        same[0, i, j] = same[0, j, i] = True
    batch = make_batch(obs, np.ones((1, 5), bool), 8, with_future=False, same_group=same)
    w = group_pool_weights(batch).reshape(5, 5).numpy()
    expected = np.array(
        [
            [1, 1, 0.5, 0, 1],
            [1, 1, 0.5, 0, 1],
            [0.5, 0.5, 1, 0, 1],
            [0, 0, 0, 1, 0],
            [1, 1, 1, 0, 1],
        ]
    )
    np.testing.assert_allclose(w, expected, atol=1e-6)


def test_group_pooling_equals_explicit_masked_max():
    torch.manual_seed(0)
    g, _ = build_networks(model_config("group-navigan"))
    obs = walkers([0, 0, 60, 0], [0.5, 0.5, 0.5, 0.5])
    same = np.zeros((1, 4, 4), bool)
    same[0, 0, 2] = same[0, 2, 0] = True
    batch = make_batch(obs, np.ones((1, 4), bool), 8, with_future=False, same_group=same)
    h = g.force_encoder(batch.obs_rel)
    pos = batch.obs[:, -1]
    pooled = g.pool(h, pos, batch.pair_i, batch.pair_j, group_pool_weights(batch))
    feats = g.pool.pair_features(h, pos, batch.pair_i, batch.pair_j).reshape(4, 4, -1)
    weights = torch.tensor([[1, 0, 0.5, 0], [0, 1, 0, 0], [0.5, 0, 1, 0], [0, 0, 0, 1]])
    torch.testing.assert_close(pooled, (weights[..., None] * feats).max(dim=1).values)


@pytest.mark.parametrize("model", ["navigan", "group-navigan"])
def test_seeded_samples_and_padding(model):
    torch.manual_seed(0)
    predictor = GeneratorPredictor(model, build_networks(model_config(model))[0])
    rng = np.random.default_rng(0)
    obs = np.cumsum(rng.normal(0, 0.3, size=(2, 4, 8, 2)), axis=2)
    mask = np.array([[True, True, True, False], [True, True, False, False]])
    goals = obs[:, :, -1] + 3.0
    a = predictor.predict(obs, mask, 8, 5, goals=goals, rng=np.random.default_rng(7))
    b = predictor.predict(obs, mask, 8, 5, goals=goals, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    junk = obs.copy()
    junk[~mask] = 1e3
    c = predictor.predict(junk, mask, 8, 5, goals=goals, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a[:, mask], c[:, mask])


def test_moving_the_goal_moves_the_prediction(tiny_root, tmp_path):
    config = load_train_config(
        model="navigan",
        split="eth",
        epochs=25,
        batch_size=8,
        eval_every=50,
        best_k=2,
        val_samples=2,
        lr_g=5e-3,
        adv_weight=0.0,
        threads=1,
    )
    train(config, tmp_path / "run", data_dir=tiny_root, progress=False)
    from groupnav.predict.neural import load_predictor

    predictor = load_predictor("navigan", "eth", tmp_path / "run" / "best.pt")
    obs = walkers([0, 90], [0.4, 0.4])
    mask = np.ones((1, 2), bool)
    base_goal = obs[:, :, -1] + 8 * (obs[:, :, -1] - obs[:, :, -2])
    moved_goal = base_goal + np.array([0.0, 2.0])  # 2 m to the left of where they are headed
    base = predictor.predict(obs, mask, 8, 1, goals=base_goal, rng=np.random.default_rng(0))[0, 0, :, -1]
    moved = predictor.predict(obs, mask, 8, 1, goals=moved_goal, rng=np.random.default_rng(0))[0, 0, :, -1]
    shift = moved - base  # (agents, 2)
    assert np.all(shift[:, 1] > 0.5)  # the endpoints follow the goal by a good part of the 2 m


def test_group_navigan_trains_with_per_file_group_flags(tiny_root, tmp_path):
    from groupnav.data.splits import load_split, true_step_seconds
    from groupnav.predict.neural import windows_same_group

    windows = load_split("eth", "train", data_dir=tiny_root)
    flags = windows_same_group(windows)
    n = windows.mask.shape[1]
    assert flags.shape == (windows.num_windows, n, n) and flags.dtype == bool
    assert (flags == flags.transpose(0, 2, 1)).all() and not flags[:, range(n), range(n)].any()
    assert not flags[~windows.mask].any()
    assert true_step_seconds(tiny_root / "biwi_eth_train.txt") == pytest.approx(10 / 15)
    config = load_train_config(
        model="group-navigan", split="eth", epochs=1, batch_size=8, eval_every=5, best_k=2, val_samples=2, threads=1
    )
    summary = train(config, tmp_path / "gn", data_dir=tiny_root, progress=False)
    assert summary["status"] == "finished" and (tmp_path / "gn" / "best.pt").is_file()
