"""Every number checked at the edge: NaN, infinities and values out of range are refused
with one line naming the flag or field (exit 2), before anything runs."""

import pytest

from groupnav.cli import main


def _exit(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exit_:  # argparse's refusals
        return exit_.code


SIM = ["--scenario", "paper-2groups"]
TRACK = ["sim", "track-eval", *SIM, "--duration", "1"]
NAV = ["nav", "run", *SIM, "--planner", "direct", "--episodes", "1"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["sim", "run", *SIM, "--duration", "nan"], "--duration: expected a finite number > 0 and <= 3600, got 'nan'"),
        (
            ["sim", "run", *SIM, "--duration", "1e308"],
            "--duration: expected a finite number > 0 and <= 3600, got '1e308'",
        ),
        (["sim", "run", *SIM, "--duration", "inf"], "--duration: expected a finite number > 0 and <= 3600, got 'inf'"),
        (["sim", "check", *SIM, "--duration", "0"], "--duration: expected a finite number > 0 and <= 3600, got '0'"),
        (
            ["sim", "check", "--scenario", "random", "--groups", "2", "--group-size", "2", "--area", "3000", "10"],
            "--area: expected a finite number > 0.5 and <= 1000, got '3000'",
        ),
        (["sim", "check", "--scenario", "random", "--groups", "2000", "--group-size", "1"], "at most 1000 people"),
        (["sim", "check", *SIM, "--area", "30", "10"], "--groups/--group-size/--area only apply to --scenario random"),
        ([*TRACK, "--radius", "-1"], "--radius: expected a finite number > 0, got '-1'"),
        ([*TRACK, "--radius", "nan"], "--radius: expected a finite number > 0, got 'nan'"),
        ([*TRACK, "--threshold", "-1"], "--threshold: expected a finite number > 0, got '-1'"),
        ([*TRACK, "--range-noise", "inf"], "lidar.noise_std must be finite, got inf"),
        ([*TRACK, "--pose-yaw-std-deg", "nan"], "pose_noise.yaw_std_deg must be >= 0, got nan"),
        ([*NAV, "--disturbance-window", "nan"], "--disturbance-window: expected a finite number >= 0, got 'nan'"),
        ([*NAV, "--set", "spacetime.horizon=inf"], "--set spacetime.horizon=inf: expected a float (not nan or inf)"),
        ([*NAV, "--set", "local.max_speed=nan"], "--set local.max_speed=nan: expected a float (not nan or inf)"),
        (
            ["nav", "run", "--scenario", "random", "--planner", "direct"],
            "scenario 'random' is drawn only by `groupnav sim`",
        ),
        (["replay", "x.bag", "--goal", "nan", "1"], "--goal: expected a finite number, got 'nan'"),
        ([*NAV[:-1], "1000000000"], "--episodes must be in 1 … 1000000 and --workers in 1 … 1024"),
        ([*NAV, "--workers", "100000"], "got 1 and 100000"),
        (["nav", "table", "--episodes", "0"], "--episodes must be in 1 … 1000000"),
    ],
)
def test_refused_by_name_with_exit_2(argv, message, capsys):
    assert _exit(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len([line for line in err.splitlines() if "error" in line]) == 1


def test_random_is_not_offered_where_it_is_refused(capsys):
    assert _exit(["nav", "run", "--scenario", "random", "--planner", "direct"]) == 2
    offered = capsys.readouterr().err.rpartition("one of ")[2]
    assert "paper-2groups" in offered and "random" not in offered


@pytest.mark.parametrize(
    "argv, message",
    [
        ([*TRACK, "--set", "log_len=1000000000"], "tracker.log_len must be <= 10000, got 1000000000"),
        ([*TRACK, "--set", "history_len=100000"], "tracker.history_len must be <= 1000, got 100000"),
    ],
)
def test_sizes_that_would_exhaust_memory_are_refused(argv, message, capsys):
    assert _exit(argv) == 2 and message in capsys.readouterr().err


def test_a_lidar_of_too_many_beams_is_refused():
    from groupnav.errors import GroupnavError
    from groupnav.sim.lidar import LidarConfig

    with pytest.raises(GroupnavError, match="makes more than 100000 beams"):
        LidarConfig(resolution_deg=1e-9)


def test_check_ranges_refuses_nan_and_infinities_in_every_field_it_names():
    from dataclasses import dataclass

    from groupnav.errors import GroupnavError, check_ranges

    @dataclass
    class Config:
        rate: float = 1.0
        gap: float = 0.0
        offset: float = -2.0
        off: float | None = None

    def check(**values):
        check_ranges(
            Config(**values),
            "cfg",
            positive=("rate", "off"),
            non_negative=("gap",),
            finite=("offset",),
            at_most={"rate": 10.0, "offset": 5.0},
        )

    check()
    check(off=3.0, offset=-1e300)
    for values, message in [
        ({"rate": float("inf")}, "cfg.rate must be <= 10, got inf"),
        ({"rate": float("nan")}, "cfg.rate must be > 0, got nan"),
        ({"gap": float("inf")}, "cfg.gap must be finite, got inf"),
        ({"offset": float("-inf")}, "cfg.offset must be finite, got -inf"),
        ({"offset": float("nan")}, "cfg.offset must be <= 5, got nan"),
        ({"offset": 6.0}, "cfg.offset must be <= 5, got 6.0"),
        ({"off": float("inf")}, "cfg.off must be finite, got inf"),
    ]:
        with pytest.raises(GroupnavError, match=message.replace(".", r"\.")):
            check(**values)
