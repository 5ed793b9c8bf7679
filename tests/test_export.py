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
        assert {k: types[k] for k in got} == {
            "/stable_transport/path": "nav_msgs/msg/Path",
            "/stable_transport/pose": "geometry_msgs/msg/PoseStamped",
            "/stable_transport/twist": "geometry_msgs/msg/TwistStamped"}
        for con, stamp, raw in reader.messages():
            if con.topic in got:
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
        (tmp_path / d).mkdir()  # export creates the bag directory, not the tree to it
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


# --- issue 19: a bag RViz2 and Foxglove show as is; --out; stamps ----------------------------

@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_bag_has_tf_odometry_markers_and_a_multidof_trajectory(planned, tmp_path, capsys,
                                                                storage):
    """Read back with rosbags' own reader, both storages: /tf (map -> pusher per row, pusher ->
    each part), nav_msgs/Odometry, a MarkerArray of the pusher, parts, obstacles and
    workspace, and a trajectory_msgs/MultiDOFJointTrajectory; every stamp shifted by
    --stamp-offset."""
    pytest.importorskip("rosbags")
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from stable_transport.scenario import load_scenario

    bag = tmp_path / "bag"
    offset = 1_700_000_000.25
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "ros2-bag",
                 "--out", str(bag), "--storage", storage, "--stamp-offset", str(offset)]) == 0
    suffix = {"sqlite3": ".db3", "mcap": ".mcap"}[storage]
    assert sorted(p.name for p in bag.iterdir()) == ["bag" + suffix, "metadata.yaml"]
    assert f"storage_identifier: {storage}" in (bag / "metadata.yaml").read_text()
    csv = read_csv(planned)
    n = len(csv["t"])
    sc = load_scenario(OPEN_FLOOR)
    n_parts, n_obstacles = sc.assembly.n_parts, len(sc.planning.obstacles)
    ns = np.rint(csv["t"] * 1e9).astype(np.int64) + 1_700_000_000 * 10**9 + 250_000_000
    msgs: dict = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {"/tf": "tf2_msgs/msg/TFMessage",
                         "/stable_transport/odom": "nav_msgs/msg/Odometry",
                         "/stable_transport/markers": "visualization_msgs/msg/MarkerArray",
                         "/stable_transport/path": "nav_msgs/msg/Path",
                         "/stable_transport/pose": "geometry_msgs/msg/PoseStamped",
                         "/stable_transport/twist": "geometry_msgs/msg/TwistStamped",
                         "/stable_transport/trajectory":
                             "trajectory_msgs/msg/MultiDOFJointTrajectory"}
        for con, stamp, raw in reader.messages():
            msgs.setdefault(con.topic, []).append((stamp, reader.deserialize(raw, con.msgtype)))
    tf = msgs["/tf"]
    assert [s for s, _ in tf] == list(ns)
    for k, (stamp, m) in enumerate(tf):
        first, *parts = m.transforms
        assert (first.header.frame_id, first.child_frame_id) == ("map", "pusher")
        assert first.header.stamp.sec * 10**9 + first.header.stamp.nanosec == stamp
        tr = first.transform.translation
        assert (tr.x, tr.y) == pytest.approx((0.01 * csv["x"][k], 0.01 * csv["y"][k]),
                                             abs=1e-12)
        rot = first.transform.rotation
        assert _wrap(2 * math.atan2(rot.z, rot.w) - csv["theta"][k]) == pytest.approx(0,
                                                                                abs=1e-9)
        assert [(p.header.frame_id, p.child_frame_id) for p in parts] == [
            ("pusher", f"part_{i}") for i in range(n_parts)]
    odom = msgs["/stable_transport/odom"]
    assert len(odom) == n
    for k, (stamp, m) in enumerate(odom):
        assert stamp == ns[k] and (m.header.frame_id, m.child_frame_id) == ("map", "pusher")
        assert m.pose.pose.position.x == pytest.approx(0.01 * csv["x"][k], abs=1e-12)
        assert (m.twist.twist.linear.x, m.twist.twist.angular.z) == pytest.approx(
            (0.01 * csv["vx"][k], csv["w"][k]), rel=1e-12, abs=1e-15)
    ((stamp, markers),) = msgs["/stable_transport/markers"]
    assert stamp == ns[0]
    kinds = [(mk.ns, mk.header.frame_id) for mk in markers.markers]
    assert kinds == [("pusher", "pusher")] + [("parts", f"part_{i}") for i in range(n_parts)] \
        + [("obstacles", "map")] * n_obstacles + [("workspace", "map")]
    for mk in markers.markers:
        assert mk.type == 4 and len(mk.points) >= 4  # a closed line strip
        assert (mk.points[0].x, mk.points[0].y) == (mk.points[-1].x, mk.points[-1].y)
    pusher = np.asarray(sc.assembly.pusher.polygon, float) * 0.01
    assert np.allclose([(p.x, p.y) for p in markers.markers[0].points[:-1]], pusher,
                       rtol=0, atol=1e-15)
    ((stamp, traj),) = msgs["/stable_transport/trajectory"]
    assert stamp == ns[0] and list(traj.joint_names) == ["pusher"] and len(traj.points) == n
    for k, point in enumerate(traj.points):
        tfs = point.time_from_start.sec * 10**9 + point.time_from_start.nanosec
        assert tfs == ns[k] - ns[0]
        assert point.transforms[0].translation.y == pytest.approx(0.01 * csv["y"][k],
                                                                  abs=1e-12)
        assert point.velocities[0].angular.z == pytest.approx(csv["w"][k], rel=1e-12,
                                                              abs=1e-15)


def test_stamps_past_what_a_ros_time_holds_are_one_line(tmp_path, capsys):
    """t = 2.3e10 s overflowed int64 nanoseconds (RuntimeWarning, internal error); a stamp
    must fit builtin_interfaces/Time (int32 seconds)."""
    pytest.importorskip("rosbags")
    from stable_transport.planners.export import MAX_STAMP, Track, export

    def track(t_end):
        t = np.array([0.0, t_end])
        return Track(t=t, poses=np.zeros((2, 3)), twists=np.zeros((2, 3)),
                     labels=np.array(["P", "P"]), margins=np.ones(2), segments=np.zeros(2, int),
                     frame="map", scenario="s", assembly_hash="h", source="traj.csv",
                     metres_per_unit=1.0)

    from stable_transport.errors import ScenarioError

    with pytest.raises(ScenarioError, match="int32 seconds") as err:
        export(track(2.3e10), "ros2-bag", tmp_path / "bag")
    assert "traj.csv" in str(err.value) and "row 2" in str(err.value)
    with pytest.raises(ScenarioError, match="stamp-offset 1"):
        export(track(float(MAX_STAMP)), "ros2-bag", tmp_path / "bag", stamp_offset=1.0)
    assert not (tmp_path / "bag").exists()
    assert export(track(float(MAX_STAMP)), "ros2-bag", tmp_path / "bag")


def test_out_dash_is_standard_output_and_no_tree_is_created(planned, tmp_path, capsys):
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", "-"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# timestamp tx ty tz qx qy qz qw\n")
    assert len(out.splitlines()) == len(read_csv(planned)["t"]) + 1
    assert not Path("-").exists()
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "json",
                 "--out", "-"]) == 0
    assert json.loads(capsys.readouterr().out)["units"]["length"] == "m"
    deep = tmp_path / "no" / "such" / "dir" / "x.tum"
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", str(deep)]) == 2
    _one_line_error(capsys, "--out", "does not exist")
    assert not (tmp_path / "no").exists()
    if __import__("importlib").util.find_spec("rosbags"):
        assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "ros2-bag",
                     "--out", str(tmp_path / "no" / "bag")]) == 2
        _one_line_error(capsys, "--out", "does not exist")
        assert not (tmp_path / "no").exists()
        assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "ros2-bag",
                     "--out", "-"]) == 2
        _one_line_error(capsys, "--out", "directory")


def test_staging_never_touches_what_the_run_did_not_create(planned, tmp_path, capsys):
    """``export --out DIR/t.tum`` deleted any DIR/.staging-* (issue 20 High-11), and
    ``--out .staging-x.json`` was an internal error (Low-2)."""
    import os

    mine = tmp_path / ".staging-mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("user data")
    (tmp_path / ".staging-file").write_text("also user data")
    dead = tmp_path / ".staging-999999999-left"  # a killed run's stage: marker, process gone
    dead.mkdir()
    (dead / ".stable-transport-stage").write_text(
        f"stable-transport staging 999999999 {os.getuid()}\n")
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "tum",
                 "--out", str(tmp_path / "t.tum")]) == 0
    assert (mine / "notes.txt").read_text() == "user data"
    assert (tmp_path / ".staging-file").read_text() == "also user data"
    assert not dead.exists()
    assert main(["export", str(planned), "--scenario", OPEN_FLOOR, "--format", "json",
                 "--out", str(tmp_path / ".staging-x.json")]) == 0
    assert json.loads((tmp_path / ".staging-x.json").read_text())["version"] == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        ".staging-file", ".staging-mine", ".staging-x.json", "t.tum"]
