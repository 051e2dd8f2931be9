import numpy as np
import pytest

from groupnav.groups.spencer import GATED_PROBABILITY, spencer_features, spencer_proba


def test_half_probability_near_1_6_m():
    d = np.array([1.0, 1.62, 2.5])
    f = np.stack([d, np.zeros(3), np.zeros(3)], axis=1)
    p = spencer_proba(f)
    assert p[0] > 0.5 and p[1] == pytest.approx(0.5, abs=0.01) and p[2] < 0.5


def test_gates_and_slow_heading_zero():
    pi, pj = np.zeros(2), np.array([1.0, 0.0])
    assert (
        spencer_proba(spencer_features(pi, np.array([1.0, 0]), np.array([3.5, 0]), np.array([1.0, 0])))
        == GATED_PROBABILITY
    )
    # A slow track gets heading 0, so a partner walking along +y differs by 90° and is gated.
    f = spencer_features(pi, np.array([0.05, 0.05]), pj, np.array([0.0, 0.3]))
    assert f[2] == pytest.approx(np.pi / 2)
    assert spencer_proba(f) == GATED_PROBABILITY
