"""`groupnav data check` against the Social GAN protocol's pinned files and counts."""

import json
import shutil

from groupnav.cli import main


def _copy(data_root, tmp_path):
    shutil.copytree(data_root / "eth_ucy", tmp_path / "eth_ucy")
    return tmp_path


def test_the_shipped_files_match_and_exit_0(capsys, data_root):
    assert main(["data", "check", "--data-dir", str(data_root), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["differences"] == []


def test_a_truncated_and_a_missing_file_are_named_and_exit_1(capsys, data_root, tmp_path):
    root = _copy(data_root, tmp_path)
    zara = root / "eth_ucy" / "train" / "crowds_zara01_train.txt"
    lines = zara.read_text().splitlines(keepends=True)
    zara.write_text("".join(lines[: len(lines) // 2]))
    (root / "eth_ucy" / "val" / "students003_val.txt").unlink()
    assert main(["data", "check", "--data-dir", str(root), "--json"]) == 1
    captured = capsys.readouterr()
    differences = json.loads(captured.out)["differences"]
    assert "val/students003_val.txt: missing (expected 2312 rows)" in differences
    assert f"train/crowds_zara01_train.txt: {len(lines) // 2} rows, expected 4307" in differences
    # the splits that train on zara01 (all but zara1) and validate on students003 (all but univ) count fewer
    assert any(d.startswith("split eth train 8+8: ") and d.endswith("expected 3149 / 34764") for d in differences)
    assert not any(d.startswith("split zara1 train") for d in differences)
    assert any(d.startswith("split hotel val 8+12: ") for d in differences)
    assert not any(d.startswith("split univ val") for d in differences)
    assert "for other data, pass --custom" in captured.err
    assert main(["data", "check", "--data-dir", str(root), "--custom", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["differences"] is None
