"""The numba kernels of the one-scene group classifier against numpy (skipped without the [fast] extra)."""

import numpy as np
import pytest

from groupnav.core import jit
from groupnav.groups import kernels
from groupnav.groups.features import N_FEATURES, FeatureConfig, agent_velocities, time_major_features

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason="numba not installed (pip install groupnav[fast])")


def test_pair_features_equal_the_numpy_features():
    rng = np.random.default_rng(1)
    positions = np.cumsum(rng.normal(0, 0.3, size=(9, 8, 2)), axis=1)
    positions[2] = positions[2, :1]  # a standing walker: undefined heading
    rows, cols = np.triu_indices(9, 1)
    config = FeatureConfig()
    vel = agent_velocities(positions, np.ones((9, 8), bool), config.dt)
    pos_t, vel_t = positions.transpose(2, 1, 0), vel.transpose(2, 1, 0)
    dx, dy = pos_t[:, :, cols] - pos_t[:, :, rows]
    expected = time_major_features(dx, dy, *vel_t[:, :, rows], *vel_t[:, :, cols], np.ones(dx.shape, bool), config)
    got = np.empty((len(rows), N_FEATURES))
    kernels.pair_features(positions, vel, rows, cols, config.dt, config.heading_speed, got)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
