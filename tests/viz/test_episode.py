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
