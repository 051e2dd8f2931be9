"""``python -m groupnav.warmup``: compile (and cache on disk) every numba kernel of the
fast paths once, as ``make`` does at install: numba compiles at first call, 10–20 s on a
2-core machine, which would otherwise fall on the robot's first plan."""

from __future__ import annotations

import numpy as np

from groupnav.core import jit


def warm_up() -> None:
    """Run the one-scene fast paths once on a small random scene."""
    import torch

    from groupnav.groups.fast import scene_same_group
    from groupnav.perception.types import PriorMap
    from groupnav.planning import kernels as planning_kernels
    from groupnav.planning.spacetime import SpaceTimeConfig, SpaceTimePlanner
    from groupnav.predict.neural import GeneratorPredictor, build_networks, model_config

    rng = np.random.default_rng(0)
    obs = np.cumsum(rng.normal(0, 0.3, size=(1, 4, 8, 2)), axis=2)
    mask, goals = np.ones((1, 4), bool), obs[:, :, -1] + 1
    scene_same_group(obs[0])
    one = np.zeros(1, np.int64)
    planning_kernels.timed_block_counts(
        one, np.zeros(1, np.uint8), one, np.zeros(1), np.ones(1), np.ones(1, bool), one.copy()
    )
    SpaceTimePlanner(PriorMap(np.zeros((0, 2, 2))), 0.3, SpaceTimeConfig(horizon=0.5)).search(
        np.zeros(2), np.ones(2), rng.normal(size=(2, 2)), rng.normal(size=(2, 2))
    )
    for model in ("sgan-p", "group-navigan", "navigan"):
        torch.manual_seed(0)
        predictor = GeneratorPredictor(model, build_networks(model_config(model))[0], fast=True)
        predictor.predict(obs, mask, 8, 1, goals=goals, rng=rng)


if __name__ == "__main__":
    if jit.AVAILABLE:
        warm_up()
