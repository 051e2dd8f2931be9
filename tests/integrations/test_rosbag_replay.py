"""ROS bag replay: bags written here from the simulator (ROS 1 and ROS 2), replayed, tracks checked
against the simulator's walkers."""

import csv
import json
import math
import sys

import numpy as np
import pytest

from groupnav.cli import main
from groupnav.core.motion import Command
from groupnav.errors import GroupnavError
from groupnav.integrations.rosbag import LASER_SCAN, ODOMETRY, read_map
from groupnav.sim.scenario import load_scenario
from groupnav.sim.world import World

pytest.importorskip("rosbags", reason="needs the rosbags extra: pip install 'groupnav[rosbags]'")
from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

START_NS = 1_700_000_000 * 10**9  # bag stamps are wall-clock times
STEPS = 40  # 4 s at 10 Hz


def write_bag(path, kind):
    """The robot of paper-2groups driving at 0.6 m/s for 4 s: its scans and odometry in a bag
    (``kind`` ros1, ros2 (SQLite) or ros2-mcap). Returns the simulator's truth per step."""
    ros1 = kind == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    t = store.types
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    world = World(load_scenario("paper-2groups"), seed=0)
    truth = []
    storage = StoragePlugin.MCAP if kind == "ros2-mcap" else StoragePlugin.SQLITE3
    with Writer1(path) if ros1 else Writer2(path, version=9, storage_plugin=storage) as writer:
        scans = writer.add_connection("/front/scan", LASER_SCAN, typestore=store)
        odom = writer.add_connection("/odom", ODOMETRY, typestore=store)
        for k in range(STEPS):
            scan = world.scan()
            ns = START_NS + round(scan.stamp * 1e9)

            def header(frame, ns=ns, k=k):  # used within this step only
                stamp = t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
                return t["std_msgs/msg/Header"](**({"seq": k} if ros1 else {}), stamp=stamp, frame_id=frame)

            laser = t[LASER_SCAN](
                header("laser"),
                float(scan.angles[0]),
                float(scan.angles[-1]),
                float(scan.angles[1] - scan.angles[0]),
                0.0,
                0.1,
                0.05,
                scan.range_max,
                scan.ranges.astype(np.float32),
                np.zeros(0, np.float32),
            )
            x, y, yaw = scan.pose
            vec, quat = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
            pose = t["geometry_msgs/msg/Pose"](
                t["geometry_msgs/msg/Point"](x, y, 0.0), quat(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
            )
            twist = t["geometry_msgs/msg/Twist"](vec(world.robot.v, 0.0, 0.0), vec(0.0, 0.0, world.robot.omega))
            message = t[ODOMETRY](
                header("odom"),
                "base_link",
                t["geometry_msgs/msg/PoseWithCovariance"](pose, np.zeros(36)),
                t["geometry_msgs/msg/TwistWithCovariance"](twist, np.zeros(36)),
            )
            writer.write(odom, ns, serialize(message, ODOMETRY))
            writer.write(scans, ns, serialize(laser, LASER_SCAN))
            truth.append(world.ground_truth())
            world.step(Command(0.6, 0.0))
    return truth


@pytest.mark.parametrize("kind", ["ros1", "ros2", "ros2-mcap"])
def test_replay_finds_the_walkers(tmp_path, capsys, kind):
    bag = tmp_path / ("run.bag" if kind == "ros1" else "run")
    truth = write_bag(bag, kind)
    out = tmp_path / "out"
    code = main(
        [
            "replay",
            str(bag),
            "--scan-topic",
            "/front/scan",
            "--odom-topic",
            "/odom",
            "--goal",
            "19",
            "5",
            "--map",
            "paper-2groups",
            "--out",
            str(out),
            "--json",
        ]
    )
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["format"] == kind[:4] and summary["map_segments"] == 4
    assert summary["scans"] == summary["scans_replayed"] == summary["odometry"] == STEPS
    assert summary["predictor_plans"] >= 5 and summary["max_groups"] >= 1
    assert summary["duration_s"] == pytest.approx(3.9, abs=1e-6)

    with (out / "tracks.csv").open() as f:
        rows = list(csv.DictReader(f))
    last = max(float(r["stamp"]) for r in rows)
    assert last == pytest.approx(START_NS * 1e-9 + 3.9)
    found = np.array([[float(r["x"]), float(r["y"])] for r in rows if float(r["stamp"]) == last])
    gt = truth[-1]
    near = gt.positions[np.linalg.norm(gt.positions - gt.robot_pose[:2], axis=1) < 10.0]
    assert len(near) >= 4
    miss = np.linalg.norm(near[:, None] - found[None], axis=-1).min(axis=1)
    assert (miss < 0.4).all(), miss  # every walker within 10 m has a track on it

    plans = [json.loads(line) for line in (out / "plans.jsonl").read_text().splitlines()]
    assert len(plans) == summary["plans"] and plans[-1]["source"] in ("predictor", "following")
    assert len(plans[-1]["predicted_path"]) == 8 and len(plans[-1]["waypoint"]) == 2
    grouped = {int(r["track_id"]) for r in rows if float(r["stamp"]) == last and r["group"] != "-1"}
    assert grouped == {i for g in plans[-1]["groups"] for i in g}


def test_text_output_and_bad_input(tmp_path, capsys):
    bag = tmp_path / "run.bag"
    write_bag(bag, "ros1")
    code = main(["replay", str(bag), "--scan-topic", "/front/scan", "--goal", "19", "5", "--out", str(tmp_path / "o")])
    assert code == 0 and "scans_replayed" in capsys.readouterr().out  # no map: every return a candidate

    code = main(["replay", str(bag), "--goal", "19", "5"])  # default --scan-topic /scan is not in it
    err = capsys.readouterr().err
    assert code == 2 and "no topic '/scan' (--scan-topic)" in err and "/front/scan (sensor_msgs/msg/LaserScan)" in err
    code = main(["replay", str(bag), "--scan-topic", "/odom", "--goal", "19", "5"])
    assert code == 2 and "expected sensor_msgs/msg/LaserScan" in capsys.readouterr().err
    code = main(["replay", str(tmp_path / "none.bag"), "--goal", "1", "1"])
    assert code == 2 and "not found" in capsys.readouterr().err
    junk = tmp_path / "junk.bag"
    junk.write_text("not a bag")
    code = main(["replay", str(junk), "--goal", "1", "1"])
    assert code == 2 and "not a readable ROS bag" in capsys.readouterr().err
    junk.write_bytes(bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8)))  # random bytes
    code = main(["replay", str(junk), "--goal", "1", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and f"{junk}: not a readable ROS bag: 'utf-8' codec" in err
    folder = tmp_path / "ros2"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: [open\n  : : x\n")
    code = main(["replay", str(folder), "--goal", "1", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "not a readable ROS bag: Could not load YAML" in err


def test_map_file(tmp_path):
    walls = tmp_path / "walls.txt"
    walls.write_text("# the corridor\n0 0 20 0\n0,10, 20,10  # north wall\n\n")
    assert read_map(walls).segments.tolist() == [[[0, 0], [20, 0]], [[0, 10], [20, 10]]]
    assert len(read_map(None).segments) == 0
    walls.write_text("0 0 20\n")
    with pytest.raises(GroupnavError, match=r"walls.txt:1: expected a segment as 4 numbers"):
        read_map(walls)
    with pytest.raises(GroupnavError, match="map file .*missing.txt not found"):
        read_map(tmp_path / "missing.txt")


def test_missing_extra_names_it(tmp_path, monkeypatch):
    from groupnav.integrations.rosbag import replay_bag

    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    with pytest.raises(GroupnavError, match=r"pip install 'groupnav\[rosbags\]'"):
        replay_bag(tmp_path / "x.bag", "/scan", "/odom", np.zeros(2), read_map(None))
