from dataclasses import replace

from PIL import Image

from groupnav.nav.loop import NavConfig, run_episode
from groupnav.sim.scenario import load_scenario
from groupnav.viz.episode import animate, plot_trajectories


def test_trajectory_figure_and_gif(tmp_path):
    scenario = replace(load_scenario("paper-2groups"), duration=2.0)
    result = run_episode(scenario, 0, NavConfig(planner="direct", counterfactual=False))
    png = plot_trajectories({"direct": result.trace}, tmp_path / "t.png", scenario.segments(), "test")
    gif = animate(result.trace, tmp_path / "e.gif", result.waypoints, scenario.segments(), every=5)
    assert Image.open(png).size[0] > 500
    with Image.open(gif) as im:
        assert im.n_frames == len(range(0, len(result.trace.robot_xy), 5))


def test_mp4_through_the_extra_and_clear_errors(tmp_path):
    import subprocess

    import imageio_ffmpeg
    import pytest

    from groupnav.errors import GroupnavError

    scenario = replace(load_scenario("paper-2groups"), duration=1.0)
    result = run_episode(scenario, 0, NavConfig(planner="direct", counterfactual=False))
    mp4 = animate(result.trace, tmp_path / "e.mp4", result.waypoints, scenario.segments(), every=2)
    probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-i", str(mp4)], capture_output=True, text=True)
    assert "h264" in probe.stderr and "Video:" in probe.stderr  # ffmpeg reads it back as an H.264 video
    with pytest.raises(GroupnavError, match="expected a .gif or .mp4"):
        animate(result.trace, tmp_path / "e.avi", result.waypoints, scenario.segments())


def test_gif_rings_the_group_followed(tmp_path):
    scenario = replace(load_scenario("paper-2groups"), duration=4.0)
    result = run_episode(scenario, 0, NavConfig(planner="group-navigan", counterfactual=False))
    assert len(result.followed) == len(result.trace.robot_xy)
    counts = [len(f) for f in result.followed]
    assert max(counts) >= 2  # the robot falls in behind the group walking its way
    gif = animate(
        result.trace, tmp_path / "f.gif", result.waypoints, scenario.segments(), every=10, followed=result.followed
    )
    with Image.open(gif) as im:
        assert im.n_frames == len(range(0, len(result.trace.robot_xy), 10))
