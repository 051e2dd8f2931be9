"""The least-force planner's space-time search on hand-built scenes."""

import numpy as np
import pytest

from groupnav.core.forces import SocialForceParams
from groupnav.errors import GroupnavError
from groupnav.perception.types import PriorMap, Track
from groupnav.planning.spacetime import SpaceTimeConfig, SpaceTimePlanner, robot_force

OPEN = PriorMap(np.zeros((0, 2, 2)))


def walker(pid, position, velocity):
    hist = np.asarray(position, float) + 0.4 * np.arange(-7, 1)[:, None] * np.asarray(velocity, float)
    return Track(pid, 0.0, hist[-1], np.asarray(velocity, float), np.eye(2) * 0.01, hist, 8, 5.0, 0)


def force_integral(planner, path, people_xy, people_v):
    """The plan's own measure of a path (one point per layer): force at each move's middle."""
    c = planner.config
    v = np.diff(path, axis=0) / c.layer
    t = (np.arange(len(v)) + 0.5) * c.layer
    mid = path[:-1] + 0.5 * c.layer * v
    xy = people_xy[None] + t[:, None, None] * people_v[None]
    radius = np.full(len(people_xy), c.people_radius)
    return float(
        robot_force(
            mid, v, xy, np.broadcast_to(people_v, xy.shape), radius, planner.robot_radius, c.margin, SocialForceParams()
        ).sum()
        * c.layer
    )


def test_alone_it_heads_straight_for_the_goal_at_top_speed():
    planner = SpaceTimePlanner(OPEN, 0.3)
    wp = planner.plan(0.0, np.array([0.0, 0.0]), [], np.array([10.0, 0.0]))
    assert wp.source == "least-force" and wp.speed_limit == pytest.approx(1.0)
    np.testing.assert_allclose(wp.position, [1.5, 0.0], atol=1e-9)
    np.testing.assert_allclose(wp.predicted_path[-1], [3.5, 0.0], atol=1e-9)


def test_it_lets_a_crossing_walker_pass_instead_of_cutting_in_front():
    # He crosses the robot's line 2 m ahead in 2 s: going straight at 1 m/s meets him there.
    people_xy, people_v = np.array([[2.0, -2.0]]), np.array([[0.0, 1.0]])
    planner = SpaceTimePlanner(OPEN, 0.3)
    goal = np.array([10.0, 0.0])
    found = planner.search(np.zeros(2), goal, people_xy, people_v)
    straight = np.stack([np.linspace(0.0, 3.5, 8), np.zeros(8)], 1)
    assert force_integral(planner, found.path, people_xy, people_v) < 0.5 * force_integral(
        planner, straight, people_xy, people_v
    )
    # it keeps the margin from his predicted disc at every layer
    t = np.arange(len(found.path)) * planner.config.layer
    gap = np.linalg.norm(found.path - (people_xy + t[:, None] * people_v), axis=1) - 0.3 - 0.3
    assert gap.min() >= planner.config.margin - 0.05
    wp = planner.plan(0.0, np.zeros(2), [walker(1, people_xy[0], people_v[0])], goal)
    assert wp.speed_limit < 1.0  # it holds back while he passes


def test_it_keeps_off_a_wall_between_it_and_the_goal():
    wall = PriorMap(np.array([[[1.5, -1.0], [1.5, 1.0]]]))
    planner = SpaceTimePlanner(wall, 0.3)
    found = planner.search(np.zeros(2), np.array([5.0, 0.0]), np.zeros((0, 2)), np.zeros((0, 2)))
    assert np.isfinite(found.cost)
    assert (wall.distance(found.path[1:]) > 0.3 + planner.config.wall_margin - 1e-9).all()
    assert abs(found.path[-1, 1]) > 0.9  # around the wall's end, not through it


def test_at_the_goal_the_plan_is_to_stay():
    planner = SpaceTimePlanner(OPEN, 0.3)
    found = planner.search(np.array([2.0, 1.0]), np.array([2.1, 1.0]), np.zeros((0, 2)), np.zeros((0, 2)))
    assert found.arrives and found.cost == 0.0 and found.path.shape == (1, 2)


def test_a_nearer_goal_is_reached_within_the_horizon():
    planner = SpaceTimePlanner(OPEN, 0.3)
    found = planner.search(np.zeros(2), np.array([1.9, 0.0]), np.zeros((0, 2)), np.zeros((0, 2)))
    assert found.arrives and np.linalg.norm(found.path[-1] - [1.9, 0.0]) <= 0.3
    assert found.cost == pytest.approx(planner.config.time_weight * planner.config.layer * (len(found.path) - 1))


@pytest.mark.parametrize(
    "bad",
    [
        dict(cell=0.0),
        dict(layer=5.0),
        dict(cell=0.8),
        dict(time_weight=-1.0),
        dict(people_radius=-0.3),
        dict(goal_tolerance=float("nan")),
    ],
)
def test_bad_settings_are_refused_by_name(bad):
    with pytest.raises(GroupnavError, match="spacetime"):
        SpaceTimeConfig(**bad)


def test_the_compiled_layer_computes_the_numpy_one():
    from groupnav.core import jit

    if not jit.AVAILABLE:
        pytest.skip("numba not installed (pip install groupnav[fast])")
    rng = np.random.default_rng(3)
    people_xy, people_v = rng.uniform([0, -3], [6, 3], (9, 2)), rng.normal(0, 0.8, (9, 2))
    wall = PriorMap(np.array([[[2.0, 1.0], [4.0, 1.5]]]))
    plans = [
        SpaceTimePlanner(wall, 0.3, SpaceTimeConfig(), compiled=flag).search(
            np.zeros(2), np.array([8.0, 1.0]), people_xy, people_v, time_left=8.76
        )
        for flag in (True, False)
    ]
    assert plans[0].cost == pytest.approx(plans[1].cost, rel=1e-9)
    np.testing.assert_allclose(plans[0].path, plans[1].path)


def test_the_classifiers_groups_go_with_the_waypoint():
    pair = [walker(1, (4.0, 1.0), (-1.0, 0.0)), walker(2, (4.0, 1.7), (-1.0, 0.0))]
    alone = walker(3, (3.0, -4.0), (0.0, 1.0))
    wp = SpaceTimePlanner(OPEN, 0.3).plan(0.0, np.zeros(2), [*pair, alone], np.array([10.0, 0.0]))
    assert wp.group_pairs.tolist() == [[1, 2]]
    wp = SpaceTimePlanner(OPEN, 0.3, SpaceTimeConfig(groups=False)).plan(0.0, np.zeros(2), pair, np.array([10.0, 0.0]))
    assert wp.group_pairs is None
