"""The numba kernels of the one-scene predictor against numpy (skipped without the [fast] extra)."""

import numpy as np
import pytest
from scipy.special import expit

from groupnav.core import jit
from groupnav.predict import kernels

pytestmark = pytest.mark.skipif(not jit.AVAILABLE, reason="numba not installed (pip install groupnav[fast])")


def test_sigmoid_is_float32_accurate_over_the_whole_range():
    x = np.concatenate([np.linspace(-120, 120, 20001), [-np.inf, np.inf, 0.0]]).astype(np.float32)
    got = x.copy()
    kernels._sigmoid(got, np.empty(x.size, np.int32))
    exact = expit(x.astype(np.float64))
    assert np.all((got >= 0) & (got <= 1))
    # relative accuracy of float32 where the value is a normal float32 (fastmath flushes
    # subnormals, below 1.2e-38, to zero)
    np.testing.assert_allclose(got, exact, rtol=3e-7, atol=2 * np.finfo(np.float32).tiny)


def test_lstm_cell_writes_only_its_rows():
    rng = np.random.default_rng(0)
    d, r = 4, 5
    gates = rng.normal(size=(3 + 4 * d, r)).astype(np.float32)
    c = rng.normal(size=(2 * d, r)).astype(np.float32)
    h = np.full((1 + 2 * d, r), 7.0, np.float32)
    g = gates[3:].astype(np.float64)
    sig = expit(g)
    c_new = sig[d : 2 * d] * c[d:] + sig[:d] * (2 * sig[2 * d : 3 * d] - 1)
    h_new = sig[3 * d :] * np.tanh(c_new)
    c_before = c.copy()
    kernels.lstm_cell(gates, 3, c, d, h, 1 + d, d, False)
    np.testing.assert_allclose(c[d:], c_new, atol=1e-6)
    np.testing.assert_allclose(h[1 + d :], h_new, atol=1e-6)
    np.testing.assert_array_equal(c[:d], c_before[:d])
    assert np.all(h[: 1 + d] == 7.0)


def test_kernels_refuse_shapes_that_do_not_fit():
    gates = np.zeros((16, 5), np.float32)
    with pytest.raises(ValueError, match="row ranges"):
        kernels.lstm_cell(gates, 0, np.zeros((4, 5), np.float32), 1, np.zeros((4, 5), np.float32), 0, 4, False)
    with pytest.raises(ValueError, match="row ranges"):
        kernels.lstm_cell(gates, 0, np.zeros((4, 5), np.float32), 0, np.zeros((4, 6), np.float32), 0, 4, False)


@pytest.mark.parametrize("p,d", [(1, 8), (6, 5), (9, 1)])
def test_pool_net_matches_the_dense_pair_layer(p, d):
    """Short last blocks of pairs and odd output widths (the kernel pairs its outputs)."""
    rng = np.random.default_rng(p + d)
    m = 24
    per_j, a = rng.normal(size=(p, m)).astype(np.float32), rng.normal(size=(2, m)).astype(np.float32)
    pos, w_out = rng.normal(size=(p, 2)).astype(np.float32), rng.normal(size=(m, d)).astype(np.float32)
    b_out = rng.normal(size=d).astype(np.float32)
    proj = pos.astype(np.float64) @ a
    pre = (per_j + proj)[None, :, :] - proj[:, None, :]  # (i, j, hidden)
    expected = np.maximum(np.maximum(pre, 0) @ w_out + b_out, 0).max(axis=1)
    out = np.full((p, d), np.nan, np.float32)
    kernels.pool_net(per_j.copy(), pos, a, np.ascontiguousarray(w_out.T), b_out, out)
    np.testing.assert_allclose(out, expected, rtol=1e-5, atol=1e-5)
