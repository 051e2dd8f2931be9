import numpy as np
import pytest

from groupnav.groups.features import (
    FEATURE_NAMES,
    FeatureConfig,
    agent_velocities,
    pair_features,
    windows_pair_features,
)

T = 8
DT = 0.4
t = np.arange(T) * DT
F = {name: k for k, name in enumerate(FEATURE_NAMES)}


def features(pi, pj, mi=None, mj=None):
    mi = np.ones(T, bool) if mi is None else mi
    mj = np.ones(T, bool) if mj is None else mj
    vi, vj = agent_velocities(pi, mi, DT), agent_velocities(pj, mj, DT)
    return pair_features(pi, vi, mi, pj, vj, mj)


def walk(start, velocity):
    return np.asarray(start, float) + t[:, None] * np.asarray(velocity, float)


def test_side_by_side():
    f = features(walk([0, 0], [1.2, 0]), walk([0, 0.8], [1.2, 0]))
    assert f[F["distance"]] == pytest.approx(0.8)
    assert f[F["distance_mean"]] == pytest.approx(0.8)
    for name in (
        "speed_diff",
        "heading_diff",
        "distance_trend",
        "velocity_diff_mean",
        "heading_diff_mean",
        "distance_std",
    ):
        assert f[F[name]] == pytest.approx(0.0, abs=1e-9)
    s0 = FeatureConfig().heading_speed
    assert f[F["velocity_corr"]] == pytest.approx(1.2**2 / np.sqrt(1.2**4 + s0**4))
    assert f[F["side_by_side"]] == pytest.approx(1.2**2 / (1.2**2 + s0**2))
    assert f[F["common_share"]] == 1.0


def test_crossing_at_right_angles():
    # i walks +x, j walks +y; they meet at (2.8, 0) at the last sample.
    f = features(walk([0, 0], [1, 0]), walk([2.8, -2.8], [0, 1]))
    s0 = FeatureConfig().heading_speed
    assert f[F["distance"]] == pytest.approx(0.0, abs=1e-9)
    assert f[F["heading_diff"]] == pytest.approx(1 / (1 + s0**2))  # 1 - cos 90° weighted
    assert f[F["speed_diff"]] == pytest.approx(0.0, abs=1e-9)
    assert f[F["velocity_diff_mean"]] == pytest.approx(np.sqrt(2))
    assert f[F["distance_trend"]] < -1.0  # closing in
    assert f[F["velocity_corr"]] == pytest.approx(0.0, abs=1e-9)


def test_one_standing_still():
    f = features(walk([0, 0], [1.0, 0]), walk([3, 1], [0, 0]))
    assert f[F["speed_diff"]] == pytest.approx(1.0)
    assert f[F["heading_diff"]] == 0.0  # heading of a standing walker carries no weight
    assert f[F["heading_diff_mean"]] == 0.0
    assert f[F["velocity_diff_mean"]] == pytest.approx(1.0)
    assert f[F["velocity_corr"]] == 0.0


def test_slow_walkers_heading_is_frame_independent():
    # Two people shuffling at 0.05 m/s in opposite directions: nearly no heading penalty.
    f = features(walk([0, 0], [0.05, 0]), walk([0, 0.7], [-0.05, 0]))
    assert f[F["heading_diff"]] < 0.06


def test_partial_window_uses_common_samples():
    mi = np.ones(T, bool)
    mj = np.r_[np.zeros(5, bool), np.ones(3, bool)]
    pj = np.where(mj[:, None], walk([0, 1.0], [1.0, 0]), np.nan)
    f = features(walk([0, 0], [1.0, 0]), np.nan_to_num(pj), mi, mj)
    assert f[F["common_share"]] == pytest.approx(3 / 8)
    assert f[F["distance_mean"]] == pytest.approx(1.0)
    assert f[F["speed_diff_mean"]] == pytest.approx(0.0, abs=1e-9)


def test_windows_features_match_pairwise_and_rotation_invariance():
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(5, T, 2)).cumsum(1)
    valid = np.ones((5, T), bool)
    feats, ok, (rows, cols) = windows_pair_features(pos, valid)
    assert feats.shape == (10, len(FEATURE_NAMES)) and ok.all()
    k = 3
    np.testing.assert_allclose(feats[k], features(pos[rows[k]], pos[cols[k]]))
    angle = 0.7
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    rotated, _, _ = windows_pair_features(pos @ rot.T + [5.0, -3.0], valid)
    np.testing.assert_allclose(rotated, feats, atol=1e-9)
