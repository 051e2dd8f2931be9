from pathlib import Path

import numpy as np
import pytest

from groupnav.errors import DataFormatError
from groupnav.groups.data import SEQUENCES, load_sequence, load_sequences, merge_groups, read_groups_file

from .conftest import write_sequence


def test_union_find_merges_overlapping_lines():
    groups = merge_groups([[1, 2], [3, 4], [2, 5], [6], [4, 7, 8]])
    assert groups[1] == groups[2] == groups[5]
    assert groups[3] == groups[4] == groups[7] == groups[8]
    assert groups[1] != groups[3]
    assert 6 not in groups  # a one-member line is a loner


def test_count_line_and_blank_lines(tmp_path: Path):
    path = tmp_path / "groups.txt"
    path.write_text("3\n6 18 421\n\n7  8\n9 273\n")
    assert read_groups_file(path) == [[6, 18, 421], [7, 8], [9, 273]]
    path.write_text("5\n1 2\n")  # a single first id that is not the line count stays a line
    assert read_groups_file(path) == [[5], [1, 2]]


def test_malformed_label_line_names_file_and_line(tmp_path: Path):
    path = tmp_path / "groups.txt"
    path.write_text("1 2\n3 x\n")
    with pytest.raises(DataFormatError, match=r"groups.txt:2"):
        read_groups_file(path)


def test_malformed_obsmat_names_line(tmp_path: Path):
    write_sequence(tmp_path / "s", seed=0)
    obs = tmp_path / "s" / "obsmat.txt"
    lines = obs.read_text().splitlines()
    lines[4] = "1 2 3"
    obs.write_text("\n".join(lines))
    with pytest.raises(DataFormatError, match=r"obsmat.txt:5"):
        load_sequence(tmp_path / "s")


def test_a_frame_id_far_beyond_the_others_is_refused_not_allocated(tmp_path: Path):
    write_sequence(tmp_path / "s", seed=0)
    obs = tmp_path / "s" / "obsmat.txt"
    lines = obs.read_text().splitlines()
    fields = lines[-1].split()
    fields[0] = "1e11"  # one sample 1e11 frames on: a grid of 1e10 samples before this check
    lines[-1] = " ".join(fields)
    obs.write_text("\n".join(lines))
    with pytest.raises(DataFormatError, match=r"obsmat.txt: frame ids jump from .* expected a recording with regular"):
        load_sequence(tmp_path / "s")


def test_missing_ids_warned_and_nan_tracks_counted(tmp_path: Path):
    write_sequence(tmp_path / "s", seed=0)
    (tmp_path / "s" / "groups.txt").write_text("1 2\n3 4 99 100\n")
    obs = tmp_path / "s" / "obsmat.txt"
    lines = obs.read_text().splitlines()
    idx = next(k for k, line in enumerate(lines) if line.split()[1] == "9")
    fields = lines[idx].split()
    fields[5] = "nan"
    lines[idx] = " ".join(fields)
    obs.write_text("\n".join(lines))
    with pytest.warns(UserWarning, match=r"99, 100"):
        seq = load_sequence(tmp_path / "s")
    assert seq.excluded["nan_tracks"] == 1
    assert 9 not in seq.ids.tolist()
    assert seq.positions.shape == (8, 40, 2)


def test_grid_and_labels(synthetic_groups_dir: Path):
    seq = load_sequences(synthetic_groups_dir)["eth"]
    assert seq.present.all()
    np.testing.assert_array_equal(seq.group, [0, 0, 1, 1, 2, 2, -1, -1, -1])
    assert seq.labelled_fraction() == pytest.approx(6 / 9)


def test_labelled_fractions_on_real_data(groups_dir: Path):
    expected = {"eth": 44.2, "hotel": 21.8, "zara01": 68.9, "zara02": 59.8, "students03": 54.7}
    sequences = load_sequences(groups_dir)
    for name in SEQUENCES:
        assert 100 * sequences[name].labelled_fraction() == pytest.approx(expected[name], abs=0.5)
        assert sequences[name].excluded["nan_tracks"] == 0
