"""``groupnav predict eval``: its flags, its JSON keys and what it refuses."""

import json

import pytest

from groupnav.cli import main


def scene(path, peds=(1, 2), frames=30):
    path.write_text("".join(f"{10 * f}\t{p}\t{0.4 * f}\t{0.8 * p}\n" for f in range(frames) for p in peds))
    return path


def test_repeated_test_file_flags_accumulate(tmp_path, capsys):
    a, b = scene(tmp_path / "a.txt"), scene(tmp_path / "b.txt", peds=(1, 2, 3))
    code = main(["predict", "eval", "--model", "cv", "--test-file", str(a), "--test-file", str(b), "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and result["files"] == [str(a), str(b)]
    assert result["peds"] == 15 * 2 + 15 * 3  # 15 windows of 16 frames in each file


def test_eval_json_keeps_its_keys_and_adds_kde_nll(tmp_path, capsys):
    path = scene(tmp_path / "a.txt")
    assert main(["predict", "eval", "--model", "cv-s", "--test-file", str(path), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert {"k1", "scene_min", "per_ped", "kde_nll"} <= set(result) and set(result["k1"]) == {"ade", "fde"}
    assert isinstance(result["kde_nll"], float)
    assert main(["predict", "eval", "--model", "cv", "--test-file", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["kde_nll"] is None  # one deterministic sample has no density


def test_goals_that_read_the_future_say_so(capsys):
    with pytest.raises(SystemExit):
        main(["predict", "eval", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "oracle reads the future" in text and "destination reads the future" in text


def test_oracle_goal_table_says_it_reads_the_future(data_root, capsys):
    assert main(["predict", "eval", "--model", "navigan", "--split", "eth", "--goal", "oracle", "--samples", "2"]) == 0
    assert "goal oracle (reads the future: the goal is the true position at the horizon)" in capsys.readouterr().out
    from groupnav.predict.tables import table_markdown

    row = {
        "model": "navigan",
        "goal": "destination",
        "metric": "k1",
        "samples": 1,
        "splits": dict.fromkeys(("eth", "hotel", "univ", "zara1", "zara2")),
        "avg": None,
    }
    assert "K=1, goal destination (reads the future)" in table_markdown(
        {"rows": [row], "reference": [], "obs_len": 8, "pred_len": 8, "seed": 0}
    )


def test_group_models_use_the_splits_classifier(data_root, capsys):
    assert main(["predict", "eval", "--model", "group-navigan", "--split", "zara1", "--samples", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["group_model"] == "svm_zara1.npz"


def test_neural_models_without_8_12_weights_are_refused_by_name(data_root, capsys):
    assert main(["predict", "eval", "--model", "sgan", "--split", "zara1", "--pred-len", "12"]) == 2
    assert "no shipped sgan weights for split 'zara1' at 8 → 12 steps (sgan_zara1_8_12.pt)" in capsys.readouterr().err


def test_tune_on_val_is_for_cv_s_on_a_split(tmp_path, capsys):
    path = scene(tmp_path / "a.txt")
    assert main(["predict", "eval", "--model", "cv", "--test-file", str(path), "--tune-on-val"]) == 2
    assert "use it with --model cv-s --split S" in capsys.readouterr().err


def test_test_files_take_a_splits_shipped_weights(tmp_path, capsys):
    path = scene(tmp_path / "a.txt")
    assert (
        main(
            [
                "predict",
                "eval",
                "--model",
                "sgan",
                "--test-file",
                str(path),
                "--weights",
                "zara1",
                "--samples",
                "2",
                "--json",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["weights"] == "sgan_zara1_8_8.pt"
    assert main(["predict", "eval", "--model", "sgan", "--split", "eth", "--weights", "zara1"]) == 2
    assert "--weights is for --test-file runs" in capsys.readouterr().err
    assert main(["predict", "eval", "--model", "cv", "--test-file", str(path), "--weights", "zara1"]) == 2
    assert "not with --checkpoint or a baseline" in capsys.readouterr().err
