import numpy as np
import pytest

from groupnav.data.trajectories import read_trajectory_file
from groupnav.errors import DataFormatError, GroupnavError


def write(tmp_path, text, name="f.txt"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_reads_tabs_and_spaces_and_skips_blank_lines(tmp_path):
    data = read_trajectory_file(write(tmp_path, "0\t1\t1.5\t2.5\n\n10  1  1.6   2.6\n"))
    np.testing.assert_array_equal(data.rows, [[0, 1, 1.5, 2.5], [10, 1, 1.6, 2.6]])
    assert data.num_frames == 2 and data.num_peds == 1


@pytest.mark.parametrize(
    "bad_line, fragment",
    [
        ("0\t1\t1.0", "got 3 column(s)"),
        ("0\t1\t1.0\t2.0\t5", "got 5 column(s)"),
        ("0\t1\tabc\t2.0", "expected 4 numeric columns (frame ped x y), got '0\\t1\\tabc\\t2.0'"),
        ("0\t1\tnan\t2.0", "finite"),
        ("0\t1\tinf\t2.0", "finite"),
        ("0\t1\t1e300\t2.0", "with coordinates within ±1e+06 m"),
        ("0\t1\t1.0\t-2e6", "with coordinates within ±1e+06 m"),
    ],
)
def test_bad_line_names_file_and_line(tmp_path, bad_line, fragment):
    path = write(tmp_path, f"0\t2\t1.0\t1.0\n{bad_line}\n", name=f"bad{abs(hash(bad_line))}.txt")
    with pytest.raises(DataFormatError) as exc:
        read_trajectory_file(path)
    message = str(exc.value)
    assert message.startswith(f"{path.resolve()}:2: expected 4 numeric columns (frame ped x y)")
    assert fragment in message


def test_duplicate_frame_pedestrian_is_refused(tmp_path):
    path = write(tmp_path, "0 1 1 1\n10 1 2 2\n0 1 1.1 1.1\n")
    with pytest.raises(DataFormatError, match=r":3: duplicate row for frame 0, pedestrian 1 \(first at line 1\)"):
        read_trajectory_file(path)


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(GroupnavError, match="no such trajectory file"):
        read_trajectory_file(tmp_path / "absent.txt")
    with pytest.raises(DataFormatError, match="empty file"):
        read_trajectory_file(write(tmp_path, "\n\n", name="empty.txt"))
