"""Physical sanity of the social-force crowd: no overlaps, cohesive groups, desired speed, determinism."""

from dataclasses import replace

import numpy as np
import pytest

from groupnav.core.forces import SocialForceParams, interaction_terms
from groupnav.core.motion import Command
from groupnav.perception.types import point_segment_distance
from groupnav.sim.scenario import GroupSpec, RobotSpec, Scenario, SpeedDist
from groupnav.sim.world import World

PARKED = RobotSpec(start=(10.0, 0.4), goal=(10.5, 0.4), visible=False)


def _counterflow(duration: float = 60.0, seed: int = 0) -> Scenario:
    return Scenario(
        name="two-groups-counterflow",
        area=(20.0, 4.0),
        robot=PARKED,
        duration=duration,
        seed=seed,
        groups=(
            GroupSpec(size=3, start=(2.0, 2.0), goal=(18.0, 2.0)),
            GroupSpec(size=3, start=(18.0, 2.1), goal=(2.0, 2.1)),
        ),
    )


def _run(world: World):
    while not world.done:
        world.step(Command(0.0, 0.0))
        yield world.ground_truth()


def test_counterflow_groups_never_overlap_and_stay_together():
    world = World(_counterflow())
    min_gap, nearest_mate, from_centre, ids = np.inf, [], [], set()
    for gt in _run(world):
        p, r = gt.positions, gt.radii
        d = np.linalg.norm(p[:, None] - p[None], axis=-1)
        gap = d - r[:, None] - r[None]
        np.fill_diagonal(gap, np.inf)
        wall_gap = point_segment_distance(p, world.segments).min(axis=1) - r
        min_gap = min(min_gap, gap.min(), wall_gap.min())
        same = gt.group[:, None] == gt.group[None]
        np.fill_diagonal(same, False)
        nearest_mate.append(np.where(same, d, np.inf).min(axis=1).max())
        for g in np.unique(gt.group):
            m = gt.group == g
            from_centre.append(np.linalg.norm(p[m] - p[m].mean(axis=0), axis=1).max())
        ids.update(gt.ids.tolist())
    assert min_gap >= 0.0
    assert len(ids) > 12, "the groups should have passed each other and respawned several times in 60 s"
    assert max(from_centre) <= 1.5
    nearest_mate = np.array(nearest_mate)
    assert (nearest_mate <= 1.5).mean() >= 0.9  # briefly wider while the groups pass through each other
    assert nearest_mate.max() <= 2.0


def test_free_group_walks_together():
    s = Scenario(
        name="free-group",
        area=(60.0, 10.0),
        robot=PARKED,
        duration=30.0,
        on_goal="leave",
        groups=(GroupSpec(size=3, start=(5.0, 5.0), goal=(58.0, 5.0)),),
    )
    nearest = []
    for gt in _run(World(s)):
        d = np.linalg.norm(gt.positions[:, None] - gt.positions[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        nearest.append(d.min(axis=1).max())
    assert max(nearest) <= 1.5


def test_free_walker_reaches_desired_speed():
    s = Scenario(
        name="free-walker",
        area=(40.0, 10.0),
        robot=PARKED,
        duration=6.0,
        on_goal="leave",
        individuals=(GroupSpec(size=1, start=(3.0, 5.0), goal=(38.0, 5.0), speed=SpeedDist(1.3, 0.0)),),
    )
    world = World(s)
    world.crowd.vel[:] = 0.0  # start at rest: the goal force must bring it up to speed
    speeds = [np.linalg.norm(gt.velocities[0]) for gt in _run(world)]
    assert speeds[-1] == pytest.approx(1.3, abs=0.02)
    assert max(speeds) <= 1.3 * 1.3 + 1e-9


def test_same_seed_same_episode_and_other_seed_differs():
    def positions(seed):
        w = World(_counterflow(duration=5.0, seed=seed))
        return np.concatenate([gt.positions for gt in _run(w)]), w.scan().ranges

    a, sa = positions(3)
    b, sb = positions(3)
    c, _ = positions(4)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(sa, sb)
    assert not np.array_equal(a, c)


def test_pedestrians_avoid_a_visible_robot_and_ignore_an_invisible_one():
    def closest(visible):
        s = Scenario(
            name="robot",
            area=(20.0, 6.0),
            duration=6.0,
            on_goal="leave",
            robot=RobotSpec(start=(10.0, 3.0), goal=(10.5, 3.0), visible=visible),
            individuals=(GroupSpec(size=1, start=(3.0, 3.0), goal=(18.0, 3.0)),),
        )
        w = World(s)
        return min(
            np.linalg.norm(gt.positions[0] - gt.robot_pose[:2]) - gt.radii[0] - gt.robot_radius
            for gt in _run(w)
            if len(gt.positions)
        )

    assert closest(True) > 0.0  # steps around it (no contact)
    assert closest(False) < 0.0  # walks through the robot it cannot see


def test_respawn_keeps_density_and_leave_empties():
    base = Scenario(
        name="loop",
        area=(12.0, 4.0),
        robot=PARKED,
        duration=20.0,
        individuals=(GroupSpec(size=1, start=(1.0, 2.0), goal=(11.0, 2.0)),),
    )
    w = World(base)
    counts = [len(gt.ids) for gt in _run(w)]
    assert min(counts) == 1 and w.ground_truth().ids[0] > 0  # respawned with a new identity
    w = World(replace(base, on_goal="leave"))
    assert [len(gt.ids) for gt in _run(w)][-1] == 0


def _respawn_steps(world: World) -> list[int]:
    """The steps at which the walker got a new identity."""
    ids = [gt.ids[0] for gt in _run(world)]
    return [k for k in range(1, len(ids)) if ids[k] != ids[k - 1]]


def test_respawn_waits_for_the_robot_to_be_clear_and_the_counterfactual_replays_it():
    # A walker looping from x = 1 to 11 past a robot parked 2 m from its start: with a 4 m
    # clearance it must not reappear while the robot stands there; the robot drives off
    # after 12 s (the walker first arrives at about 8 s), then it may.
    base = Scenario(
        name="loop",
        area=(12.0, 6.0),
        robot=RobotSpec(start=(3.5, 4.0), goal=(11.0, 4.0)),
        duration=40.0,
        individuals=(GroupSpec(size=1, start=(1.0, 2.0), goal=(11.0, 2.0)),),
    )

    def drive(world: World) -> tuple[list[int], list[np.ndarray]]:
        ids, robot = [], []
        while not world.done:
            world.step(Command(0.0 if world.t < 12.0 else 1.0, 0.0))
            ids.append(world.ground_truth().ids[0] if len(world.ground_truth().ids) else -1)
            robot.append(world.robot.position.copy())
        return [k for k in range(1, len(ids)) if ids[k] != ids[k - 1]], robot

    instant, _ = drive(World(base))
    waited, robot = drive(World(replace(base, respawn_clearance=4.0)))
    assert instant and waited and waited[0] > instant[0] + 10  # held until the robot left
    assert waited[0] >= round(12.0 / base.dt)
    # the same episode without the robot (invisible) but with its positions: the same arrivals
    ghost = replace(base, respawn_clearance=4.0, robot=replace(base.robot, visible=False))
    assert _respawn_steps(World(ghost, respawn_ghost=np.array(robot)))[0] == waited[0]
    assert _respawn_steps(World(ghost))[0] == instant[0]  # no ghost: the invisible robot holds nothing up


def test_interaction_slows_and_turns_a_walker_most_for_a_body_it_closes_on():
    """A walker at 1.2 m/s toward +x and a body 1.5 m ahead, a hair to its left: pushed back and
    to the right; less from a body walking along with it, and less from farther away."""
    p = SocialForceParams()

    def force(distance: float, body_vx: float) -> np.ndarray:
        e = np.array([distance, 0.01]) / np.hypot(distance, 0.01)
        tx, ty, slow, turn = interaction_terms(e[0], e[1], np.hypot(distance, 0.01), 1.2 - body_vx, 0.0, p)
        return p.ped_factor * (-slow * np.array([tx, ty]) + turn * np.array([-ty, tx]))

    standing = force(1.5, 0.0)
    assert standing[0] < 0 and standing[1] < 0
    assert np.linalg.norm(force(1.5, 1.2)) < 0.2 * np.linalg.norm(standing)
    assert np.linalg.norm(force(3.0, 0.0)) < 0.5 * np.linalg.norm(standing)
