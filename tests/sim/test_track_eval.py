import json
import re

import numpy as np
import pytest

from groupnav.cli import main
from groupnav.perception import Perception
from groupnav.perception.types import Track
from groupnav.sim.scenario import load_scenario
from groupnav.sim.track_eval import MotAccumulator, run_tracking_episode
from groupnav.sim.world import GroundTruth, World


def _gt(positions, ids):
    p = np.asarray(positions, float)
    n = len(p)
    return GroundTruth(
        0.0, np.asarray(ids), p, np.zeros((n, 2)), np.full(n, 0.25), np.zeros(n, int), np.zeros(3), np.zeros(2), 0.3
    )


def _tracks(positions, ids):
    return [
        Track(i, 0.0, np.asarray(p, float), np.zeros(2), np.eye(2), np.zeros((8, 2)), 8, 1.0, 0)
        for p, i in zip(positions, ids)
    ]


def test_clear_mot_counts():
    acc = MotAccumulator(radius=10.0, threshold=0.5)
    acc.add(_gt([[1, 0], [3, 0]], [0, 1]), _tracks([[1.1, 0], [3, 0.2]], [7, 8]), 0.1)  # two matches
    acc.add(_gt([[1, 0], [3, 0]], [0, 1]), _tracks([[1.1, 0], [5, 0]], [9, 8]), 0.1)  # 0 switches to 9; 1 missed; 8 FP
    acc.add(_gt([[1, 0], [30, 0]], [0, 1]), _tracks([[1.0, 0], [30, 0]], [9, 3]), 0.1)  # far one ignored
    s = acc.summary()
    assert (s["id_switches"], s["misses"], s["false_positives"], s["gt_frames"]) == (1, 1, 1, 5)
    assert s["mota"] == pytest.approx(1 - 3 / 5)
    assert s["recall"] == pytest.approx(4 / 5)
    assert s["motp"] == pytest.approx((0.1 + 0.2 + 0.1 + 0.0) / 4)
    assert s["id_switches_per_100_track_s"] == pytest.approx(100 * 1 / 0.5)


def test_track_eval_cli_json(capsys):
    assert main(["sim", "track-eval", "--scenario", "paper-2groups", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"scenario", "seed", "mota", "motp", "id_switches", "id_switches_per_100_track_s", "recall"}
    assert out["scenario"] == "paper-2groups" and out["seed"] == 0 and out["mota"] > 0.9


def test_track_eval_tracker_overrides(capsys):
    """--set reaches TrackerConfig: confirming a track only at its eighth hit loses people."""
    args = ["sim", "track-eval", "--scenario", "paper-6groups", "--seed", "9", "--json"]
    assert main(args) == 0
    default = json.loads(capsys.readouterr().out)["recall"]
    assert main(args + ["--set", "birth_hits=8"]) == 0
    assert json.loads(capsys.readouterr().out)["recall"] < default - 0.03
    assert main(args + ["--set", "companion_window"]) == 2
    assert "detector.KEY=VALUE (DetectorConfig) with KEY one of" in capsys.readouterr().err
    assert main(args + ["--set", "birth_hits=two"]) == 2
    assert "expected an int" in capsys.readouterr().err


def test_track_eval_detector_overrides_and_detection_errors(capsys):
    """detector.KEY reaches DetectorConfig: partly hidden bodies centred at their points' mean
    lie several times farther from the true centres than those centred from their visible edge."""
    args = ["sim", "track-eval", "--scenario", "paper-6groups", "--duration", "6", "--json", "--details"]
    assert main(args + ["--set", "detector.body_radius=0.19"]) == 0
    edge = json.loads(capsys.readouterr().out)
    assert main(args) == 0
    mean = json.loads(capsys.readouterr().out)
    assert edge["occluded_detections"] == mean["occluded_detections"] > 50
    assert edge["occluded_detection_error_p50"] < 0.5 * mean["occluded_detection_error_p50"]
    assert edge["detection_error_p90"] < mean["detection_error_p90"]
    assert main(args + ["--set", "detector.warp=1"]) == 2
    assert "detector.body_radius" in capsys.readouterr().err


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--set", "detector.eps=-1"], "detector.eps must be > 0, got -1.0"),
        (["--set", "detector.min_width=1.0"], r"detector.min_width \(1.0\) must be at most max_width"),
        (["--set", "birth_hits=0"], "tracker.birth_hits must be > 0, got 0"),
        (["--range-noise", "-0.1"], "lidar.noise_std must be >= 0, got -0.1"),
        (["--pose-xy-std", "-1"], "pose_noise.xy_std must be >= 0, got -1.0"),
    ],
)
def test_track_eval_refuses_settings_out_of_range(flags, message, capsys):
    assert main(["sim", "track-eval", "--scenario", "paper-2groups", "--duration", "1", *flags]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_paper_6groups_tracking_meets_the_target():
    """Regression guard for the acceptance figure (default noise, robot driving through, seed 0)."""
    world = World(load_scenario("paper-6groups"))
    r = run_tracking_episode(world, Perception(world.prior_map()))
    assert r["robot_reached_goal"]
    assert r["mota"] >= 0.90
    assert r["id_switches_per_100_track_s"] <= 1.0


def test_cli_errors_and_other_commands(capsys):
    assert main(["sim", "track-eval", "--scenario", "random"]) == 2
    assert "--groups N and --group-size M" in capsys.readouterr().err
    assert main(["sim", "run", "--scenario", "nowhere"]) == 2
    assert main(["sim", "scenarios", "--json"]) == 0
    names = [row["name"] for row in json.loads(capsys.readouterr().out)]
    assert "paper-6groups" in names
    assert main(["sim", "check", "--scenario", "random", "--groups", "4", "--group-size", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["people"] == 12
    assert main(["sim", "run", "--scenario", "counterflow", "--duration", "3", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert run["min_pedestrian_gap_m"] >= 0 and run["steps"] == 30
