"""Non-learned baselines: Linear, constant velocity (CV) and CV with heading noise (CV-S)."""

from __future__ import annotations

import numpy as np

from groupnav.predict.base import Predictor, last_velocity


def _steps(pred_len: int) -> np.ndarray:
    return np.arange(1, pred_len + 1, dtype=np.float64)[:, None]  # (T, 1)


class LinearPredictor(Predictor):
    """Least-squares line through the observed positions against time, extrapolated."""

    name = "linear"

    def predict(self, obs, mask, pred_len, num_samples=1, goals=None, rng=None, same_group=None):
        obs_len = obs.shape[-2]
        t = np.arange(obs_len, dtype=np.float64)
        t_centred = t - t.mean()
        mean = obs.mean(axis=-2, keepdims=True)  # (W, N, 1, 2)
        slope = np.einsum("t,wntc->wnc", t_centred, obs - mean) / np.sum(t_centred**2)
        future_t = np.arange(obs_len, obs_len + pred_len, dtype=np.float64) - t.mean()
        pred = mean + future_t[:, None] * slope[:, :, None, :]
        return np.broadcast_to(pred, (num_samples, *pred.shape))


class ConstantVelocityPredictor(Predictor):
    """Repeat the last observed displacement (deterministic)."""

    name = "cv"

    def predict(self, obs, mask, pred_len, num_samples=1, goals=None, rng=None, same_group=None):
        pred = obs[:, :, -1:, :] + _steps(pred_len) * last_velocity(obs)[:, :, None, :]
        return np.broadcast_to(pred, (num_samples, *pred.shape))


class NoisyHeadingCVPredictor(Predictor):
    """CV-S: constant velocity with the heading rotated by Gaussian noise, one angle per sample.

    After Schöller et al. (2020): the angle is drawn once per sample and agent and
    held over the horizon; speed is unchanged.
    """

    name = "cv-s"
    stochastic = True

    def __init__(self, heading_std_deg: float = 25.0) -> None:
        self.heading_std = np.deg2rad(heading_std_deg)

    def predict(self, obs, mask, pred_len, num_samples=1, goals=None, rng=None, same_group=None):
        if rng is None:
            raise ValueError("cv-s is stochastic: pass a seeded numpy Generator as rng")
        vel = last_velocity(obs)  # (W, N, 2)
        angle = rng.normal(0.0, self.heading_std, size=(num_samples, *vel.shape[:2]))
        cos, sin = np.cos(angle), np.sin(angle)
        rotated = np.stack([cos * vel[..., 0] - sin * vel[..., 1], sin * vel[..., 0] + cos * vel[..., 1]], axis=-1)
        return obs[None, :, :, -1:, :] + _steps(pred_len) * rotated[:, :, :, None, :]


HEADING_GRID_DEG = (2.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0)


def tune_heading_noise(
    val_windows, num_samples: int = 20, seed: int = 0, grid_deg: tuple[float, ...] = HEADING_GRID_DEG
) -> tuple[float, dict[float, float]]:
    """CV-S's heading noise chosen on validation windows: the grid value (degrees) with the
    lowest best-of-``num_samples`` per-ped ADE, and every value's score (ties: the smaller)."""
    from groupnav.predict.evaluate import evaluate_predictor

    scores = {}
    for deg in grid_deg:
        sums = evaluate_predictor(
            NoisyHeadingCVPredictor(deg), val_windows, num_samples, rng=np.random.default_rng(seed)
        )
        scores[deg] = sums.means()["per_ped"]["ade"]
    return min(scores, key=lambda d: (scores[d], d)), scores
