import numpy as np

from groupnav.data.trajectories import read_trajectory_file
from groupnav.data.windows import WindowConfig, concatenate, quadratic_residual, window_file

CFG = WindowConfig(obs_len=2, pred_len=2)  # windows of 4 frames


def rows_file(tmp_path, rows, name="f.txt", shuffle=False):
    rows = list(rows)
    if shuffle:
        rows = [rows[i] for i in np.random.default_rng(0).permutation(len(rows))]
    path = tmp_path / name
    path.write_text("".join(f"{f}\t{p}\t{x}\t{y}\n" for f, p, x, y in rows))
    return read_trajectory_file(path)


def scene_rows():
    # Frames 0..50 step 10 (6 frames). Ped 1 in all frames; ped 2 in frames 0..30;
    # ped 3 in frames 20..50; ped 4 in frames 0,10 and 40,50 (a gap: never full length).
    rows = []
    for i, f in enumerate(range(0, 60, 10)):
        rows.append((f, 1, i * 1.0, 0.0))
        if f <= 30:
            rows.append((f, 2, i * 1.0, 1.0))
        if f >= 20:
            rows.append((f, 3, 0.0, i * 0.5))
        if f in (0, 10, 40, 50):
            rows.append((f, 4, 5.0, 5.0))
    return rows


def test_hand_computed_windows(tmp_path):
    w = window_file(rows_file(tmp_path, scene_rows()), CFG)
    # Starts 0, 1, 2 (frames 0..30, 10..40, 20..50). Full-length peds: start 0 -> {1, 2};
    # start 1 -> {1} only (dropped, fewer than 2); start 2 -> {1, 3}.
    assert w.num_windows == 2
    np.testing.assert_array_equal(w.start_frame, [0, 20])
    np.testing.assert_array_equal(w.ped_ids, [[1, 2], [1, 3]])
    assert w.mask.all() and w.num_peds == 4
    np.testing.assert_allclose(w.traj[0, 1, :, 0], [0, 1, 2, 3])
    np.testing.assert_allclose(w.traj[1, 1, :, 1], [1.0, 1.5, 2.0, 2.5])
    assert w.obs.shape == (2, 2, 2, 2) and w.future.shape == (2, 2, 2, 2)


def test_unsorted_input_gives_the_same_windows(tmp_path):
    a = window_file(rows_file(tmp_path, scene_rows(), "a.txt"), CFG)
    b = window_file(rows_file(tmp_path, scene_rows(), "b.txt", shuffle=True), CFG)
    np.testing.assert_array_equal(a.traj, b.traj)
    np.testing.assert_array_equal(a.ped_ids, b.ped_ids)


def test_frame_gaps_are_bridged_by_unique_frame_ids(tmp_path):
    # Nobody is annotated at frames 20, 30: consecutive unique frames are 0, 10, 40, 50.
    rows = [(f, p, f / 10.0, p) for f in (0, 10, 40, 50) for p in (1, 2)]
    w = window_file(rows_file(tmp_path, rows), CFG)
    assert w.num_windows == 1
    np.testing.assert_allclose(w.traj[0, 0, :, 0], [0, 1, 4, 5])


def test_padding_rounding_and_skip(tmp_path):
    rows = [(f, p, 0.123456 * p, f * 0.01) for f in range(0, 80, 10) for p in (1, 2)]
    rows += [(f, 3, 9.0, 9.0) for f in range(30, 70, 10)]  # full length only for start 3
    w = window_file(rows_file(tmp_path, rows), CFG)
    assert w.num_windows == 5 and w.traj.shape[1] == 3
    np.testing.assert_array_equal(w.mask.sum(axis=1), [2, 2, 2, 3, 2])
    assert np.all(w.traj[~w.mask] == 0) and np.isnan(w.ped_ids[~w.mask]).all()
    assert w.traj[0, 0, 0, 0] == 0.1235  # rounded to 4 decimals
    skip2 = window_file(rows_file(tmp_path, rows, "s.txt"), WindowConfig(obs_len=2, pred_len=2, skip=2))
    np.testing.assert_array_equal(skip2.start_frame, [0, 20, 40])


def test_non_linear_flag_matches_polyfit(tmp_path):
    t = np.arange(2, dtype=float)
    future = np.stack([np.stack([t, 0.3 * t**3], -1), np.stack([t, 2 * t], -1)])
    resid = quadratic_residual(np.concatenate([future, future], axis=1))  # 4 steps
    for traj, r in zip(np.concatenate([future, future], axis=1), resid):
        ref = sum(np.polyfit(np.arange(4), traj[:, c], 2, full=True)[1].sum() for c in range(2))
        assert np.isclose(r, ref, atol=1e-12)
    rows = [(f, 1, f / 10.0, 0.0) for f in range(0, 40, 10)]
    rows += [(f, 2, f / 10.0, (f / 10.0 - 2) ** 4 * 0.1 if f >= 20 else 0.0) for f in range(0, 40, 10)]
    w = window_file(rows_file(tmp_path, rows, "nl.txt"), CFG)
    np.testing.assert_array_equal(w.non_linear[0], [False, False])  # 2 future points fit exactly


def test_concatenate_widens_padding(tmp_path):
    a = window_file(rows_file(tmp_path, scene_rows(), "a.txt"), CFG)
    rows = [(f, p, 1.0, 1.0) for f in range(0, 40, 10) for p in (1, 2, 3)]
    b = window_file(rows_file(tmp_path, rows, "b.txt"), CFG)
    both = concatenate([a, b])
    assert both.traj.shape[:2] == (3, 3)
    np.testing.assert_array_equal(both.file_index, [0, 0, 1])
    assert both.num_peds == a.num_peds + b.num_peds
    sub = both.subset(slice(0, 2))
    assert sub.traj.shape[1] == 2
