import numpy as np
import pytest

from groupnav.eval.prediction import (
    KDE_LOG_DENSITY_FLOOR,
    ErrorSums,
    average_over_splits,
    error_sums,
    kde_log_density,
    kde_nll_sum,
)


def test_scene_min_and_per_ped_differ_on_hand_made_case():
    # One window, two pedestrians, one step; errors per (sample, ped):
    # sample 0: ped A 0, ped B 4 (sum 4); sample 1: ped A 3, ped B 0 (sum 3).
    future = np.zeros((1, 2, 1, 2))
    samples = np.zeros((2, 1, 2, 1, 2))
    samples[0, 0, 1, 0, 0] = 4.0
    samples[1, 0, 0, 0, 1] = 3.0
    m = error_sums(samples, future, np.ones((1, 2), bool)).means()
    assert m["k1"] == {"ade": 2.0, "fde": 2.0}
    assert m["scene_min"] == {"ade": 1.5, "fde": 1.5}  # sample 1 for the whole scene
    assert m["per_ped"] == {"ade": 0.0, "fde": 0.0}  # each ped picks its own sample


def test_ade_averages_steps_fde_takes_last_and_padding_is_ignored():
    future = np.zeros((1, 3, 2, 2))
    samples = np.zeros((1, 1, 3, 2, 2))
    samples[0, 0, 0, :, 0] = [1.0, 3.0]  # ped 0: errors 1 and 3
    samples[0, 0, 2] = 100.0  # padding slot
    sums = error_sums(samples, future, np.array([[True, True, False]]))
    assert sums.peds == 2 and sums.sequences == 1
    assert sums.means()["k1"] == {"ade": 1.0, "fde": 1.5}


def test_scene_min_chooses_ade_and_fde_independently():
    future = np.zeros((1, 1, 2, 2))
    samples = np.zeros((2, 1, 1, 2, 2))
    samples[0, 0, 0, :, 0] = [0.0, 4.0]  # ADE 2, FDE 4
    samples[1, 0, 0, :, 0] = [3.0, 0.0]  # ADE 1.5, FDE 0
    samples[1, 0, 0, 0, 0] = 3.0
    m = error_sums(samples, future, np.ones((1, 1), bool)).means()["scene_min"]
    assert m == {"ade": 1.5, "fde": 0.0}


def test_shape_check_and_average():
    with pytest.raises(ValueError, match="samples must be"):
        error_sums(np.zeros((1, 2, 2, 2)), np.zeros((1, 2, 2, 2)), np.ones((1, 2), bool))
    per_split = {"a": {"k1": {"ade": 1.0, "fde": 2.0}}, "b": {"k1": {"ade": 3.0, "fde": 4.0}}}
    assert average_over_splits(per_split) == {"k1": {"ade": 2.0, "fde": 3.0}}


def test_destination_goal_is_the_end_of_the_whole_track(tmp_path):
    import numpy as np

    from groupnav.data.windows import WindowConfig, load_windows
    from groupnav.predict.evaluate import goals_for

    # pedestrian 1 walks 40 frames along x; pedestrian 2 stands at (0, 5) for 20 frames
    lines = [f"{10 * f} 1 {0.1 * f} 0.0" for f in range(40)] + [f"{10 * f} 2 0.0 5.0" for f in range(20)]
    path = tmp_path / "scene.txt"
    path.write_text("\n".join(lines) + "\n")
    windows = load_windows([path], WindowConfig(obs_len=4, pred_len=4, min_peds=1))
    goals = goals_for(windows, "destination")
    ids = windows.ped_ids[windows.mask]
    np.testing.assert_allclose(goals[windows.mask][ids == 1], [[3.9, 0.0]] * int((ids == 1).sum()))
    np.testing.assert_allclose(goals[windows.mask][ids == 2], [[0.0, 5.0]] * int((ids == 2).sum()))
    assert (goals[~windows.mask] == 0).all()


def test_group_pooling_predictors_get_flags_at_each_files_real_step(tmp_path, monkeypatch):
    import numpy as np

    import groupnav.predict.neural as neural
    from groupnav.data.windows import WindowConfig, load_windows
    from groupnav.predict.evaluate import evaluate_predictor

    # two walkers side by side for 20 frames, in a file named like ETH's (0.667 s steps)
    lines = [f"{10 * f} {p} {0.3 * f} {0.6 * p}" for f in range(20) for p in (1, 2)]
    path = tmp_path / "biwi_eth.txt"
    path.write_text("\n".join(lines) + "\n")
    windows = load_windows([path], WindowConfig(obs_len=4, pred_len=4))
    steps, seen = [], []
    real = neural.same_group_flags
    models = []
    monkeypatch.setattr(
        neural,
        "same_group_flags",
        lambda obs, mask, dt=None, model=None: steps.append(dt) or models.append(model) or real(obs, mask, dt, model),
    )

    class Recorder:
        name, stochastic, uses_groups = "recorder", False, True

        def predict(self, obs, mask, pred_len, num_samples=1, goals=None, rng=None, same_group=None):
            seen.append(same_group)
            return np.repeat(obs[None, :, :, -1:], pred_len, axis=3)

    evaluate_predictor(Recorder(), windows, num_samples=1)
    assert seen[0] is not None and seen[0].shape == (windows.num_windows, 2, 2)
    assert steps and all(abs(dt - 10 / 15) < 1e-9 for dt in steps)
    from groupnav.groups.model import split_model

    evaluate_predictor(Recorder(), windows, num_samples=1, group_model=split_model("eth"))
    assert models[0] is None and models[-1] is split_model("eth")  # default: the all-five model; else the one given


def test_errors_over_no_pedestrian_are_undefined_not_zero():
    assert all(np.isnan(v) for r in ErrorSums().means().values() for v in r.values())


def test_kde_log_density_is_scipys_gaussian_kde():
    from scipy.stats import gaussian_kde

    rng = np.random.default_rng(0)
    samples = rng.normal(size=(20, 3, 2)) * [0.5, 0.2] + [1.0, -2.0]  # K = 20 at 3 points
    truth = rng.normal(size=(3, 2))
    ours = kde_log_density(samples, truth, variance_floor=0.0)
    ref = [gaussian_kde(samples[:, i].T).logpdf(truth[i])[0] for i in range(3)]  # Scott's rule
    np.testing.assert_allclose(ours, ref, rtol=1e-10)


def test_kde_log_density_analytic_cross():
    # four samples at (±a, 0), (0, ±a): covariance (ddof 1) 2a²/3 · I, Scott's factor² 4^(-1/3);
    # at the centre every kernel is at squared Mahalanobis distance a² / h² with h² = 4^(-1/3) · 2a²/3
    a = 0.3
    samples = np.array([[a, 0.0], [-a, 0.0], [0.0, a], [0.0, -a]])
    h2 = 4 ** (-1 / 3) * 2 * a**2 / 3
    expected = -(a**2) / (2 * h2) - np.log(2 * np.pi * h2)
    assert abs(kde_log_density(samples, np.zeros(2), variance_floor=0.0) - expected) < 1e-12


def test_kde_nll_at_the_truth_and_far_away():
    future = np.zeros((1, 2, 3, 2))  # one window, two pedestrians, three steps
    mask = np.array([[True, False]])  # the padded slot is ignored
    rng = np.random.default_rng(1)
    spread = rng.normal(scale=0.1, size=(20, 1, 2, 3, 2))
    near, far = kde_nll_sum(spread, future, mask), kde_nll_sum(spread + 50.0, future, mask)
    assert far == -KDE_LOG_DENSITY_FLOOR  # every step at the floor: 20 nats
    assert near < 0 < far  # a 10 cm cloud around the truth has density > 1 per m²
    collapsed = kde_nll_sum(np.zeros((20, 1, 2, 3, 2)), future, mask)  # all samples on the truth: the variance floor
    assert abs(collapsed - np.log(2 * np.pi * 1e-6)) < 1e-9
    with pytest.raises(ValueError, match="at least 2 samples"):
        kde_log_density(spread[:1], future)


def test_kde_is_summed_over_chunks_for_stochastic_predictors_only(tmp_path):
    from groupnav.data.windows import WindowConfig, load_windows
    from groupnav.predict.baselines import ConstantVelocityPredictor, NoisyHeadingCVPredictor
    from groupnav.predict.evaluate import evaluate_predictor

    lines = [f"{10 * f} {p} {0.4 * f + 0.1 * p * f / 10} {0.7 * p}" for f in range(30) for p in (1, 2, 3)]
    path = tmp_path / "scene.txt"
    path.write_text("\n".join(lines) + "\n")
    windows = load_windows([path], WindowConfig(obs_len=4, pred_len=4))
    assert evaluate_predictor(ConstantVelocityPredictor(), windows, 20, kde=True).kde_nll() is None
    for chunk in (256, 1):  # one chunk or one window at a time: every pedestrian counted once
        sums = evaluate_predictor(
            NoisyHeadingCVPredictor(), windows, 20, rng=np.random.default_rng(0), kde=True, chunk_windows=chunk
        )
        assert sums.kde_peds == sums.peds == windows.mask.sum() and np.isfinite(sums.kde_nll())
    assert evaluate_predictor(NoisyHeadingCVPredictor(), windows, 20, rng=np.random.default_rng(0)).kde_nll() is None
