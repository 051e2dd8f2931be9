"""Nothing lost: episode records reach the disk as each episode ends, an interrupted run
resumes from them, damaged result files are reported and rerun, names stay inside --out."""

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from groupnav.cli import main
from groupnav.errors import GroupnavError
from groupnav.nav.experiments import run_experiment
from groupnav.sim.scenario import load_scenario, parse_scenario

TINY = (
    'name = "tiny"\nduration = 2.0\n[area]\nwidth = 12.0\nheight = 6.0\n'
    "[robot]\nstart = [1.0, 3.0]\ngoal = [10.0, 3.0]\n"
    "[[groups]]\nsize = 2\nstart = [8.0, 4.0]\ngoal = [1.0, 4.0]\n"
)


def _tiny(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def _start(argv: list[str]) -> subprocess.Popen:
    """``groupnav ARGV`` in a subprocess, of this tree's sources."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[2] / "src"), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.Popen(
        [sys.executable, "-m", "groupnav", *argv], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )


def _when_lines(proc: subprocess.Popen, path: Path, lines: int) -> None:
    """Back once ``path`` holds ``lines`` lines, the process still running."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if path.is_file() and len(path.read_text().splitlines()) >= lines:
            break
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be stopped: make it longer"


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    proc.stderr.close()


def test_sigkilled_run_resumes_to_the_uninterrupted_result(tmp_path, capsys):
    """`nav run --out` killed (SIGKILL) after some episodes, rerun: the same summary and
    records as one uninterrupted run; the episodes already on disk are not run again."""
    scenario = _tiny(tmp_path)
    episodes = 12
    argv = ["nav", "run", "--scenario", str(scenario), "--planner", "direct", "--episodes", str(episodes), "--json"]
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    jsonl = killed / "tiny_direct_episodes.jsonl"
    proc = _start([*argv, "--out", str(killed)])
    _when_lines(proc, jsonl, 3)
    _kill(proc)
    assert not (killed / "tiny_direct_summary.json").exists()
    survived = [json.loads(line)["seed"] for line in jsonl.read_text().splitlines() if line.strip()]
    assert 3 <= len(survived) < episodes

    assert main([*argv, "--out", str(killed)]) == 0
    uninterrupted = run_experiment(load_scenario(scenario), "direct", episodes, out=whole, progress=False)
    assert json.loads(capsys.readouterr().out) == uninterrupted
    assert (killed / "tiny_direct_summary.json").read_text() == (whole / "tiny_direct_summary.json").read_text()

    def records(folder):  # the timings differ between runs, the rest does not
        lines = (folder / "tiny_direct_episodes.jsonl").read_text().splitlines()
        return [{k: v for k, v in json.loads(line).items() if k != "timing_ms"} for line in lines]

    assert records(killed) == records(whole)
    assert [r["seed"] for r in records(killed)] == list(range(episodes))


def test_sigkilled_table_resumes_to_the_uninterrupted_report(tmp_path, capsys):
    """`nav table` killed within its second cell, rerun: the same summaries as a sweep never
    interrupted, the first cell reused and the second resumed from its episodes."""
    scenario = _tiny(tmp_path)
    argv = [
        "nav",
        "table",
        "--episodes",
        "8",
        "--planners",
        "direct,cv",
        "--scenarios",
        str(scenario),
        "--doc",
        "",
        "--json",
    ]
    killed = tmp_path / "killed"
    proc = _start([*argv, "--out", str(killed)])
    _when_lines(proc, killed / "tiny_cv_episodes.jsonl", 2)
    _kill(proc)
    first = (killed / "tiny_direct_summary.json").read_text()
    assert not (killed / "tiny_cv_summary.json").exists()
    assert main([*argv, "--out", str(killed)]) == 0
    resumed = json.loads(capsys.readouterr().out)["results"]
    assert (killed / "tiny_direct_summary.json").read_text() == first  # reused, not rewritten
    assert main([*argv, "--out", str(tmp_path / "whole")]) == 0
    assert resumed == json.loads(capsys.readouterr().out)["results"]


def _descendants(pid: int) -> list[int]:
    """The processes under ``pid`` (Linux /proc)."""
    children = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            children.append(int(stat.parent.name))
    return children + [d for c in children for d in _descendants(c)]


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process tree from /proc")
def test_sigterm_stops_the_workers_and_keeps_the_records(tmp_path):
    """SIGTERM to `nav run --workers 2` unwinds like Ctrl-C: exit 143, its joblib workers
    gone, the episodes that ended are on disk for the rerun."""
    jsonl = tmp_path / "out" / "tiny_direct_episodes.jsonl"
    proc = _start(
        [
            "nav",
            "run",
            "--scenario",
            str(_tiny(tmp_path)),
            "--planner",
            "direct",
            "--episodes",
            "40",
            "--workers",
            "2",
            "--out",
            str(tmp_path / "out"),
            "--json",
        ]
    )
    _when_lines(proc, jsonl, 2)
    workers = _descendants(proc.pid)
    assert workers
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 143
    assert "groupnav: terminated" in proc.stderr.read()
    proc.stderr.close()
    deadline = time.monotonic() + 15
    while any(map(_alive, workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(map(_alive, workers))
    assert len(jsonl.read_text().splitlines()) >= 2


def test_resume_skips_seeds_on_disk_and_drops_a_cut_line(tmp_path, monkeypatch, capsys):
    import groupnav.nav.experiments as experiments

    scenario = load_scenario(_tiny(tmp_path))
    full = run_experiment(scenario, "direct", 4, out=tmp_path / "a", progress=False)
    jsonl = tmp_path / "a" / "tiny_direct_episodes.jsonl"
    lines = jsonl.read_text().splitlines()
    jsonl.write_text("\n".join(lines[:2]) + "\n" + lines[2][: len(lines[2]) // 2])  # a crash mid-write
    (tmp_path / "a" / "tiny_direct_summary.json").unlink()
    ran = []
    real = experiments._episode
    monkeypatch.setattr(experiments, "_episode", lambda sc, s, c: ran.append(s) or real(sc, s, c))
    assert run_experiment(scenario, "direct", 4, out=tmp_path / "a", progress=False) == full
    assert ran == [2, 3]
    assert "tiny_direct_episodes.jsonl: 1 damaged line(s)" in capsys.readouterr().err
    assert [json.loads(line)["seed"] for line in jsonl.read_text().splitlines()] == [0, 1, 2, 3]

    ran.clear()  # a complete run of the same configuration and code is not run again
    assert run_experiment(scenario, "direct", 4, out=tmp_path / "a", progress=False) == full and ran == []
    other = run_experiment(replace(scenario, duration=1.5), "direct", 4, out=tmp_path / "a", progress=False)
    assert ran == [0, 1, 2, 3] and other["fingerprint"] != full["fingerprint"]  # another's records are not reused
    assert "4 record(s) of another configuration, code or seed range replaced" in capsys.readouterr().err


@pytest.mark.parametrize("damage", ["cut", "not-a-summary"])
def test_nav_table_reports_a_damaged_summary_and_reruns_its_cell(tmp_path, capsys, damage):
    scenario = _tiny(tmp_path)
    args = [
        "nav",
        "table",
        "--episodes",
        "1",
        "--planners",
        "direct",
        "--scenarios",
        str(scenario),
        "--out",
        str(tmp_path / "runs"),
        "--doc",
        "",
        "--json",
    ]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out)["results"]
    summary = tmp_path / "runs" / "tiny_direct_summary.json"
    text = summary.read_text()
    summary.write_text(text[: len(text) // 2] if damage == "cut" else "[1, 2]")
    assert main(args) == 0
    captured = capsys.readouterr()
    assert f"{summary}: " in captured.err and "running its cell again" in captured.err
    assert json.loads(captured.out)["results"] == first
    assert summary.read_text() == text


@pytest.mark.parametrize("name", ["../../x", "/tmp/x", "a/b", "..", ""])
def test_a_scenario_name_cannot_escape_the_output_folder(tmp_path, name):
    with pytest.raises(GroupnavError, match="'name'"):
        parse_scenario(
            {"name": name, "area": {"width": 10.0, "height": 5.0}, "robot": {"start": [1.0, 2.0], "goal": [9.0, 2.0]}},
            "s.toml",
        )
    scenario = replace(load_scenario(_tiny(tmp_path)), name=name)  # built in Python, not read
    with pytest.raises(GroupnavError, match="cannot name an output file"):
        run_experiment(scenario, "direct", 1, out=tmp_path / "out", progress=False)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == ["tiny.toml"]
