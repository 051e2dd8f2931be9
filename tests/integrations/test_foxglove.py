"""MCAP recording: an episode written through the step hook and read back with mcap's reader."""

import json
import sys
from dataclasses import replace

import pytest

from groupnav.cli import main
from groupnav.errors import GroupnavError
from groupnav.integrations.foxglove import McapRecorder
from groupnav.nav.loop import NavConfig, run_episode
from groupnav.sim.scenario import load_scenario

reader = pytest.importorskip("mcap.reader", reason="needs the foxglove extra: pip install 'groupnav[foxglove]'")

STEP_TOPICS = ("scan", "tf", "pose", "true_pose", "tracks", "plan", "state")
TINY = (
    'name = "tiny"\nduration = 1.0\n[area]\nwidth = 12.0\nheight = 6.0\n'
    "[robot]\nstart = [1.0, 3.0]\ngoal = [10.0, 3.0]\n"
    "[[groups]]\nsize = 2\nstart = [6.0, 4.0]\ngoal = [1.0, 4.0]\n"
)


def read(path):
    """(summary, {topic: [(schema name, log time, decoded message)]})."""
    with open(path, "rb") as f:
        r = reader.make_reader(f)
        summary = r.get_summary()
        messages = {}
        for schema, channel, message in r.iter_messages():
            messages.setdefault(channel.topic, []).append((schema.name, message.log_time, json.loads(message.data)))
    return summary, messages


def test_episode_round_trip(tmp_path):
    scenario = replace(load_scenario("paper-2groups"), duration=2.0)
    path = tmp_path / "episode.mcap"
    records = []
    with McapRecorder(path, scenario.segments()) as recorder:

        def hook(record):
            records.append(record)
            recorder(record)

        run_episode(scenario, 0, NavConfig(planner="oracle-group-navigan", counterfactual=False), on_step=hook)
    summary, messages = read(path)
    steps = len(records)
    counts = {c.topic: summary.statistics.channel_message_counts[i] for i, c in summary.channels.items()}
    plans = len({id(r.plan) for r in records if r.plan is not None})
    assert counts == {"/map": 1, **{f"/{t}": steps for t in STEP_TOPICS}, "/predictions": plans}
    assert {s.name for s in summary.schemas.values()} == {
        "foxglove.LaserScan",
        "foxglove.FrameTransform",
        "foxglove.PoseInFrame",
        "foxglove.SceneUpdate",
        "groupnav.StepState",
    }

    k = steps - 1  # the last step: tracks and a social plan with groups exist by then
    rec = records[k]
    schema, log_time, scan = messages["/scan"][k]
    assert schema == "foxglove.LaserScan" and log_time == round(rec.t * 1e9)
    assert scan["timestamp"] == {"sec": int(rec.t), "nsec": round(rec.t * 1e9) % 1_000_000_000}
    assert len(scan["ranges"]) == len(rec.scan.ranges) and scan["pose"]["position"]["x"] == pytest.approx(rec.pose[0])
    _, _, state = messages["/state"][k]
    assert state["pose"] == pytest.approx(list(rec.pose)) and state["waypoint"] == pytest.approx(list(rec.waypoint))
    assert [t["id"] for t in state["tracks"]] == [t.id for t in rec.tracks] and rec.tracks
    assert state["plan_source"] == rec.plan.source and state["speed_limit"] == rec.plan.speed_limit
    assert state["followed"] == ([] if rec.plan.followed_ids is None else list(rec.plan.followed_ids))
    groups = [t["group"] for t in state["tracks"]]
    assert max(groups) >= 0  # the oracle's groups colour the tracks
    _, _, tracks = messages["/tracks"][k]
    assert len(tracks["entities"]) == len(rec.tracks) and tracks["deletions"][0]["type"] == 1
    colours = {e["id"]: e["spheres"][0]["color"]["r"] for e in tracks["entities"]}
    same = [t["id"] for t in state["tracks"] if t["group"] == groups[0]]
    assert len({colours[f"track {i}"] for i in same}) == 1
    _, _, predictions = messages["/predictions"][-1]
    assert len(predictions["entities"][0]["lines"]) == len(rec.plan.scene_paths)
    _, _, walls = messages["/map"][0]
    assert len(walls["entities"][0]["lines"][0]["points"]) == 2 * len(scenario.segments())


def test_demo_and_nav_run_record(tmp_path, capsys):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(TINY)
    demo_file = tmp_path / "demo.mcap"
    code = main(
        [
            "demo",
            "--scenario",
            str(scenario),
            "--planners",
            "direct,cv",
            "--out",
            str(tmp_path / "demo"),
            "--mcap",
            str(demo_file),
            "--json",
        ]
    )
    assert code == 0 and str(demo_file) in json.loads(capsys.readouterr().out)["files"]
    _, messages = read(demo_file)
    expected = {f"/{p}/{t}" for p in ("direct", "cv") for t in STEP_TOPICS} | {"/map", "/cv/predictions"}
    assert set(messages) == expected  # direct has no social planner, so no predictions
    assert messages["/cv/tf"][0][2]["child_frame_id"] == "cv/base_link"

    nav_file = tmp_path / "nav.mcap"
    code = main(
        [
            "nav",
            "run",
            "--scenario",
            str(scenario),
            "--planner",
            "direct",
            "--episodes",
            "2",
            "--seed",
            "3",
            "--mcap",
            str(nav_file),
            "--json",
        ]
    )
    assert code == 0 and json.loads(capsys.readouterr().out)["mcap"] == {"file": str(nav_file), "seed": 3}
    _, messages = read(nav_file)
    assert len(messages["/state"]) == 10  # one episode of 1 s at 0.1 s

    code = main(
        [
            "nav",
            "run",
            "--scenario",
            str(scenario),
            "--planner",
            "direct",
            "--mcap",
            str(tmp_path / "missing" / "x.mcap"),
        ]
    )
    assert code == 2 and "does not exist" in capsys.readouterr().err


def test_missing_extra_names_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "mcap.writer", None)
    with pytest.raises(GroupnavError, match=r"pip install 'groupnav\[foxglove\]'"):
        McapRecorder(tmp_path / "x.mcap")
