"""The whole loop on a short episode, and the experiment runner's records and summary."""

import json
from dataclasses import replace

from groupnav.cli import main
from groupnav.nav.experiments import SUMMARY_KEYS, run_experiment
from groupnav.nav.loop import NavConfig, run_episode
from groupnav.sim.scenario import load_scenario


def short(name="paper-2groups", seconds=6.0):
    return replace(load_scenario(name), duration=seconds)


def test_episode_runs_and_measures():
    result = run_episode(short(), 0, NavConfig(planner="cv"))
    m = result.metrics
    assert set(m) >= {"success", "collisions", "min_gap", "group_intrusions", "disturbance", "path_length"}
    assert result.trace.robot_xy.shape[0] == len(result.waypoints)
    assert m["path_length"] > 1.0  # the robot moved
    assert m["disturbance"] is not None and m["disturbance"] >= 0


def test_same_seed_same_episode():
    a = run_episode(short(seconds=3.0), 4, NavConfig(planner="direct")).trace.robot_xy
    b = run_episode(short(seconds=3.0), 4, NavConfig(planner="direct")).trace.robot_xy
    assert (a == b).all()


def test_failed_episode_is_recorded_not_raised(tmp_path):
    config = NavConfig(planner="sgan", predictor_split="nonexistent-split")
    summary = run_experiment(short(seconds=2.0), "sgan", 1, out=tmp_path, progress=False, config=config)
    assert summary["failed_episodes"] == 1
    record = json.loads((tmp_path / "paper-2groups_sgan_episodes.jsonl").read_text())
    assert record["status"] == "failed" and "nonexistent-split" in record["error"]


def test_cli_json_summary(tmp_path, capsys, monkeypatch):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(
        'name = "tiny"\nduration = 3.0\n[area]\nwidth = 12.0\nheight = 6.0\n'
        '[robot]\nstart = [1.0, 3.0]\ngoal = [10.0, 3.0]\n'
        '[[groups]]\nsize = 2\nstart = [8.0, 4.0]\ngoal = [1.0, 4.0]\n'
    )
    code = main(["nav", "run", "--scenario", str(scenario), "--planner", "direct", "--episodes", "2", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["episodes"] == 2 and set(summary["metrics"]) == set(SUMMARY_KEYS)
    assert set(summary["metrics"]["min_gap"]) == {"mean", "ci95"}
    code = main(["nav", "run", "--scenario", str(scenario), "--planner", "teleport"])
    assert code == 2 and "valid: direct" in capsys.readouterr().err
