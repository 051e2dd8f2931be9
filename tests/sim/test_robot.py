import math

import numpy as np
import pytest

from groupnav.core.motion import Command, RobotLimits
from groupnav.sim.robot import Robot, drive_to_goal


def test_limits_clip_speed_acceleration_and_yaw_rate():
    r = Robot(0.0, 0.0, 0.0)
    r.step(Command(5.0, 10.0), 0.1)
    assert r.v == pytest.approx(0.1)  # 1 m/s² for 0.1 s
    assert r.omega == pytest.approx(math.radians(90))
    for _ in range(30):
        r.step(Command(5.0, 0.0), 0.1)
    assert r.v == pytest.approx(1.0)
    r.step(Command(-1.0, 0.0), 0.1)
    assert r.v == pytest.approx(0.9)  # no reversing, decelerates at the limit


def test_arc_integration_is_exact():
    r = Robot(0.0, 0.0, 0.0, RobotLimits(max_accel=100.0))
    r.step(Command(1.0, 0.0), 0.01)
    r.pose[:] = 0.0
    for _ in range(40):
        r.step(Command(1.0, math.pi / 4), 0.1)  # 4 s at pi/4 rad/s: half a circle of radius 4/pi
    assert r.pose[0] == pytest.approx(0.0, abs=1e-9)
    assert r.pose[1] == pytest.approx(2 * 4 / math.pi, abs=1e-9)


def test_drive_to_goal_arrives_and_stops():
    r = Robot(0.0, 0.0, math.pi / 2)
    goal = np.array([5.0, 0.0])
    for _ in range(200):
        r.step(drive_to_goal(r.pose, goal, r.limits), 0.1)
    assert np.linalg.norm(r.position - goal) < 0.3
    assert r.v < 0.05
