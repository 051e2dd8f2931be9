import numpy as np
import pytest

from groupnav.perception.tracker import Tracker, TrackerConfig
from groupnav.perception.types import Detection, Scan


def _dets(points):
    return [Detection(np.asarray(p, float), 0.4, 10) for p in points]


def _run(tracker, paths, steps, dt=0.1, drop=lambda k, i: False):
    out = []
    for k in range(steps):
        pts = [p(k * dt) for i, p in enumerate(paths) if not drop(k, i)]
        out.append(tracker.update(_dets(pts), k * dt))
    return out


def test_birth_after_m_hits_and_death_after_n_misses():
    cfg = TrackerConfig(birth_hits=3, death_misses=4)
    tr = Tracker(cfg)
    walker = lambda t: np.array([t, 0.0])
    hist = _run(tr, [walker], 3)
    assert [len(h) for h in hist] == [0, 0, 1]
    for k in range(3, 3 + cfg.death_misses):
        tracks = tr.update([], k * 0.1)
    assert tracks == [] and len(tr.x) == 0  # deleted at the N-th miss (it was visible: no scan says hidden)


def test_crossing_walkers_keep_their_ids_and_velocities():
    a = lambda t: np.array([t * 1.2, 0.0])
    b = lambda t: np.array([6.0 - t * 1.2, 0.3])
    tr = Tracker()
    hist = _run(tr, [a, b], 50)
    ids0 = {t.id: t.position[0] < 3 for t in hist[5]}
    end = {t.id: t for t in hist[-1]}
    assert set(end) == set(ids0)
    for tid, started_left in ids0.items():
        assert (end[tid].velocity[0] > 0) == started_left
        assert abs(abs(end[tid].velocity[0]) - 1.2) < 0.05


def test_history_samples_every_0_4_s():
    walker = lambda t: np.array([1.0 + 0.8 * t, 2.0 - 0.5 * t])
    tr = Tracker()
    tracks = _run(tr, [walker], 41)[-1]
    (track,) = tracks
    assert track.history.shape == (8, 2) and track.history_valid == 8
    times = 4.0 - 0.4 * np.arange(7, -1, -1)
    np.testing.assert_allclose(track.history, np.stack([walker(t) for t in times]), atol=0.03)


def test_young_track_history_is_extrapolated_backwards():
    walker = lambda t: np.array([0.5 * t, 0.0])
    tr = Tracker()
    (track,) = _run(tr, [walker], 11)[-1]
    assert track.history_valid == 3  # samples at 1.0, 0.6, 0.2 s lie within the track's life
    assert np.all(np.diff(track.history[:, 0]) > 0)


def test_occluded_track_coasts_instead_of_dying():
    angles = np.radians(np.arange(-180, 180, 0.25))
    walker = lambda t: np.array([5.0, -1.0 + t])

    def scan(t, blocked):
        ranges = np.full(len(angles), np.inf)
        if blocked:  # something at 2 m covers the whole forward sector
            ranges[np.abs(angles) < np.radians(30)] = 2.0
        return Scan(t, angles, ranges, np.zeros(3), 30.0)

    tr = Tracker(TrackerConfig(death_misses=4))
    for k in range(20):
        tr.update(_dets([walker(k * 0.1)]), k * 0.1, scan(k * 0.1, False))
    (tid,) = [t.id for t in tr.tracks()]
    for k in range(20, 35):  # 1.5 s hidden
        tr.update([], k * 0.1, scan(k * 0.1, True))
    tracks = tr.update(_dets([walker(3.5)]), 3.5, scan(3.5, False))
    assert [t.id for t in tracks] == [tid]
    assert tracks[0].position == pytest.approx(walker(3.5), abs=0.15)


def test_unseen_track_moves_with_its_seen_companion():
    """A lost group member follows its visible companion's turn instead of flying straight on."""
    visible = lambda t: np.array([t, 1.0]) if t < 2 else np.array([2.0 + 0.5 * (t - 2), 1.0 + 0.8 * (t - 2)])
    other = lambda t: np.array([t, 0.3])

    def run(radius):
        tr = Tracker(TrackerConfig(companion_radius=radius, death_misses=30))
        for k in range(20):
            tr.update(_dets([visible(k * 0.1), other(k * 0.1)]), k * 0.1)
        lost = [t.id for t in tr.tracks() if t.position[1] < 0.6][0]
        for k in range(20, 29):  # the companion veers left; the other one is no longer detected
            tracks = tr.update(_dets([visible(k * 0.1)]), k * 0.1)
        return {t.id: t for t in tracks}[lost]

    with_companion, alone = run(1.5), run(None)
    assert with_companion.velocity[1] > 0.4
    assert abs(alone.velocity[1]) < 0.05  # without the companion rule it keeps going straight


def test_a_passing_walker_is_no_companion():
    """A walker of another group passing the moment a track is lost, heading 41° off it, is
    near and heads its way but did not walk with it: the lost track keeps its own velocity."""
    walker = lambda t: np.array([t, 0.0])
    passer = lambda t: np.array([2.0, -0.8]) + np.array([0.75, 0.66]) * (t - 2.0)

    def run(window):
        tr = Tracker(TrackerConfig(companion_window=window, death_misses=30))
        for k in range(21):
            tr.update(_dets([walker(k * 0.1), passer(k * 0.1)]), k * 0.1)
        lost = [t.id for t in tr.tracks() if t.position[1] > -0.4][0]
        for k in range(21, 27):  # the walker is no longer detected
            tracks = tr.update(_dets([passer(k * 0.1)]), k * 0.1)
        return {t.id: t for t in tracks}[lost]

    checked, unchecked = run(1.5), run(0.0)
    assert abs(checked.velocity[1]) < 0.05 and checked.velocity[0] > 0.9
    assert unchecked.velocity[1] > 0.4  # without the check it was dragged along


def test_histories_are_finite_in_a_crowd_from_the_first_scans():
    # regression: a stamp at a track's birth rounded to just before its first logged sample
    # and interpolated with the NaN before it, which made every prediction of the scene NaN
    from groupnav.core.motion import Command
    from groupnav.perception.pipeline import Perception
    from groupnav.sim.scenario import load_scenario
    from groupnav.sim.world import World

    world = World(load_scenario("paper-6groups"), seed=1001)
    perception = Perception(world.prior_map())
    for _ in range(30):
        tracks = perception.step(world.scan())
        assert all(np.isfinite(t.history).all() for t in tracks)
        world.step(Command(0.0, 0.0))
    assert len(tracks) >= 10
