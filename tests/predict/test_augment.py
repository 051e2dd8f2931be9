"""The recipe ingredients: mirror flips, scaling, random-step goals, random horizons."""

import numpy as np
import pytest

from groupnav.errors import GroupnavError
from groupnav.predict.augment import augment_windows, random_step_goals
from groupnav.predict.training import load_train_config, train


def _windows(rng, w=6, n=4, t=16):
    traj = np.cumsum(rng.normal(0, 0.3, size=(w, n, t, 2)), axis=2) + rng.uniform(-20, 20, size=(w, 1, 1, 2))
    mask = rng.random((w, n)) < 0.8
    mask[:, 0] = True
    return traj, mask


def _pair_distances(traj):
    return np.linalg.norm(traj[:, :, None] - traj[:, None, :], axis=-1)


def test_mirror_keeps_geometry_and_moves_goals_with_the_window():
    rng = np.random.default_rng(0)
    traj, mask = _windows(rng)
    goals = traj[:, :, -1]
    out, out_goals = augment_windows(traj, mask, 8, goals, np.random.default_rng(1), mirror=True)
    np.testing.assert_allclose(_pair_distances(out), _pair_distances(traj), atol=1e-9)
    np.testing.assert_allclose(
        np.linalg.norm(np.diff(out, axis=2), axis=-1), np.linalg.norm(np.diff(traj, axis=2), axis=-1)
    )
    np.testing.assert_allclose(out_goals, out[:, :, -1], atol=1e-9)  # the goal is still the final position
    signs = np.sign(np.diff(out, axis=2)[:, 0, 0] / np.diff(traj, axis=2)[:, 0, 0])  # (W, 2)
    assert set(map(tuple, signs)) > {(1.0, 1.0)}  # some windows flipped, per window


def test_scaling_scales_displacements_about_the_centre():
    rng = np.random.default_rng(0)
    traj, mask = _windows(rng)
    out, _ = augment_windows(traj, mask, 8, None, np.random.default_rng(2), scale=(0.5, 2.0))
    ratio = np.linalg.norm(np.diff(out, axis=2), axis=-1) / np.linalg.norm(np.diff(traj, axis=2), axis=-1)
    per_window = ratio.reshape(len(traj), -1)
    np.testing.assert_allclose(
        per_window, np.broadcast_to(per_window[:, :1], per_window.shape), rtol=1e-9
    )  # one factor per window
    assert 0.5 <= per_window.min() and per_window.max() <= 2.0 and np.ptp(per_window[:, 0]) > 0.1
    last = lambda x: (x[:, :, 7] * mask[..., None]).sum(1) / mask.sum(1)[:, None]
    np.testing.assert_allclose(last(out), last(traj), atol=1e-9)  # the centre stays put
    same, goals = augment_windows(traj, mask, 8, None, np.random.default_rng(2))
    assert same is traj and goals is None  # off: untouched


def test_random_step_goals_are_true_future_positions_in_range():
    rng = np.random.default_rng(0)
    traj, _ = _windows(rng, w=50)
    goals = random_step_goals(traj, 8, (3, 5), np.random.default_rng(3))
    hits = np.stack([np.isclose(goals, traj[:, :, 8 + s - 1]).all(-1) for s in range(1, 9)])  # (step, W, N)
    assert hits.any(axis=0).all()
    assert set(np.flatnonzero(hits.any(axis=(1, 2))) + 1) == {3, 4, 5}


def test_recipe_config_errors():
    with pytest.raises(GroupnavError, match="goal steps"):
        load_train_config(overrides=["train_goal=random-step", "goal_step_min=0"])
    assert load_train_config(overrides=["pred_len=4"]).pred_len == 4  # goal steps only matter for random-step
    with pytest.raises(GroupnavError, match="train horizons"):
        load_train_config(overrides=["train_horizon_min=3", "train_horizon_max=2"])
    with pytest.raises(GroupnavError, match="scales"):
        load_train_config(overrides=["scale_min=0"])
    with pytest.raises(GroupnavError, match="train_goal must be one of"):
        load_train_config(overrides=["train_goal=somewhere"])


def test_original_recipe_trains_and_resumes_exactly(tiny_root, tmp_path):
    import torch

    recipe = dict(
        model="group-navigan",
        split="eth",
        batch_size=8,
        eval_every=10,
        best_k=4,
        val_samples=4,
        threads=1,
        overrides=[
            "train_goal=random-step",
            "train_horizon_min=2",
            "train_horizon_max=4",
            "mirror_flip=true",
            "scale_min=0.8",
            "scale_max=1.25",
        ],
    )
    full = train(load_train_config(epochs=4, **recipe), tmp_path / "full", data_dir=tiny_root, progress=False)
    assert full["status"] == "finished" and np.isfinite(full["best_val"]["scene_min_ade"])
    train(load_train_config(epochs=2, **recipe), tmp_path / "part", data_dir=tiny_root, progress=False)
    train(load_train_config(epochs=4, **recipe), tmp_path / "part", resume=True, data_dir=tiny_root, progress=False)
    a = torch.load(tmp_path / "full" / "last.pt", weights_only=True)["generator"]
    b = torch.load(tmp_path / "part" / "last.pt", weights_only=True)["generator"]
    for key in a:
        torch.testing.assert_close(a[key], b[key])
