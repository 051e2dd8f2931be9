"""Fuzzing the inputs a user or a sensor hands over: each either gives a valid result (finite
numbers) or a one-line GroupnavError, never another exception, a hang or NaN output.
Bounded: few examples, a deadline each, no example database written."""

import math
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from groupnav.data.trajectories import MAX_COORDINATE, read_trajectory_file
from groupnav.errors import GroupnavError
from groupnav.overrides import coerce_value
from groupnav.perception.detector import detect, scan_fault
from groupnav.perception.types import PriorMap, Scan
from groupnav.sim.scenario import MAX_DURATION, MAX_PEOPLE, MAX_SIDE, parse_scenario, place, tomllib  # tomli on 3.10

FUZZ = settings(
    max_examples=80,
    deadline=2000,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**12), 10**12),
    st.sampled_from([0, 1, -1, 0.5, 1e308, -0.0, 1e-320]),
)
NUMBER_TEXT = st.one_of(NUMBERS.map(str), st.sampled_from(["nan", "inf", "-inf", "1e300", "x", "", "1,5", "0x10"]))


def _one_line(exc: GroupnavError) -> None:
    assert str(exc) and "\n" not in str(exc)


@FUZZ
@given(
    lines=st.lists(
        st.one_of(
            st.tuples(st.integers(0, 10**6), st.integers(0, 50), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)).map(
                lambda v: "\t".join(map(str, v))
            ),
            st.lists(NUMBER_TEXT, min_size=0, max_size=6).map(" ".join),
            st.text(max_size=30),
        ),
        max_size=25,
    )
)
def test_trajectory_reader(tmp_path_factory, lines):
    path = tmp_path_factory.mktemp("traj") / "f.txt"
    path.write_bytes("\n".join(lines).encode("utf-8", "surrogatepass"))  # invalid UTF-8 too
    try:
        data = read_trajectory_file(path)
    except GroupnavError as exc:
        _one_line(exc)
        assert str(exc).startswith(str(path.resolve())) or str(exc).startswith(str(path))
        return
    assert data.rows.shape[1] == 4 and np.isfinite(data.rows).all()
    assert (np.abs(data.rows[:, 2:]) <= MAX_COORDINATE).all()


def mostly(valid: st.SearchStrategy, bad: st.SearchStrategy) -> st.SearchStrategy:
    """``valid`` nine times in ten, else ``bad``: deep fields are reached only past valid ones."""
    return st.integers(0, 9).flatmap(lambda k: bad if k == 0 else valid)


COORD = st.floats(0.3, 5.5)
POINT = mostly(st.lists(COORD, min_size=2, max_size=2), st.lists(NUMBERS, min_size=0, max_size=3))
POSITIVE = mostly(st.floats(0.05, 3.0), NUMBERS)
GROUP = st.fixed_dictionaries(
    {"size": mostly(st.integers(2, 6), st.one_of(NUMBERS, st.just(MAX_PEOPLE + 1)))},
    optional={
        "start": POINT,
        "goal": POINT,
        "heading_deg": mostly(st.floats(-360, 360), NUMBERS),
        "spacing": POSITIVE,
        "radius": mostly(st.tuples(st.floats(0.05, 0.3), st.floats(0.3, 0.5)).map(list), POINT),
        "start_region": mostly(
            st.tuples(COORD, COORD).map(lambda p: [p[0], p[1], p[0] + 0.5, p[1] + 0.5]),
            st.lists(NUMBERS, min_size=4, max_size=4),
        ),
        "speed": st.fixed_dictionaries(
            {}, optional={"mean": POSITIVE, "std": POSITIVE, "min": POSITIVE, "max": POSITIVE}
        ),
    },
)
SCENARIO = st.fixed_dictionaries(
    {
        "area": st.fixed_dictionaries(
            {"width": mostly(st.floats(6, 40), NUMBERS), "height": mostly(st.floats(6, 40), NUMBERS)}
        ),
        "robot": st.fixed_dictionaries(
            {"start": POINT, "goal": POINT}, optional={"radius": POSITIVE, "max_speed": POSITIVE}
        ),
    },
    optional={
        "name": mostly(
            st.from_regex(r"[a-z0-9-]{1,8}", fullmatch=True), st.one_of(st.text(max_size=12), st.just("../x"))
        ),
        "duration": mostly(st.floats(0.1, 60), st.one_of(NUMBERS, st.just(MAX_DURATION + 1))),
        "dt": mostly(st.floats(0.01, 0.1), NUMBERS),
        "seed": mostly(st.integers(0, 100), st.integers(-5, 2**70)),
        "on_goal": mostly(st.sampled_from(["respawn", "leave"]), st.text(max_size=8)),
        "groups": st.lists(GROUP, max_size=3),
        "individuals": st.lists(GROUP, max_size=3),
        "walls": st.lists(st.fixed_dictionaries({"start": POINT, "end": POINT}), max_size=3),
        "colour": st.just("red"),
    },
)


@FUZZ
@given(data=SCENARIO)
def test_scenario_parser_and_placement(data):
    try:
        scenario = parse_scenario(data, "fuzz.toml")
    except GroupnavError as exc:
        _one_line(exc)
        assert str(exc).startswith("fuzz.toml")
        return
    assert 0 < scenario.area[0] <= MAX_SIDE and 0 < scenario.area[1] <= MAX_SIDE
    assert 0 < scenario.duration <= MAX_DURATION and math.isfinite(scenario.dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            placement = place(scenario)
        except GroupnavError as exc:
            _one_line(exc)
            return
    for values in (placement.positions, placement.goals, placement.speeds, placement.radii):
        assert np.isfinite(values).all()


@FUZZ
@given(text=st.text(max_size=200))
def test_scenario_text(text):
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return  # load_scenario reports it as "not valid TOML" (test_scenario)
    try:
        parse_scenario(data, "fuzz.toml")
    except GroupnavError as exc:
        _one_line(exc)


BOX = PriorMap(np.array([[[0, 0], [12, 0]], [[12, 0], [12, 8]], [[12, 8], [0, 8]], [[0, 8], [0, 0]]], float))


@FUZZ
@given(
    beams=st.integers(0, 400),
    start=NUMBERS,
    step=NUMBERS,
    ranges=st.one_of(st.floats(min_value=0, allow_infinity=True), st.just(np.nan)),
    noise=st.integers(0, 2**32 - 1),
    pose=st.lists(st.one_of(st.floats(-20, 20), NUMBERS), min_size=3, max_size=3),
)
def test_detector_on_any_scan(beams, start, step, ranges, noise, pose):
    """Any beam count, angles, pose, and ranges as a LaserScan gives them (>= 0, inf for no
    return, NaN for a bad one): detections with finite positions, none for a faulty scan."""
    with np.errstate(all="ignore"):
        angles = float(start) + float(step) * np.arange(beams)
    rng = np.random.default_rng(noise)
    r = np.where(rng.random(beams) < 0.5, ranges, rng.uniform(0.1, 15, beams))
    scan = Scan(0.0, angles, r, np.array(pose, float), 30.0)
    detections = detect(scan, BOX)
    if scan_fault(scan):
        assert detections == []
    for d in detections:
        assert np.isfinite(d.position).all() and math.isfinite(d.width)


@FUZZ
@given(
    raw=st.one_of(
        NUMBER_TEXT, st.text(st.characters(exclude_characters="\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"), max_size=20)
    ),
    kind=st.sampled_from([float, int, bool, tuple]),
)
def test_set_overrides(raw, kind):
    try:
        value = coerce_value("k", raw, kind)
    except GroupnavError as exc:
        _one_line(exc)
        assert str(exc).startswith(f"--set k={raw}: expected")
        return
    assert isinstance(value, kind)
    if kind in (float, tuple):
        assert all(map(math.isfinite, value if kind is tuple else (value,)))
