import numpy as np
import pytest

from groupnav.errors import GroupnavError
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


def _scene(*tracks_):
    robot = robot_history(speed=0.8)[None]
    return np.concatenate([robot] + [t.history[None] for t in tracks_])


def test_follows_a_group_walking_toward_the_goal():
    """The paper's behaviour, on its own model: the robot takes the slot behind a group that
    walks its way, at the group's pace, instead of heading straight for the goal."""
    from groupnav.predict.registry import build_predictor

    planner = SocialPlanner(build_predictor("group-navigan", "univ"))
    group = [track(1, (3.5, 1.2), (0.8, 0.0)), track(2, (3.5, 1.9), (0.8, 0.0))]
    wp = planner.plan(0.0, robot_history(speed=0.8), group, np.array([15.0, 0.0]))
    assert wp.source == "following" and sorted(wp.followed_ids) == [1, 2]
    assert wp.position[1] > 0.4  # drawn towards the group's line (y 1.2-1.9), not the goal's (y 0)
    assert wp.position[0] < 3.5 - 0.5  # and kept behind it
    assert 0.8 < wp.speed_limit < 1.6  # the group's pace (0.8 m/s) plus the gap to its slot closing
    far = SocialPlanner(
        planner.predictor, SocialPlannerConfig(follow_distance=6.0, follow_min_distance=3.0, follow_time_budget=1.6)
    )
    back = far.plan(0.0, robot_history(speed=0.8), group, np.array([15.0, 0.0]))
    assert back.source == "following" and back.speed_limit < 0.8  # the slot is 6 m back, behind the robot
    assert wp.same_group[0, 1:].all() and wp.same_group[1:, 0].all()  # the robot joined the group
    assert wp.group_pairs.tolist() == [[1, 2]]  # the pedestrians' pairs, by track id, without the robot
    nobody = planner.plan(0.0, robot_history(speed=0.8), [track(3, (3.5, 1.2), (-0.8, 0.0))], np.array([15.0, 0.0]))
    assert nobody.source == "predictor" and nobody.speed_limit is None and nobody.followed_ids is None


def test_only_a_group_ahead_walking_the_robots_way_is_followed():
    planner = SocialPlanner(ConstantVelocityPredictor())
    goal = np.array([15.0, 0.0])
    pair = lambda y, vx: [track(1, (4.0, y), (vx, 0.0)), track(2, (4.0, y + 0.7), (vx, 0.0))]  # noqa: E731
    together = np.ones((3, 3), bool)
    members, predictor_goal, slot = planner.followed_group(_scene(*pair(0.5, 1.0)), together, goal)
    assert members.tolist() == [1, 2]
    np.testing.assert_allclose(slot, [4.0 - planner.config.follow_distance, 0.85], atol=1e-9)  # behind the centre
    np.testing.assert_allclose(predictor_goal, slot + [3.2, 0.0], atol=1e-9)  # where the slot is in 3.2 s
    assert planner.followed_group(_scene(*pair(0.5, -1.0)), together, goal) is None  # walking against
    assert planner.followed_group(_scene(*pair(4.0, 1.0)), together, goal) is None  # too far aside
    assert planner.followed_group(_scene(*pair(0.5, 0.1)), together, goal) is None  # standing about
    alone = np.eye(3, dtype=bool)
    assert planner.followed_group(_scene(*pair(0.5, 1.0)), alone, goal) is None  # two walkers, no group


def test_a_group_too_slow_for_the_deadline_is_not_followed():
    """At 0.8 m/s, from the default slot 3 m behind the centre (4 m ahead of the robot), the robot needs
    (11 + 3 − 4) / 0.8 = 12.5 s for the 11 m to the goal: followed with 12.6 s left, not with
    12.4 s, and at any time with no deadline."""
    planner = SocialPlanner(ConstantVelocityPredictor())
    goal = np.array([11.0, 0.0])
    group = _scene(track(1, (4.0, 0.5), (0.8, 0.0)), track(2, (4.0, 1.2), (0.8, 0.0)))
    together = np.ones((3, 3), bool)
    assert planner.followed_group(group, together, goal, time_left=12.6) is not None
    assert planner.followed_group(group, together, goal, time_left=12.4) is None
    assert planner.followed_group(group, together, goal) is not None


def test_with_a_deadline_the_slot_is_as_far_back_as_it_allows():
    """Between follow_min_distance and follow_distance: with t s left the robot can be
    4 + 0.8 t − 11 m behind the centre and still arrive in time."""
    planner = SocialPlanner(
        ConstantVelocityPredictor(), SocialPlannerConfig(follow_distance=6.0, follow_min_distance=3.0)
    )
    goal = np.array([11.0, 0.0])
    group = _scene(track(1, (4.0, 0.5), (0.8, 0.0)), track(2, (4.0, 1.2), (0.8, 0.0)))
    together = np.ones((3, 3), bool)
    slot_at = lambda left: planner.followed_group(group, together, goal, time_left=left)[2]  # noqa: E731
    np.testing.assert_allclose(slot_at(20.0), [4.0 - 6.0, 0.85], atol=1e-9)  # time enough: follow_distance
    np.testing.assert_allclose(slot_at(14.0), [4.0 - 4.2, 0.85], atol=1e-9)
    np.testing.assert_allclose(slot_at(12.5), [4.0 - 3.0, 0.85], atol=1e-9)
    assert planner.followed_group(group, together, goal, time_left=12.4) is None  # not even 3 m behind


def test_the_deadline_is_set_by_the_first_plan():
    """follow_time_budget times the straight-line time at top speed from where it first planned."""
    planner = SocialPlanner(ConstantVelocityPredictor(), SocialPlannerConfig(follow_time_budget=1.5, top_speed=0.5))
    planner.plan(2.0, robot_history(), [track(1, (5.0, 3.0), (0.0, -1.0))], np.array([10.0, 0.0]))
    assert planner.deadline == 2.0 + 1.5 * 10.0 / 0.5
    planner.plan(2.4, robot_history() + [0.4, 0.0], [track(1, (5.0, 3.0), (0.0, -1.0))], np.array([10.0, 0.0]))
    assert planner.deadline == 32.0
    never = SocialPlanner(ConstantVelocityPredictor(), SocialPlannerConfig(follow_time_budget=0.0))
    never.plan(2.0, robot_history(), [track(1, (5.0, 3.0), (0.0, -1.0))], np.array([10.0, 0.0]))
    assert never.deadline == np.inf


def test_bad_following_settings_are_refused_by_name():
    with pytest.raises(GroupnavError, match="top_speed"):
        SocialPlannerConfig(top_speed=0.0)
    with pytest.raises(GroupnavError, match="follow_time_budget"):
        SocialPlannerConfig(follow_time_budget=-1.0)
    with pytest.raises(GroupnavError, match="follow_min_distance"):
        SocialPlannerConfig(follow_distance=3.0, follow_min_distance=4.0)
    with pytest.raises(GroupnavError, match="social.num_samples must be > 0, got 0"):
        SocialPlannerConfig(num_samples=0)
    with pytest.raises(GroupnavError, match="social.follow_distance must be >= 0"):
        SocialPlannerConfig(follow_distance=-3.0)


def test_following_ends_for_a_group_that_will_walk_into_the_slot():
    planner = SocialPlanner(ConstantVelocityPredictor())
    goal = np.array([15.0, 0.0])
    followed = [track(1, (4.0, 0.5), (1.0, 0.0)), track(2, (4.0, 1.2), (1.0, 0.0))]  # slot (1, 0.85)
    oncoming = lambda x, y: [track(3, (x, y), (-1.0, 0.0)), track(4, (x, y + 0.7), (-1.0, 0.0))]  # noqa: E731
    groups = np.zeros((5, 5), bool)
    groups[1:3, 1:3] = groups[3:5, 3:5] = True
    assert planner.followed_group(_scene(*followed, *oncoming(10.0, 0.8)), groups, goal) is None  # 1 m apart at 4 s
    assert planner.followed_group(_scene(*followed, *oncoming(10.0, 3.2)), groups, goal) is not None  # 2.7 m aside
    assert planner.followed_group(_scene(*followed, *oncoming(14.0, 0.8)), groups, goal) is not None  # 5 m at 4 s
    off = SocialPlanner(ConstantVelocityPredictor(), SocialPlannerConfig(yield_distance=0.0))
    assert off.followed_group(_scene(*followed, *oncoming(10.0, 0.8)), groups, goal) is not None


def test_virtual_obstacles_where_people_will_be_and_between_group_members():
    planner = SocialPlanner(
        ConstantVelocityPredictor(), SocialPlannerConfig(predicted_obstacles=True, group_space_obstacles=True)
    )
    steps = 0.4 * np.arange(1, 9)[:, None]
    now = np.array([[0.0, 0.0], [2.0, -1.0], [10.0, 0.0], [0.9, -0.3], [0.9, 0.3]])
    velocity = np.array([[0.0, 0.0], [-1.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    paths = now[:, None] + steps[None] * velocity[:, None]
    flags = np.eye(5, dtype=bool)
    flags[3, 4] = flags[4, 3] = True
    points = planner.virtual_obstacles(now, paths, flags)
    oncoming = points[np.abs(points[:, 1] + 1.0) < 1e-9]
    # the walker passing the robot: from where it could meet the robot (|p| <= t + 1 m from
    # t = 2/3 s, x <= 4/3) to the end of the 1.2 s horizon (x = 0.8); the one 10 m away: nothing
    assert oncoming[:, 0].max() <= 4 / 3 + 1e-9 and oncoming[:, 0].max() > 4 / 3 - 0.1
    assert oncoming[:, 0].min() >= 0.8 - 1e-9 and not (points[:, 0] > 5).any()
    between = points[(np.abs(points[:, 1]) < 0.29) & (points[:, 0] > 0.85) & (points[:, 0] < 0.95)]
    assert len(between) > 0  # the space between the two members now
    assert SocialPlanner(ConstantVelocityPredictor()).virtual_obstacles(now, paths, flags) is None  # off by default
