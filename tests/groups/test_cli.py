import json
from pathlib import Path

import pytest

from groupnav.cli import main
from groupnav.groups.data import SEQUENCES


def test_stats_and_spencer_eval_json(synthetic_groups_dir: Path, capsys):
    assert main(["groups", "stats", "--json", "--data-dir", str(synthetic_groups_dir)]) == 0
    stats = json.loads(capsys.readouterr().out)
    assert set(stats) == set(SEQUENCES)
    assert abs(stats["eth"]["labelled_fraction"] - 6 / 9) < 1e-9
    assert (
        main(
            [
                "groups",
                "eval",
                "--protocol",
                "loso",
                "--model",
                "spencer",
                "--json",
                "--data-dir",
                str(synthetic_groups_dir),
            ]
        )
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    assert result["protocol"] == "loso" and set(result["sequences"]) == set(SEQUENCES)
    for key in ("pair_frame", "window_pairwise", "group_mitre", "correctness_1", "correctness_2_3"):
        assert set(result["mean"][key]) == {"precision", "recall", "f1"}
    assert result["mean"]["pair_frame"]["f1"] > 0.9


def test_svm_temporal_eval_and_train(synthetic_groups_dir: Path, tmp_path: Path, capsys):
    args = ["--data-dir", str(synthetic_groups_dir), "--n-pairs", "200"]
    assert main(["groups", "eval", "--protocol", "temporal", "--model", "svm", "--json", *args]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["model"] == "svm" and "training" in result
    out = tmp_path / "m.npz"
    assert main(["groups", "train", "--out", str(out), "--leave-out", "zara01", "--json", *args]) == 0
    trained = json.loads(capsys.readouterr().out)
    assert trained["support_vectors"] > 0 and out.is_file()
    assert trained["left_out"] == "zara01" and trained["split"] == "zara1" and "zara01" not in trained["trained_on"]


def test_train_refuses_existing_output_and_the_shipped_folder(synthetic_groups_dir: Path, tmp_path: Path, capsys):
    from groupnav.groups.model import MODELS_DIR

    args = ["--data-dir", str(synthetic_groups_dir), "--n-pairs", "200"]
    out = tmp_path / "m.npz"
    out.write_bytes(b"keep me")
    assert main(["groups", "train", "--out", str(out), *args]) == 2
    assert f"--out {out} exists; pass --force" in capsys.readouterr().err
    assert out.read_bytes() == b"keep me"
    assert main(["groups", "train", "--out", str(out), "--force", *args]) == 0
    assert out.read_bytes() != b"keep me"
    shipped = MODELS_DIR / "svm_default.npz"
    before = shipped.read_bytes()
    assert main(["groups", "train", "--out", str(shipped), "--force", *args]) == 2
    assert "refusing to write into the package's shipped models folder" in capsys.readouterr().err
    assert shipped.read_bytes() == before


def test_bad_label_file_exits_2(synthetic_groups_dir: Path, capsys):
    (synthetic_groups_dir / "hotel" / "groups.txt").write_text("1 2\n3 four\n")
    assert main(["groups", "stats", "--data-dir", str(synthetic_groups_dir)]) == 2
    assert "hotel/groups.txt:2" in capsys.readouterr().err


def test_settings_out_of_range_exit_2(synthetic_groups_dir: Path, capsys):
    args = ["--data-dir", str(synthetic_groups_dir)]
    with pytest.raises(SystemExit) as exit_:
        main(["groups", "eval", "--threshold", "1.5", *args])
    assert exit_.value.code == 2
    assert "argument --threshold: expected a probability in [0, 1], got '1.5'" in capsys.readouterr().err
    assert main(["groups", "eval", "--n-pairs", "-5", *args]) == 2
    assert "groups.n_pairs must be > 0, got -5" in capsys.readouterr().err
    assert main(["groups", "train", "--n-pairs", "3", *args]) == 2  # a few pairs per sequence, none of them in a group
    assert "leave none of a class in some sequence" in capsys.readouterr().err


def test_eval_of_the_shipped_split_models(synthetic_groups_dir: Path, capsys):
    args = ["--data-dir", str(synthetic_groups_dir)]
    assert main(["groups", "eval", "--model", "shipped", "--json", *args]) == 0
    result = json.loads(capsys.readouterr().out)
    assert {seq: m["left_out"] for seq, m in result["training"].items()} == {s: s for s in SEQUENCES}
    assert main(["groups", "eval", "--model", "shipped", "--protocol", "temporal", *args]) == 2
    assert "use --protocol loso" in capsys.readouterr().err
