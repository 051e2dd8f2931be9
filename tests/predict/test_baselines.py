import numpy as np
import pytest

from groupnav.errors import GroupnavError
from groupnav.predict.baselines import ConstantVelocityPredictor, LinearPredictor, NoisyHeadingCVPredictor
from groupnav.predict.evaluate import evaluate_predictor
from groupnav.predict.registry import build_predictor


def straight_lines(obs_len=8, pred_len=8):
    t = np.arange(obs_len + pred_len, dtype=float)
    velocities = np.array([[0.4, 0.1], [-0.2, 0.3], [0.0, 0.0]])
    starts = np.array([[1.0, 2.0], [5.0, -1.0], [3.0, 3.0]])
    traj = starts[:, None] + t[:, None] * velocities[:, None]  # (3, T, 2)
    return traj[None], obs_len  # one window, three pedestrians


@pytest.mark.parametrize("predictor", [LinearPredictor(), ConstantVelocityPredictor()])
def test_exact_on_straight_lines(predictor):
    traj, obs_len = straight_lines()
    pred = predictor.predict(traj[:, :, :obs_len], np.ones((1, 3), bool), 8, num_samples=2)
    assert pred.shape == (2, 1, 3, 8, 2)
    np.testing.assert_allclose(pred[0], traj[:, :, obs_len:], atol=1e-12)


def test_linear_fits_noise_cv_uses_last_step():
    obs = np.array([[[[0, 0], [1, 0], [2, 0], [3, 1]]]], dtype=float)  # last step jumps sideways
    cv = ConstantVelocityPredictor().predict(obs, np.ones((1, 1), bool), 1)[0, 0, 0, 0]
    np.testing.assert_allclose(cv, [4, 2])
    lin = LinearPredictor().predict(obs, np.ones((1, 1), bool), 1)[0, 0, 0, 0]
    np.testing.assert_allclose(lin, [4.0, 1.0])  # x slope 1; y fit 0.3 t - 0.1 at t = 4


def test_cv_s_is_seeded_and_keeps_speed():
    traj, obs_len = straight_lines()
    obs, mask = traj[:, :, :obs_len], np.ones((1, 3), bool)
    model = NoisyHeadingCVPredictor()
    a = model.predict(obs, mask, 8, 20, rng=np.random.default_rng(3))
    b = model.predict(obs, mask, 8, 20, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    step = np.linalg.norm(a[:, 0, :, 1] - a[:, 0, :, 0], axis=-1)
    np.testing.assert_allclose(
        step, np.broadcast_to(np.linalg.norm([[0.4, 0.1], [-0.2, 0.3], [0, 0]], axis=1), step.shape)
    )
    assert a.std(axis=0).max() > 0.1  # samples do differ
    with pytest.raises(ValueError, match="seeded numpy Generator"):
        model.predict(obs, mask, 8, 20)


def test_evaluate_predictor_on_windows(tmp_path):
    from groupnav.data.windows import load_windows

    rows = [(f, p, p + 0.3 * f / 10, 0.1 * p * f / 10) for f in range(0, 200, 10) for p in (1, 2, 3)]
    path = tmp_path / "lines.txt"
    path.write_text("".join(f"{f}\t{p}\t{x}\t{y}\n" for f, p, x, y in rows))
    windows = load_windows([path])
    sums = evaluate_predictor(ConstantVelocityPredictor(), windows, 20, chunk_windows=2)
    assert sums.peds == 3 * windows.num_windows and windows.num_windows == 5
    assert sums.means()["k1"]["ade"] < 1e-9


def test_unknown_model_lists_valid():
    with pytest.raises(GroupnavError, match="valid: linear, cv, cv-s"):
        build_predictor("sgan-xyz")


def test_cv_s_noise_is_tuned_on_the_windows_it_is_given(tmp_path):
    from groupnav.data.windows import WindowConfig, load_windows
    from groupnav.predict.baselines import tune_heading_noise

    def windows(turn_deg):  # walkers along x that turn by turn_deg once observation ends
        rows = []
        for p in range(4):
            pos, heading = np.array([0.0, 2.0 * p]), 0.0
            for f in range(16):
                if f == 8:
                    heading = np.deg2rad(turn_deg) * (1 if p % 2 else -1)
                pos = pos + 0.5 * np.array([np.cos(heading), np.sin(heading)])
                rows.append(f"{10 * f}\t{p}\t{pos[0]:.4f}\t{pos[1]:.4f}\n")
        path = tmp_path / f"turn{turn_deg}.txt"
        path.write_text("".join(rows))
        return load_windows([path], WindowConfig(obs_len=8, pred_len=8))

    best, scores = tune_heading_noise(windows(0))
    assert best == 2.0 and scores[2.0] < scores[40.0]  # straight walkers: the least noise wins
    best, _ = tune_heading_noise(windows(30))
    assert 15.0 <= best <= 40.0  # a 30° turn needs samples that far out
