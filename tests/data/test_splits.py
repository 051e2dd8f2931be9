"""Pinned window counts of design.md §2 on the real data (skipped without it)."""

import pytest

from groupnav.data.paths import data_subdir, find_data_dir
from groupnav.data.splits import load_split, split_files
from groupnav.data.windows import WindowConfig
from groupnav.errors import GroupnavError

# split: {pred_len: ((test sequences, test peds), train sequences)}
PINNED = {
    "eth": {8: ((195, 614), 3149), 12: ((70, 181), 2785)},
    "hotel": {8: ((443, 1714), 2930), 12: ((301, 1053), 2594)},
    "univ": {8: ((955, 27349), 2509), 12: ((947, 24334), 2076)},
    "zara1": {8: ((702, 2875), 2692), 12: ((602, 2253), 2322)},
    "zara2": {8: ((956, 6622), 2518), 12: ((921, 5833), 2112)},
}


@pytest.mark.parametrize("split", list(PINNED))
@pytest.mark.parametrize("pred_len", [8, 12])
def test_pinned_counts(data_root, split, pred_len):
    (test_seq, test_peds), train_seq = PINNED[split][pred_len]
    config = WindowConfig(obs_len=8, pred_len=pred_len)
    test = load_split(split, "test", config, data_root)
    assert (test.num_windows, test.num_peds) == (test_seq, test_peds)
    assert load_split(split, "train", config, data_root).num_windows == train_seq


def test_split_files_leave_one_out(data_root):
    test = split_files("univ", "test", data_root)
    assert [p.name for p in test] == ["students001.txt", "students003.txt"]
    train = [p.name for p in split_files("univ", "train", data_root)]
    assert "students001_train.txt" not in train and "uni_examples_train.txt" in train and len(train) == 6


def test_data_dir_lookup(tmp_path, monkeypatch):
    monkeypatch.delenv("GROUPNAV_DATA", raising=False)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(GroupnavError, match="--data-dir DATA or the GROUPNAV_DATA"):
        find_data_dir()
    (tmp_path / "env" / "eth_ucy").mkdir(parents=True)
    monkeypatch.setenv("GROUPNAV_DATA", str(tmp_path / "env"))
    assert data_subdir("eth_ucy") == tmp_path / "env" / "eth_ucy"
    assert data_subdir("eth_ucy", tmp_path / "env" / "eth_ucy") == tmp_path / "env" / "eth_ucy"
    with pytest.raises(GroupnavError, match="no groups/ subfolder"):
        data_subdir("groups")
    (tmp_path / "data").mkdir()
    monkeypatch.delenv("GROUPNAV_DATA")
    assert find_data_dir() == tmp_path.joinpath("data").relative_to(tmp_path)
