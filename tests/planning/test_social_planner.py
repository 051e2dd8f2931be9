import numpy as np

from groupnav.perception.types import Track
from groupnav.planning.social import RobotHistory, SocialPlanner, SocialPlannerConfig
from groupnav.predict.baselines import ConstantVelocityPredictor


def track(pid, start, velocity):
    hist = np.asarray(start) + 0.4 * np.arange(-7, 1)[:, None] * np.asarray(velocity)
    return Track(pid, 0.0, hist[-1], np.asarray(velocity, float), np.eye(2) * 0.01, hist, 8, 5.0, 0)


def robot_history(speed=1.0):
    return np.stack([0.4 * speed * np.arange(-7, 1), np.zeros(8)], 1)


def test_heads_for_the_goal_when_nobody_is_near():
    planner = SocialPlanner(ConstantVelocityPredictor())
    far = track(1, (40.0, 0.0), (-1.0, 0.0))
    wp = planner.plan(0.0, robot_history(), [far], np.array([15.0, 0.0]))
    assert wp.source == "goal" and np.allclose(wp.position, [15.0, 0.0])


def test_waypoint_lies_on_the_predicted_path_at_the_set_distance():
    planner = SocialPlanner(ConstantVelocityPredictor(), SocialPlannerConfig(waypoint_distance=2.5))
    wp = planner.plan(0.0, robot_history(speed=0.8), [track(1, (5.0, 3.0), (0.0, -1.0))], np.array([15.0, 0.0]))
    assert wp.source == "predictor"
    np.testing.assert_allclose(wp.position, [2.5, 0.0], atol=1e-9)  # CV keeps the robot on its line
    assert wp.predicted_path.shape == (8, 2)


def test_robot_subgoal_is_within_reach():
    planner = SocialPlanner(ConstantVelocityPredictor())
    np.testing.assert_allclose(planner.robot_subgoal(np.zeros(2), np.array([30.0, 0.0])), [3.2, 0.0])
    np.testing.assert_allclose(planner.robot_subgoal(np.zeros(2), np.array([1.0, 1.0])), [1.0, 1.0])


def test_robot_history_samples_every_0_4_s():
    h = RobotHistory()
    for k in range(50):
        h.add(0.1 * k, np.array([0.1 * k, 0.0]))
    s = h.samples(4.9)
    np.testing.assert_allclose(s[:, 0], 4.9 - 0.4 * np.arange(7, -1, -1), atol=1e-9)


def test_robot_joins_the_group_of_someone_walking_its_way_nearby():
    from groupnav.planning.social import SocialPlannerConfig

    planner = SocialPlanner(ConstantVelocityPredictor(), SocialPlannerConfig(robot_joins_groups=True))
    robot = robot_history(speed=0.8)[None]
    ahead_same_way = track(1, (2.0, 0.5), (1.0, 0.0)).history[None]
    ahead_against = track(2, (2.0, -1.0), (-1.0, 0.0)).history[None]
    far_same_way = track(3, (8.0, 0.0), (1.0, 0.0)).history[None]
    obs = np.concatenate([robot, ahead_same_way, ahead_against, far_same_way])[None]
    flags = planner.group_flags(obs, np.array([15.0, 0.0]))
    assert flags[0].tolist() == [False, True, False, False]
    assert (flags == flags.T).all()
