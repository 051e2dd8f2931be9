import json
from pathlib import Path

from groupnav.cli import main

TINY = (
    'name = "tiny"\nduration = 2.0\n[area]\nwidth = 12.0\nheight = 6.0\n'
    "[robot]\nstart = [1.0, 3.0]\ngoal = [10.0, 3.0]\n"
    "[[groups]]\nsize = 2\nstart = [8.0, 4.0]\ngoal = [1.0, 4.0]\n"
)


def test_demo_writes_figure_gif_and_metrics(tmp_path, capsys):
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(TINY)
    out = tmp_path / "demo"
    code = main(["demo", "--scenario", str(scenario), "--planners", "direct,cv", "--out", str(out), "--json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and result["out_dir"] == str(out)
    names = {Path(f).name for f in result["files"]}
    assert names == {
        "trajectories.png",
        "episode_cv.gif",
        "episode_cv.mp4",
        "metrics.md",
        "metrics.json",
    }  # mp4: dev extra
    assert all(Path(f).stat().st_size > 0 for f in result["files"])
    assert set(result["metrics"]) == {"direct", "cv"} and "collisions" in result["metrics"]["direct"]
    code = main(["demo", "--planners", "direct,teleport", "--out", str(out)])
    assert code == 2 and "valid: direct" in capsys.readouterr().err
