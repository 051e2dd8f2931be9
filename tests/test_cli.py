"""Smoke tests of the command line (in-process, through groupnav.cli.main)."""

import json

import pytest

from groupnav.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_help_lists_commands(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    out = capsys.readouterr().out
    for command in ("data", "predict", "bench"):
        assert command in out


def test_missing_data_folder_is_a_clear_error(capsys, tmp_path, monkeypatch):
    monkeypatch.delenv("GROUPNAV_DATA", raising=False)
    code, _, err = run(capsys, "data", "check", "--data-dir", str(tmp_path / "nope"))
    assert code == 2 and "GROUPNAV_DATA" in err and "--data-dir" in err and "Traceback" not in err


def test_malformed_test_file_exit_2(capsys, tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("0\t1\t1.0\t1.0\n10\t1\tx\t1.0\n")
    code, _, err = run(capsys, "predict", "eval", "--model", "cv", "--test-file", str(bad))
    assert code == 2 and f"{bad.resolve()}:2: expected 4 numeric columns (frame ped x y), got" in err


def test_eval_on_own_file_json(capsys, tmp_path):
    path = tmp_path / "own.txt"
    path.write_text("".join(f"{f}\t{p}\t{p + 0.1 * f / 10}\t0.0\n" for f in range(0, 200, 10) for p in (1, 2)))
    code, out, _ = run(capsys, "predict", "eval", "--model", "linear", "--test-file", str(path), "--json")
    result = json.loads(out)
    assert code == 0 and result["split"] is None and result["sequences"] == 5 and result["peds"] == 10
    assert set(result) >= {"model", "obs_len", "pred_len", "samples", "goal", "k1", "scene_min", "per_ped"}
    assert result["k1"]["ade"] < 1e-9


def test_unknown_names(capsys):
    code, _, err = run(capsys, "predict", "eval", "--model", "cv", "--split", "mars")
    assert code == 2 and "valid: eth, hotel, univ, zara1, zara2" in err
    code, _, err = run(capsys, "bench", "--only", "nope")
    assert code == 2 and "valid:" in err


def test_data_check_json(capsys, data_root):
    code, out, _ = run(capsys, "data", "check", "--data-dir", str(data_root), "--json")
    result = json.loads(out)
    assert code == 0 and len(result["files"]) == 24
    assert result["splits"]["eth"]["8+8"]["test"] == {"sequences": 195, "peds": 614}
    assert result["splits"]["zara2"]["8+12"]["train"]["sequences"] == 2112


def test_cv_matches_reference(capsys, data_root):
    """Deterministic CV reproduces design.md §3 (0.34/0.70 AVG, every split within 0.03)."""
    code, out, _ = run(capsys, "predict", "table", "--models", "cv,linear", "--data-dir", str(data_root), "--json")
    table = json.loads(out)
    cv = next(r for r in table["rows"] if r["model"] == "cv")
    ref = {
        "eth": (0.67, 1.36),
        "hotel": (0.26, 0.48),
        "univ": (0.31, 0.67),
        "zara1": (0.25, 0.54),
        "zara2": (0.21, 0.45),
    }
    for split, (ade, fde) in ref.items():
        assert abs(cv["splits"][split]["ade"] - ade) <= 0.03 and abs(cv["splits"][split]["fde"] - fde) <= 0.03
    assert abs(cv["avg"]["ade"] - 0.34) <= 0.02 and abs(cv["avg"]["fde"] - 0.70) <= 0.02


@pytest.mark.parametrize(
    "command",
    [
        ["demo"],
        ["sim", "track-eval", "--scenario", "paper-2groups"],
        ["nav", "run", "--scenario", "paper-2groups", "--planner", "direct"],
    ],
)
def test_negative_seed_is_refused(capsys, command):
    with pytest.raises(SystemExit) as exit_:
        main([*command, "--seed", "-1"])
    assert exit_.value.code == 2 and "argument --seed: expected an integer >= 0, got '-1'" in capsys.readouterr().err


def test_unwritable_output_folder_is_refused_before_the_sweep(capsys, tmp_path, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    ran = []
    monkeypatch.setattr("groupnav.nav.experiments._episode", lambda *a: ran.append(a))
    code, _, err = run(
        capsys,
        "nav",
        "run",
        "--scenario",
        "paper-2groups",
        "--planner",
        "direct",
        "--episodes",
        "1",
        "--out",
        str(blocker / "runs"),
    )
    assert code == 2 and err.startswith(f"groupnav: error: {blocker / 'runs'}: ") and "Traceback" not in err
    assert not ran
