"""Flat agent batches for the neural predictors.

LSTMs run over the real agents only (no padding), concatenated across windows;
interactions run over the list of (i, j) pairs of agents in the same window,
built once per batch. Padding therefore never reaches a real agent, and no
Python loop runs over windows or agents.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import overload

import numpy as np
import torch

from groupnav.data.windows import ragged_arange


@dataclass
class AgentBatch:
    """Real agents of a batch of windows, on one device.

    ``obs`` (P, obs_len, 2) absolute positions; ``obs_rel`` displacements with
    ``obs_rel[:, 0] = 0``; ``future`` / ``future_rel`` likewise when known;
    ``scene`` (P,) window index in the batch; ``pair_i``, ``pair_j`` (Q,) the
    ordered pairs of agents sharing a window, self-pairs included (as Social GAN).
    """

    obs: torch.Tensor
    obs_rel: torch.Tensor
    scene: torch.Tensor
    pair_i: torch.Tensor
    pair_j: torch.Tensor
    num_scenes: int
    future: torch.Tensor | None = None
    future_rel: torch.Tensor | None = None
    goals: torch.Tensor | None = None  # (P, 2) absolute goal positions
    pair_same_group: torch.Tensor | None = None  # (Q,) bool, i and j in the same social group

    @property
    def num_agents(self) -> int:
        return int(self.obs.shape[0])

    def repeat(self, k: int) -> AgentBatch:
        """The batch stacked k times, as k independent copies (for batched samples)."""
        p, b = self.num_agents, self.num_scenes
        offsets = torch.arange(k, device=self.obs.device)

        @overload
        def rep(x: torch.Tensor) -> torch.Tensor: ...
        @overload
        def rep(x: torch.Tensor | None) -> torch.Tensor | None: ...
        def rep(x: torch.Tensor | None) -> torch.Tensor | None:
            return None if x is None else x.repeat(k, *([1] * (x.dim() - 1)))

        return AgentBatch(
            obs=rep(self.obs),
            obs_rel=rep(self.obs_rel),
            scene=(self.scene[None] + b * offsets[:, None]).reshape(-1),
            pair_i=(self.pair_i[None] + p * offsets[:, None]).reshape(-1),
            pair_j=(self.pair_j[None] + p * offsets[:, None]).reshape(-1),
            num_scenes=b * k,
            future=rep(self.future),
            future_rel=rep(self.future_rel),
            goals=rep(self.goals),
            pair_same_group=rep(self.pair_same_group),
        )


def displacements(traj: np.ndarray) -> np.ndarray:
    """``rel[t] = p[t] − p[t−1]`` with ``rel[0] = 0`` (the Social GAN input)."""
    rel = np.zeros_like(traj)
    rel[..., 1:, :] = traj[..., 1:, :] - traj[..., :-1, :]
    return rel


def scene_pairs(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All ordered (i, j) pairs, self included, of agents in the same scene.

    Agents are numbered consecutively scene after scene; ``counts`` holds the
    agents per scene.
    """
    first = np.cumsum(counts) - counts
    pairs_per_scene = counts**2
    k = ragged_arange(pairs_per_scene)
    n = np.repeat(counts, pairs_per_scene)
    base = np.repeat(first, pairs_per_scene)
    return base + k // n, base + k % n


def make_batch(
    traj: np.ndarray,
    mask: np.ndarray,
    obs_len: int,
    device: torch.device | str = "cpu",
    with_future: bool = True,
    goals: np.ndarray | None = None,
    same_group: np.ndarray | None = None,
) -> AgentBatch:
    """An ``AgentBatch`` from padded windows: ``traj`` (W, N, T, 2), ``mask`` (W, N),
    optional ``goals`` (W, N, 2) and ``same_group`` (W, N, N) flags.

    ``traj`` may hold only the observation when ``with_future`` is False.
    """
    counts = mask.sum(axis=1)
    keep = counts > 0
    traj, mask, counts = traj[keep], mask[keep], counts[keep]
    flat = traj[mask]  # row-major: scene after scene, slots in order
    scene = np.repeat(np.arange(len(counts)), counts)
    pair_i, pair_j = scene_pairs(counts)
    rel = displacements(flat)
    pair_same = None
    if same_group is not None:
        slot = ragged_arange(counts)
        pair_same = same_group[keep][scene[pair_i], slot[pair_i], slot[pair_j]].astype(bool)

    def t(x: np.ndarray, dtype=torch.float32) -> torch.Tensor:
        return torch.as_tensor(np.ascontiguousarray(x), dtype=dtype, device=device)

    return AgentBatch(
        obs=t(flat[:, :obs_len]),
        obs_rel=t(rel[:, :obs_len]),
        scene=t(scene, torch.long),
        pair_i=t(pair_i, torch.long),
        pair_j=t(pair_j, torch.long),
        num_scenes=len(counts),
        future=t(flat[:, obs_len:]) if with_future else None,
        future_rel=t(rel[:, obs_len:]) if with_future else None,
        goals=None if goals is None else t(goals[keep][mask]),
        pair_same_group=None if pair_same is None else t(pair_same, torch.bool),
    )
