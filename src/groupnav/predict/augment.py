"""Training-time ingredients of the original Navi-GAN recipe and a speed augmentation.

All of them act on padded windows before ``make_batch`` and are drawn from a
``numpy.random.Generator`` seeded by (seed, iteration), so a resumed run sees the same
batches as an uninterrupted one:

- mirror flips: each window reflected across x and/or y at random (the original recipe).
  Distances and heading differences are unchanged, so the same-group flags stay valid;
- geometric scaling about the window's centre by a random factor: displacements scale
  with it, i.e. a different walking speed or sampling step (ETH's test file steps 0.667 s
  where the training files step 0.4 s); inter-agent distances scale too;
- goals at a random future step (the original recipe: 3–8) instead of the final one;
- random horizons (the original recipe: 2–4 steps): the losses see only the first h
  predicted steps, the goal may lie beyond them.
"""

from __future__ import annotations

import numpy as np


def augment_windows(
    traj: np.ndarray,
    mask: np.ndarray,
    obs_len: int,
    goals: np.ndarray | None,
    rng: np.random.Generator,
    mirror: bool = False,
    scale: tuple[float, float] = (1.0, 1.0),
) -> tuple[np.ndarray, np.ndarray | None]:
    """Windows ``traj`` (W, N, T, 2) and ``goals`` (W, N, 2), reflected and scaled per
    window about the mean last-observed position of its real agents (``mask`` (W, N));
    new arrays, the inputs are not changed."""
    w = len(traj)
    factor = np.ones((w, 1, 2))
    if mirror:
        factor *= rng.choice([-1.0, 1.0], size=(w, 1, 2))
    lo, hi = scale
    if hi > lo:  # log-uniform: a factor and its inverse are equally likely
        factor *= np.exp(rng.uniform(np.log(lo), np.log(hi), size=(w, 1, 1)))
    elif lo != 1.0:
        factor *= lo
    if not mirror and lo == hi == 1.0:
        return traj, goals
    last = np.where(mask[..., None], traj[:, :, obs_len - 1], 0.0)
    centre = (last.sum(axis=1) / np.maximum(mask.sum(axis=1), 1)[:, None])[:, None]  # (W, 1, 2)
    out = centre[:, :, None] + factor[:, :, None] * (traj - centre[:, :, None])
    if goals is not None:
        goals = centre + factor * (goals - centre)
    return out, goals


def random_step_goals(traj: np.ndarray, obs_len: int, steps: tuple[int, int], rng: np.random.Generator) -> np.ndarray:
    """(W, N, 2) goals: each agent's true position at a future step drawn uniformly from
    ``steps`` (1-based, inclusive; step 1 is the first predicted position)."""
    w, n = traj.shape[:2]
    step = rng.integers(steps[0], steps[1] + 1, size=(w, n))
    return np.take_along_axis(traj, (obs_len + step - 1)[:, :, None, None], axis=2)[:, :, 0]
