"""The interface every trajectory predictor implements, from baselines to Group-Navi GAN.

Arrays follow ``groupnav.data.windows.Windows``: ``obs`` is (W, N, obs_len, 2)
absolute positions in metres at 0.4 s steps, ``mask`` (W, N) marks real agents
(padding must never influence them), ``goals`` (W, N, 2) are goal positions for
goal-conditioned models. ``predict`` returns (K, W, N, pred_len, 2) absolute
positions; padded slots may hold anything.
"""

from __future__ import annotations

import abc

import numpy as np


class Predictor(abc.ABC):
    name: str = "predictor"
    stochastic: bool = False  # False: every one of the K samples is the same
    uses_goals: bool = False  # True: ``predict`` needs ``goals``
    uses_groups: bool = False  # True: ``predict`` needs ``same_group``, the I_ij of group pooling
    infers_goals: bool = False  # True: goals only where known (NaN elsewhere); it infers the others

    @abc.abstractmethod
    def predict(
        self,
        obs: np.ndarray,
        mask: np.ndarray,
        pred_len: int,
        num_samples: int = 1,
        goals: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
        same_group: np.ndarray | None = None,
    ) -> np.ndarray:
        """K sampled futures for every agent of every window; ``same_group`` (W, N, N) bool
        says who walks in one group (read by the models that ``uses_groups``)."""


def last_velocity(obs: np.ndarray) -> np.ndarray:
    """Last observed displacement per step, (W, N, 2)."""
    return obs[..., -1, :] - obs[..., -2, :]


def constant_velocity_goal(obs: np.ndarray, pred_len: int) -> np.ndarray:
    """Where constant velocity puts each agent at the horizon: the honest goal for data sets."""
    return obs[..., -1, :] + pred_len * last_velocity(obs)
