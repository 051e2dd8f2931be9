import math

import numpy as np
import pytest

from groupnav.sim.lidar import Lidar, LidarConfig, body_circles

BOX = np.array([[[0, 0], [10, 0]], [[10, 0], [10, 10]], [[10, 10], [0, 10]], [[0, 10], [0, 0]]], float)


def test_default_beams_and_wall_ranges():
    lidar = Lidar(LidarConfig())
    assert len(lidar.angles) == 1440
    r = lidar.cast(np.array([5.0, 5.0]), 0.0, BOX, np.zeros((0, 2)), np.zeros(0))
    a = lidar.angles
    expected = 5.0 / np.maximum(np.abs(np.cos(a)), np.abs(np.sin(a)))
    np.testing.assert_allclose(r, expected, rtol=1e-9)


def test_circle_range_and_occlusion():
    lidar = Lidar(LidarConfig())
    centres = np.array([[7.0, 5.0], [9.0, 5.0]])  # the second stands right behind the first
    r = lidar.cast(np.array([5.0, 5.0]), 0.0, BOX, centres, np.array([0.2, 0.2]))
    front = np.argmin(np.abs(lidar.angles))
    assert r[front] == pytest.approx(1.8)
    hit_second = np.isclose(r, 4.0 - 0.2 / np.cos(lidar.angles), atol=1e-6)
    assert not hit_second.any()


def test_yaw_rotates_the_scan():
    lidar = Lidar(LidarConfig())
    r = lidar.cast(np.array([5.0, 5.0]), math.pi / 2, BOX, np.array([[5.0, 7.0]]), np.array([0.2]))
    assert r[np.argmin(np.abs(lidar.angles))] == pytest.approx(1.8)


def test_range_limit_and_partial_fov():
    lidar = Lidar(LidarConfig(range_max=3.0, fov_deg=180.0, resolution_deg=1.0))
    assert len(lidar.angles) == 180
    r = lidar.cast(np.array([5.0, 5.0]), 0.0, BOX, np.array([[4.0, 5.0]]), np.array([0.2]))
    assert np.isinf(r).all()  # walls 5 m away are out of range; the person stands behind the sensor


def test_legs_are_two_small_circles():
    cfg = LidarConfig(legs=True)
    c, r = body_circles(cfg, np.array([[1.0, 1.0]]), np.array([[1.0, 0.0]]), np.array([0.27]), np.array([0.0]))
    assert c.shape == (2, 2) and np.allclose(r, cfg.leg_radius)
    assert np.linalg.norm(c[0] - c[1]) == pytest.approx(2 * cfg.leg_offset)
