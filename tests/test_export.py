"""``stable-transport export``: ROS 2 bag, TUM and JSON in metres and radians (REP 103).

A planned open-floor trajectory (units cm) is exported and read back: the bag with rosbags'
AnyReader (poses, quaternions, twists and stamps against the CSV), TUM and JSON by parsing
them. Wrong scenarios, malformed or edited CSVs and unknown units are one line and exit 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from stable_transport.cli import main
from stable_transport.trajectory import Trajectory, read_csv

ROOT = Path(__file__).resolve().parents[1]
OPEN_FLOOR = str(ROOT / "scenarios" / "open_floor.yaml")


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plan")
    assert main(["plan", OPEN_FLOOR, "--out", str(out), "--planner", "rrt", "--time-limit",
                 "60", "--seed", "1", "--steps", "1000"]) == 0
    return out / "trajectory.csv"


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def test_ros2_bag_round_trip(planned, tmp_path, capsys):
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / "push_bag"
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "ros2-bag",
                 "--out", str(bag), "--frame", "odom"]) == 0
    assert "cm -> m" in capsys.readouterr().out
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "push_bag.db3"]
    csv = read_csv(planned)
    n = len(csv["t"])
    got: dict = {"/stable_transport/path": [], "/stable_transport/pose": [],
                 "/stable_transport/twist": []}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {"/stable_transport/path": "nav_msgs/msg/Path",
                         "/stable_transport/pose": "geometry_msgs/msg/PoseStamped",
                         "/stable_transport/twist": "geometry_msgs/msg/TwistStamped"}
        for con, stamp, raw in reader.messages():
            got[con.topic].append((stamp, reader.deserialize(raw, con.msgtype)))
    (path_stamp, path_msg), = got["/stable_transport/path"]
    assert path_stamp == 0 and path_msg.header.frame_id == "odom" and len(path_msg.poses) == n
    poses = got["/stable_transport/pose"]
    assert len(poses) == n and len(got["/stable_transport/twist"]) == n
    ns = np.rint(csv["t"] * 1e9).astype(np.int64)
    for k, (stamp, msg) in enumerate(poses):
        h = msg.header
        assert stamp == ns[k] == h.stamp.sec * 10**9 + h.stamp.nanosec
        assert h.frame_id == "odom"
        p, q = msg.pose.position, msg.pose.orientation
        assert (p.x, p.y, p.z) == pytest.approx((0.01 * csv["x"][k], 0.01 * csv["y"][k], 0.0),
                                                abs=1e-12)
        assert (q.x, q.y) == (0.0, 0.0) and q.z ** 2 + q.w ** 2 == pytest.approx(1.0)
        assert _wrap(2 * math.atan2(q.z, q.w) - csv["theta"][k]) == pytest.approx(0, abs=1e-9)
        assert path_msg.poses[k].pose.position.x == p.x
    for k, (stamp, msg) in enumerate(got["/stable_transport/twist"]):
        assert stamp == ns[k] and msg.header.frame_id == "pusher"
        lin, ang = msg.twist.linear, msg.twist.angular
        assert (lin.x, lin.y, ang.z) == pytest.approx(
            (0.01 * csv["vx"][k], 0.01 * csv["vy"][k], csv["w"][k]), rel=1e-12, abs=1e-15)


def test_bag_bytes_repeat(planned, tmp_path):
    pytest.importorskip("rosbags")
    for d in ("a", "b"):
        assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "ros2-bag",
                     "--out", str(tmp_path / d / "bag")]) == 0
    for name in ("metadata.yaml", "bag.db3"):
        assert (tmp_path / "a" / "bag" / name).read_bytes() == \
            (tmp_path / "b" / "bag" / name).read_bytes()


def test_tum_is_metres_and_quaternions(planned, tmp_path):
    out = tmp_path / "traj.tum"
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "# timestamp tx ty tz qx qy qz qw"
    data = np.array([[float(v) for v in ln.split()] for ln in lines[1:]])
    csv = read_csv(planned)
    assert data.shape == (len(csv["t"]), 8)
    np.testing.assert_allclose(data[:, 0], csv["t"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(data[:, 1:3], 0.01 * np.column_stack([csv["x"], csv["y"]]),
                               rtol=1e-9, atol=1e-12)
    assert np.all(data[:, 3] == 0) and np.all(data[:, 4:6] == 0)
    np.testing.assert_allclose(np.hypot(data[:, 6], data[:, 7]), 1.0, atol=1e-9)
    np.testing.assert_allclose(_wrap(2 * np.arctan2(data[:, 6], data[:, 7]) - csv["theta"]), 0,
                               atol=1e-8)


def test_json_twists_and_segments(planned, tmp_path):
    out = tmp_path / "traj.json"
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "json",
                 "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    csv = read_csv(planned)
    assert doc["units"] == {"length": "m", "angle": "rad", "time": "s",
                            "metres_per_scenario_unit": 0.01}
    assert doc["frame_id"] == "map" and doc["twist_frame_id"] == "pusher"
    s = doc["samples"]
    assert len(s) == len(csv["t"])
    assert [r["twist"]["vx"] for r in s] == pytest.approx(list(0.01 * csv["vx"]))
    assert [r["twist"]["w"] for r in s] == pytest.approx(list(csv["w"]))
    assert {r["label"] for r in s} == {"P"}
    seg = doc["segments"]
    assert [x["index"] for x in seg] == sorted(set(int(v) for v in csv["segment"]))
    assert sum(x["duration"] for x in seg) == pytest.approx(csv["t"][-1])


def test_units_are_converted(planned, tmp_path, capsys):
    text = Path(OPEN_FLOOR).read_text().replace("length: cm", "length: mm")
    mm = tmp_path / "open_floor_mm.yaml"
    mm.write_text(text)
    out = tmp_path / "mm.tum"
    # the planned file says its lengths are in cm: refused against a mm scenario ...
    assert main(["export", str(planned), "--scenario", str(mm), "--format", "tum",
                 "--out", str(out)]) == 2
    _one_line_error(capsys, "lengths are in cm")
    # ... while a file without the metadata line is refused (issue 20 Medium-11) or, with
    # --force, read in the scenario's unit
    bare = tmp_path / "bare.csv"
    bare.write_text("".join(ln for ln in planned.read_text().splitlines(keepends=True)
                            if not ln.startswith("#")))
    assert main(["export", str(bare), "--scenario", str(mm), "--format", "tum",
                 "--out", str(out)]) == 2
    _one_line_error(capsys, "no metadata line", "--force")
    assert main(["export", str(bare), "--scenario", str(mm), "--format", "tum",
                 "--out", str(out), "--force"]) == 0
    row = [float(v) for v in out.read_text().splitlines()[1].split()]
    assert row[1:3] == pytest.approx([0.017, 0.017])  # 17 mm, not 17 cm


def test_abstract_units_are_refused(planned, tmp_path, capsys):
    assert main(["export", str(planned), "--scenario", str(ROOT / "scenarios" / "paper_fig9.yaml"),
                 "--format", "tum", "--out", str(tmp_path / "x.tum")]) == 2
    _one_line_error(capsys, "paper_fig9.yaml", "units.length", "m, cm or mm")
    assert not (tmp_path / "x.tum").exists()


def test_csv_of_another_scenario_is_refused(planned, tmp_path, capsys):
    assert main(["export", str(planned), "--scenario", str(ROOT / "scenarios" / "corridor.yaml"),
                 "--format", "json", "--out", str(tmp_path / "x.json")]) == 2
    _one_line_error(capsys, str(planned), "corridor.yaml", "does not belong")


@pytest.mark.parametrize("edit, needle", [
    (lambda rows: rows[:2], "needs at least two"),
    (lambda rows: rows[:1], "needs at least two"),
    (lambda rows: rows[:3] + [rows[3].rsplit(",", 2)[0]] + rows[4:], "fields"),
    (lambda rows: rows[:2] + [rows[2].replace(",", ",abc", 1)] + rows[3:], "not a number"),
    (lambda rows: [rows[0].replace("theta", "heading")] + rows[1:], "unknown column"),
    (lambda rows: rows[:5] + [_shift_x(rows[5])] + rows[6:], "does not follow"),
    (lambda rows: rows[:2] + [rows[2].replace(",P,", ",U,")] + rows[3:], "labelled U"),
])
def test_malformed_or_edited_csv_is_one_line(planned, tmp_path, capsys, edit, needle):
    lines = planned.read_text().splitlines()
    meta = [r for r in lines if r.startswith("#")]  # the metadata line stays; rows are edited
    rows = [r for r in lines if not r.startswith("#")]
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(meta + edit(rows)) + "\n")
    assert main(["export", str(bad), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", str(tmp_path / "x.tum")]) == 2
    _one_line_error(capsys, str(bad), needle)


def _shift_x(row: str) -> str:
    f = row.split(",")
    f[1] = repr(float(f[1]) + 1.0)
    return ",".join(f)


def test_twist_the_classifier_rejects_is_refused(tmp_path, capsys):
    # a consistent CSV that claims P for a pull away from the parts: the classifier says no
    from stable_transport.labels import analyze
    from stable_transport.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "experiment.yaml")  # same fixture, no planning
    pull = np.array([[-1.0, -1.0, 0.0]])
    assert str(analyze(sc.assembly, pull).labels[0]) != "P"
    traj = Trajectory(start=np.zeros(3), twists=pull, durations=np.array([1.0]),
                      labels=np.array(["P"]), margins=np.array([1.0]), dt=0.25)
    csv = traj.write_csv(tmp_path / "pull.csv", assembly=sc.assembly, units=sc.units)
    assert main(["export", str(csv), "--scenario", str(ROOT / "scenarios" / "experiment.yaml"),
                 "--format", "tum", "--out", str(tmp_path / "x.tum")]) == 2
    _one_line_error(capsys, "pull.csv", "classifier")


def test_metadata_line_with_another_assembly_hash(planned, tmp_path, capsys):
    lines = planned.read_text().splitlines(keepends=True)
    assert lines[0].startswith("# stable-transport trajectory 1; assembly ")
    other = tmp_path / "tagged.csv"
    other.write_text("# stable-transport trajectory 1; assembly " + "ab" * 8 + "; length cm\n"
                     + "".join(lines[1:]))
    assert main(["export", str(other), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", str(tmp_path / "x.tum")]) == 2
    _one_line_error(capsys, "another assembly")
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", str(tmp_path / "x.tum")]) == 0


def test_without_rosbags_the_bag_says_how_to_get_it(planned, tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "rosbags.typesys", None)  # import fails
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "ros2-bag",
                 "--out", str(tmp_path / "bag")]) == 2
    _one_line_error(capsys, "--format", "pip install", "[ros]")
    assert not (tmp_path / "bag").exists()


def test_bad_frame_and_out(planned, tmp_path, capsys):
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", str(tmp_path / "x.tum"), "--frame", "/map"]) == 2
    _one_line_error(capsys, "--frame")
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", str(tmp_path)]) == 2
    _one_line_error(capsys, "--out", "directory")
