"""``--backend ray`` against a real local Ray (two CPUs): the serial run's episodes, seed by
seed; and the user's mistakes around it refused in one line."""

import json
import socket
from dataclasses import replace

import pytest

from groupnav.cli import main
from groupnav.nav.experiments import run_experiment
from groupnav.sim.scenario import load_scenario

ray = pytest.importorskip("ray", reason="Ray is not installed: pip install 'groupnav[ray]'")


@pytest.fixture
def no_ray_address(monkeypatch):
    """No cluster named, so the run starts its own local Ray; stopped afterwards."""
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    yield
    ray.shutdown()


def _episodes(folder) -> list[dict]:
    """The records of a run without their timings, which no two runs share."""
    (path,) = folder.glob("*_episodes.jsonl")
    return [{k: v for k, v in json.loads(line).items() if k != "timing_ms"} for line in path.read_text().splitlines()]


def test_ray_gives_the_serial_episodes_seed_by_seed(no_ray_address, tmp_path):
    # a planner with a network, so that torch runs in Ray's workers too
    scenario = replace(load_scenario("paper-2groups"), duration=1.5)
    serial = run_experiment(scenario, "group-navigan", 2, seed=3, out=tmp_path / "serial", progress=False)
    on_ray = run_experiment(
        scenario, "group-navigan", 2, seed=3, workers=2, backend="ray", out=tmp_path / "ray", progress=False
    )
    assert ray.cluster_resources()["CPU"] == 2  # the local Ray it started has --workers CPUs
    episodes = _episodes(tmp_path / "ray")
    assert [e["seed"] for e in episodes] == [3, 4] and {e["status"] for e in episodes} == {"ok"}
    assert episodes == _episodes(tmp_path / "serial")
    assert on_ray == serial


def _closed_port() -> int:
    """A local port that nothing listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_ray_address_is_a_one_line_error(monkeypatch, capsys):
    assert not ray.is_initialized()
    address = f"127.0.0.1:{_closed_port()}"
    monkeypatch.setenv("RAY_ADDRESS", address)
    code = main(
        [
            "nav",
            "run",
            "--scenario",
            "paper-2groups",
            "--planner",
            "direct",
            "--episodes",
            "2",
            "--workers",
            "2",
            "--backend",
            "ray",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert f"RAY_ADDRESS={address}: cannot reach a Ray cluster there" in err
    assert not ray.is_initialized()
