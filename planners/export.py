"""``stable-transport export``: a planned trajectory for robots and evaluation tools.

Reads a trajectory CSV written by ``plan`` (:mod:`stable_transport.trajectory`) and the
scenario it was planned for, and writes the pusher's path in metres and radians, REP 103
(x forward, y left, z up; the orientation a quaternion about z,
``(0, 0, sin(theta/2), cos(theta/2))``), stamped by the trajectory's time ``t`` (seconds from
the start of the push):

- ``ros2-bag``: a rosbag2 directory (format version 8, written with the ``rosbags`` package:
  no ROS install; ``--storage sqlite3`` (default) or ``mcap``, Jazzy's default) that RViz2 and
  Foxglove show as it is: ``/tf`` (a ``tf2_msgs/msg/TFMessage`` per CSV row: ``<frame>`` ->
  ``pusher``, and ``pusher`` -> ``part_<i>`` at each part's centroid), ``/stable_transport/odom``
  (a ``nav_msgs/msg/Odometry`` per row: pose in ``<frame>``, body twist in ``pusher``),
  ``/stable_transport/markers`` (one ``visualization_msgs/msg/MarkerArray`` at the first stamp:
  the pusher and the parts as closed line strips locked to their frames, the obstacles and the
  workspace in ``<frame>``), ``/stable_transport/path`` (one ``nav_msgs/msg/Path``),
  ``/stable_transport/pose`` (a ``geometry_msgs/msg/PoseStamped`` per row),
  ``/stable_transport/twist`` (a ``geometry_msgs/msg/TwistStamped`` per row: the body twist,
  in ``pusher``) and ``/stable_transport/trajectory`` (one
  ``trajectory_msgs/msg/MultiDOFJointTrajectory`` for MoveIt / ros2_control: the planar joint
  ``pusher`` with a transform, a velocity and ``time_from_start`` per row). Stamps are the
  trajectory's ``t`` plus ``--stamp-offset`` seconds (tf2 reads a stamp of 0 as "the latest":
  give an offset, e.g. the time of day, to replay it in time); a stamp must fit
  ``builtin_interfaces/Time`` (int32 seconds: below 2^31 s, about 68 years), or the export is
  refused in one line;
- ``tum``: ``t x y z qx qy qz qw`` per row (the TUM RGB-D format that evo and the TUM tools
  read), after a ``#`` header line (``--out -``: to standard output, as for JSON);
- ``json``: one object with the units, frames, every row (pose, quaternion, body twist, label,
  margin) and the segments (twist held, duration).

The scenario is required: it gives the length unit (m, cm or mm; anything else is refused,
since metres cannot be derived from it) and the checks that the CSV belongs to it: the
assembly hash and length unit of the CSV's metadata line (if it has one), the planning start
and goal, the workspace, poses that follow from the twists, and every twist re-labelled P by
the classifier for this assembly (a path is exported only if every push keeps the assembly).
Any failure is one line naming the file (exit status 2). ``--out`` is a new file (or bag
directory) in a directory that exists: no directory tree is created for it.
"""

from __future__ import annotations

import json
import math
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stable_transport.errors import ScenarioError, UsageError
from stable_transport.scenario import METRES_PER_UNIT as METRES
from stable_transport.trajectory import TrajectoryFile, read_trajectory

FORMATS = ("ros2-bag", "tum", "json")
TOPICS = {"tf": "/tf", "odom": "/stable_transport/odom",
          "markers": "/stable_transport/markers", "path": "/stable_transport/path",
          "pose": "/stable_transport/pose", "twist": "/stable_transport/twist",
          "trajectory": "/stable_transport/trajectory"}
STORAGES = ("sqlite3", "mcap")
MAX_STAMP = 2**31 - 1
"""Largest stamp in seconds: ``builtin_interfaces/msg/Time.sec`` is an int32."""
BODY_FRAME = "pusher"
"""Frame of the body twists: the assembly frame, fixed to the pusher."""
BAG_VERSION = 8
"""rosbag2 format version written (rosbags writes 8 or 9; 8 is read by more ROS 2 releases)."""
ROS_HINT = ("the ROS 2 bag writer needs the rosbags package: pip install 'stable-transport[ros]' "
            "(or pip install rosbags)")


@dataclass(frozen=True)
class Track:
    """The exported trajectory in SI units: times (K,), poses (K, 3) in m and rad, body
    twists (K, 3) in m/s and rad/s, labels, margins and segment indices per row."""

    t: np.ndarray
    poses: np.ndarray
    twists: np.ndarray
    labels: np.ndarray
    margins: np.ndarray
    segments: np.ndarray
    frame: str
    scenario: str
    assembly_hash: str
    source: str
    metres_per_unit: float
    bodies: tuple = ()
    """The pusher's then each part's polygon in the pusher frame (m), for the markers."""
    obstacles: tuple = ()
    """The obstacles' polygons in ``frame`` (m)."""
    workspace: np.ndarray | None = None
    """``[[xmin, ymin], [xmax, ymax]]`` in ``frame`` (m)."""

    @property
    def quaternions(self) -> np.ndarray:
        """(K, 4) ``qx, qy, qz, qw``: rotations by theta about z."""
        h = 0.5 * self.poses[:, 2]
        z = np.zeros_like(h)
        return np.column_stack([z, z, np.sin(h), np.cos(h)])


# --- checks ---------------------------------------------------------------------------------

def _length_scale(scenario, file: str) -> float:
    units = dict(getattr(scenario, "units", None) or {})
    unit = units.get("length")
    if unit not in METRES:
        got = f"got {unit!r}" if unit is not None else "it has none"
        raise ScenarioError(f"export writes metres (REP 103) and needs the length unit m, cm or "
                            f"mm; {got}", file=file, key="units.length")
    if units.get("time", "s") != "s":
        raise ScenarioError(f"export needs times in seconds; got {units['time']!r}", file=file,
                            key="units.time")
    return METRES[unit]


def check_trajectory(tf: TrajectoryFile, scenario, *, scenario_file: str) -> None:
    """Refuse (ScenarioError naming the CSV and its line) a CSV that does not fit this
    scenario's planning query (start, goal, workspace) or whose twists are not P for its
    assembly; the reader has checked the format, the kinematics, the assembly hash and the
    unit. Scenario units."""
    from .kinematics import wrap_angle  # noqa: PLC0415

    csv_file, poses = tf.path, tf.poses
    where = f"it does not belong to {scenario_file}"
    size = max(1.0, float(np.abs(poses[:, :2]).max()))
    spec = scenario.planning
    if spec is not None:
        tol = 1e-6 * size
        start = np.asarray(spec.start, float)
        if (np.hypot(*(poses[0, :2] - start[:2])) > tol
                or abs(wrap_angle(poses[0, 2] - start[2])) > 1e-6):
            raise ScenarioError(f"starts at ({poses[0, 0]:.6g}, {poses[0, 1]:.6g}, "
                                f"{math.degrees(poses[0, 2]):.4g} deg), not at the planning "
                                f"start of {scenario_file}; {where}", file=csv_file)
        goal = np.asarray(spec.goal, float)
        ep = float(np.hypot(*(poses[-1, :2] - goal[:2])))
        ea = abs(float(wrap_angle(poses[-1, 2] - goal[2])))
        if ep > spec.goal_tolerance_position * (1 + 1e-6) + tol or \
                ea > spec.goal_tolerance_angle * (1 + 1e-6) + 1e-9:
            raise ScenarioError(f"ends {ep:.4g} / {math.degrees(ea):.3g} deg from the goal of "
                                f"{scenario_file}; {where}", file=csv_file)
        ws = np.asarray(spec.workspace, float)
        out = np.flatnonzero(np.any((poses[:, :2] < ws[0] - tol) | (poses[:, :2] > ws[1] + tol),
                                    axis=1))
        if len(out):
            raise ScenarioError(f"leaves the workspace of {scenario_file}; {where}",
                                file=csv_file, key=tf.line(out[0]))
    _check_certified(tf, scenario)


def _check_certified(tf: TrajectoryFile, scenario) -> None:
    """Every twist of the path is P for this assembly, by the classifier itself."""
    from stable_transport.cache import cached_wrench_cone  # noqa: PLC0415
    from stable_transport.labels import analyze  # noqa: PLC0415

    twists = tf.twists
    labels = np.asarray(tf.columns.get("label", np.full(len(twists), "P")), dtype=str)
    not_p = np.flatnonzero(labels != "P")
    if len(not_p):
        raise ScenarioError(f"labelled {labels[not_p[0]]}: export takes only certified paths "
                            "(every row P)", file=tf.path, key=tf.line(not_p[0]))
    uniq, inverse = np.unique(twists, axis=0, return_inverse=True)
    cached_wrench_cone(scenario.assembly)
    res = analyze(scenario.assembly, uniq)
    lab = np.asarray(res.labels, dtype=str)[np.asarray(inverse).reshape(-1)]
    bad = np.flatnonzero(lab != "P")
    if len(bad):
        raise ScenarioError(f"the classifier labels this row's twist {lab[bad[0]]} for the "
                            "scenario's assembly; the path is not a stable push of it",
                            file=tf.path, key=tf.line(bad[0]))


def load_track(csv_path, scenario, *, frame: str = "map", scenario_file: str = "") -> Track:
    """Read, check and convert a trajectory CSV to SI units (module docstring)."""
    scenario_file = scenario_file or str(getattr(scenario, "path", "") or "the scenario")
    scale = _length_scale(scenario, scenario_file)
    tf = read_trajectory(csv_path, assembly=scenario.assembly, units=scenario.units)
    check_trajectory(tf, scenario, scenario_file=scenario_file)
    cols, poses, twists = tf.columns, tf.poses, tf.twists
    poses[:, :2] *= scale
    twists[:, :2] *= scale
    n = len(poses)
    from .collision import assembly_bodies  # noqa: PLC0415

    spec = scenario.planning
    extra = {"bodies": tuple(np.asarray(b, float) * scale
                             for b in assembly_bodies(scenario.assembly))}
    if spec is not None:
        extra["obstacles"] = tuple(np.asarray(o, float) * scale for o in spec.obstacles)
        extra["workspace"] = np.asarray(spec.workspace, float) * scale
    return Track(**extra, t=np.asarray(cols["t"], float), poses=poses, twists=twists,
                 labels=np.asarray(cols.get("label", np.full(n, "P")), dtype=str),
                 margins=np.asarray(cols.get("margin", np.full(n, np.nan)), float),
                 segments=np.asarray(cols.get("segment", np.zeros(n)), float).astype(int),
                 frame=frame, scenario=scenario.name, assembly_hash=scenario.content_hash,
                 source=tf.path, metres_per_unit=scale)


# --- writers ----------------------------------------------------------------------------------

def _g(x: float) -> str:
    s = f"{float(x):.10g}"
    return "0" if s == "-0" else s


def tum_text(track: Track) -> str:
    """``# timestamp tx ty tz qx qy qz qw`` then one line per row (metres, seconds)."""
    q = track.quaternions
    lines = ["# timestamp tx ty tz qx qy qz qw"]
    for k in range(len(track.t)):
        x, y, _ = track.poses[k]
        lines.append(" ".join(_g(v) for v in (track.t[k], x, y, 0.0, *q[k])))
    return "\n".join(lines) + "\n"


def _num(x: float):
    x = float(x)
    return x if math.isfinite(x) else None


def json_document(track: Track) -> dict:
    """The JSON export (module docstring) as a dict."""
    q = track.quaternions
    samples = [{"t": _num(track.t[k]), "x": _num(track.poses[k, 0]),
                "y": _num(track.poses[k, 1]), "theta": _num(track.poses[k, 2]),
                "qz": _num(q[k, 2]), "qw": _num(q[k, 3]),
                "twist": {"vx": _num(track.twists[k, 0]), "vy": _num(track.twists[k, 1]),
                          "w": _num(track.twists[k, 2])},
                "label": str(track.labels[k]), "margin": _num(track.margins[k]),
                "segment": int(track.segments[k])} for k in range(len(track.t))]
    segments = []
    for s in np.unique(track.segments):
        rows = np.flatnonzero(track.segments == s)
        k0 = int(rows[0])
        nxt = np.flatnonzero(track.segments > s)
        t_end = track.t[nxt[0]] if len(nxt) else track.t[-1]
        segments.append({"index": int(s), "t_start": _num(track.t[k0]),
                         "duration": _num(t_end - track.t[k0]),
                         "twist": {"vx": _num(track.twists[k0, 0]),
                                   "vy": _num(track.twists[k0, 1]),
                                   "w": _num(track.twists[k0, 2])},
                         "label": str(track.labels[k0]), "margin": _num(track.margins[k0])})
    return {"format": "stable-transport trajectory", "version": 1, "scenario": track.scenario,
            "assembly_hash": track.assembly_hash, "source": track.source,
            "frame_id": track.frame, "twist_frame_id": BODY_FRAME,
            "units": {"length": "m", "angle": "rad", "time": "s",
                      "metres_per_scenario_unit": track.metres_per_unit},
            "convention": "REP 103: x forward, y left, z up; quaternion (0, 0, qz, qw) about z; "
                          "twist (vx, vy, w) of the pusher frame, in that frame",
            "samples": samples, "segments": segments}


def _typestore():
    try:
        from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415
    except ImportError:
        raise UsageError(ROS_HINT, argument="--format") from None
    return get_typestore(Stores.ROS2_JAZZY)


def stamps_ns(track: Track, offset: float = 0.0) -> np.ndarray:
    """The stamps in integer nanoseconds, ``t + offset``; a stamp that does not fit
    ``builtin_interfaces/Time`` (int32 seconds) or is negative is a
    :class:`~stable_transport.errors.ScenarioError` naming the file and the time."""
    t = np.asarray(track.t, float) + float(offset)
    bad = np.flatnonzero(~np.isfinite(t) | (t < 0) | (t > MAX_STAMP))
    if len(bad):
        k = int(bad[0])
        raise ScenarioError(f"t = {track.t[k]:.10g} s (+ --stamp-offset {float(offset):g} s) "
                            f"is outside the stamps a ROS 2 message holds (0 to {MAX_STAMP} s, "
                            "int32 seconds); shift or shorten the trajectory",
                            file=track.source, key=f"row {k + 1}")
    whole = math.floor(float(offset))  # in integers: a float sum would round to 1e-7 s
    shift = whole * 10**9 + round((float(offset) - whole) * 1e9)
    return np.rint(np.asarray(track.t, float) * 1e9).astype(np.int64) + np.int64(shift)


def write_bag(track: Track, path, *, storage: str = "sqlite3",
              stamp_offset: float = 0.0) -> Path:
    """A rosbag2 directory at ``path`` (must not exist), topics in :data:`TOPICS` (module
    docstring), ``storage`` one of :data:`STORAGES`."""
    ts = _typestore()
    from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: PLC0415

    if storage not in STORAGES:
        raise UsageError(f"unknown storage {storage!r}; choose {', '.join(STORAGES)}",
                         argument="--storage")
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Duration = T["builtin_interfaces/msg/Duration"]
    Pose, Point = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Point"]
    Quaternion, PoseStamped = T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/PoseStamped"]
    Twist, Vector3 = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/Vector3"]
    TwistStamped, PathMsg = T["geometry_msgs/msg/TwistStamped"], T["nav_msgs/msg/Path"]
    Transform, TransformStamped = (T["geometry_msgs/msg/Transform"],
                                   T["geometry_msgs/msg/TransformStamped"])
    TFMessage, Odometry = T["tf2_msgs/msg/TFMessage"], T["nav_msgs/msg/Odometry"]
    PoseCov, TwistCov = (T["geometry_msgs/msg/PoseWithCovariance"],
                         T["geometry_msgs/msg/TwistWithCovariance"])
    Marker = T["visualization_msgs/msg/Marker"]
    MarkerArray = T["visualization_msgs/msg/MarkerArray"]
    ColorRGBA = T["std_msgs/msg/ColorRGBA"]
    Traj = T["trajectory_msgs/msg/MultiDOFJointTrajectory"]
    TrajPoint = T["trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"]
    ns = stamps_ns(track, stamp_offset)
    t0 = int(ns[0])
    q = track.quaternions

    def stamp(n: int):
        return Time(sec=int(n // 10**9), nanosec=int(n % 10**9))

    def header(k: int, frame: str):
        return Header(stamp=stamp(ns[k]), frame_id=frame)

    def quat(k: int):
        return Quaternion(x=0.0, y=0.0, z=float(q[k, 2]), w=float(q[k, 3]))

    def pose(k: int):
        return Pose(position=Point(x=float(track.poses[k, 0]), y=float(track.poses[k, 1]), z=0.0),
                    orientation=quat(k))

    def twist(k: int):
        return Twist(linear=Vector3(x=float(track.twists[k, 0]), y=float(track.twists[k, 1]),
                                    z=0.0),
                     angular=Vector3(x=0.0, y=0.0, z=float(track.twists[k, 2])))

    def transform(k: int):
        return Transform(translation=Vector3(x=float(track.poses[k, 0]),
                                             y=float(track.poses[k, 1]), z=0.0),
                         rotation=quat(k))

    parts = [np.asarray(b, float) for b in track.bodies[1:]]
    origins = [b.mean(axis=0) if len(b) else np.zeros(2) for b in parts]
    still = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)

    def part_transforms(k: int):
        return [TransformStamped(header=header(k, BODY_FRAME), child_frame_id=f"part_{i}",
                                 transform=Transform(translation=Vector3(
                                     x=float(o[0]), y=float(o[1]), z=0.0), rotation=still))
                for i, o in enumerate(origins)]

    zero_cov = np.zeros(36)
    poses = [PoseStamped(header=header(k, track.frame), pose=pose(k)) for k in range(len(ns))]
    storage_plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=BAG_VERSION, storage_plugin=storage_plugin) as w:
        con = {key: w.add_connection(TOPICS[key], typ.__msgtype__, typestore=ts)
               for key, typ in (("tf", TFMessage), ("odom", Odometry),
                                ("markers", MarkerArray), ("path", PathMsg),
                                ("pose", PoseStamped), ("twist", TwistStamped),
                                ("trajectory", Traj))}

        def put(key: str, n: int, msg) -> None:
            w.write(con[key], int(n), ts.serialize_cdr(msg, msg.__msgtype__))

        put("markers", t0, MarkerArray(markers=_markers(track, header(0, track.frame),
                                                        Marker, Pose, Point, Vector3,
                                                        ColorRGBA, Duration, T, origins)))
        put("path", t0, PathMsg(header=header(0, track.frame), poses=poses))
        points = [TrajPoint(transforms=[transform(k)], velocities=[twist(k)], accelerations=[],
                            time_from_start=_duration(Duration, int(ns[k]) - t0))
                  for k in range(len(ns))]
        put("trajectory", t0, Traj(header=header(0, track.frame), joint_names=[BODY_FRAME],
                                   points=points))
        for k, msg in enumerate(poses):
            put("tf", ns[k], TFMessage(transforms=[
                TransformStamped(header=header(k, track.frame), child_frame_id=BODY_FRAME,
                                 transform=transform(k)), *part_transforms(k)]))
            put("odom", ns[k], Odometry(header=header(k, track.frame),
                                        child_frame_id=BODY_FRAME,
                                        pose=PoseCov(pose=pose(k), covariance=zero_cov),
                                        twist=TwistCov(twist=twist(k), covariance=zero_cov)))
            put("pose", ns[k], msg)
            put("twist", ns[k], TwistStamped(header=header(k, BODY_FRAME), twist=twist(k)))
    return Path(path)


def _duration(Duration, n: int):
    return Duration(sec=int(n // 10**9), nanosec=int(n % 10**9))


def _markers(track: Track, head, Marker, Pose, Point, Vector3, ColorRGBA, Duration, T,
             origins) -> list:
    """The MarkerArray's markers: pusher (in ``pusher``), each part (in ``part_<i>``, about
    its centroid), each obstacle and the workspace (in the track's frame), as closed line
    strips (``LINE_STRIP`` = 4), 1 cm wide, shown until replaced (lifetime 0)."""
    def strip(ns_name, ident, frame, polygon, rgba, locked):
        pts = [Point(x=float(x), y=float(y), z=0.0) for x, y in polygon]
        if pts:
            pts.append(pts[0])
        return Marker(
            header=type(head)(stamp=head.stamp, frame_id=frame), ns=ns_name, id=ident,
            type=4, action=0, pose=Pose(position=Point(x=0.0, y=0.0, z=0.0),
                                        orientation=T["geometry_msgs/msg/Quaternion"](
                                            x=0.0, y=0.0, z=0.0, w=1.0)),
            scale=Vector3(x=0.01, y=0.0, z=0.0), color=ColorRGBA(r=rgba[0], g=rgba[1],
                                                                 b=rgba[2], a=rgba[3]),
            lifetime=Duration(sec=0, nanosec=0), frame_locked=locked, points=pts, colors=[],
            texture_resource="", texture=T["sensor_msgs/msg/CompressedImage"](
                header=type(head)(stamp=head.stamp, frame_id=""), format="",
                data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](filename="",
                                                           data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)

    out = []
    if track.bodies:
        out.append(strip("pusher", 0, BODY_FRAME, track.bodies[0], (0.2, 0.4, 0.9, 1.0), True))
    for i, (body, o) in enumerate(zip(track.bodies[1:], origins, strict=True)):
        out.append(strip("parts", i, f"part_{i}", np.asarray(body) - o, (0.9, 0.5, 0.1, 1.0),
                         True))
    for i, obstacle in enumerate(track.obstacles):
        out.append(strip("obstacles", i, track.frame, obstacle, (0.4, 0.4, 0.4, 1.0), False))
    if track.workspace is not None:
        (x0, y0), (x1, y1) = np.asarray(track.workspace, float)
        out.append(strip("workspace", 0, track.frame, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)],
                         (0.0, 0.0, 0.0, 1.0), False))
    return out


def _check_new_path(out: Path, what: str) -> None:
    """``out``'s directory must exist (nothing creates a tree for an export)."""
    parent = out.absolute().parent
    if not parent.is_dir():
        raise UsageError(f"the directory {parent} of {out} does not exist; create it first or "
                         f"give another {what}", argument="--out")


def export(track: Track, fmt: str, out, *, storage: str = "sqlite3",
           stamp_offset: float = 0.0) -> list[Path]:
    """Write ``track`` as ``fmt`` to ``out`` (a file, ``-`` for standard output; for
    ``ros2-bag`` the bag directory), through :func:`stable_transport.outputs.output_set`.
    Returns the files written (none for ``-``)."""
    import sys  # noqa: PLC0415

    from stable_transport.outputs import output_set  # noqa: PLC0415

    if fmt not in FORMATS:
        raise UsageError(f"unknown format {fmt!r}; choose {', '.join(FORMATS)}",
                         argument="--format")
    if str(out) == "-":
        if fmt == "ros2-bag":
            raise UsageError("a ROS 2 bag is a directory, not a stream: give a new directory "
                             "name", argument="--out")
        sys.stdout.write(_text(track, fmt))
        sys.stdout.flush()
        return []
    out = Path(out)
    if fmt == "ros2-bag":
        _typestore()  # says how to install rosbags before anything is written
        if out.exists() and not out.is_dir():
            raise UsageError(f"{out} is a file; a ROS 2 bag is a directory: give a new "
                             "directory name", argument="--out")
        _check_new_path(out, "bag directory")
        stamps_ns(track, stamp_offset)  # a stamp out of range fails before anything is made
        suffix = ".mcap" if storage == "mcap" else ".db3"
        names = ("metadata.yaml", f"{out.name}{suffix}")
        with output_set(out, names) as stage:
            bag = write_bag(track, stage / out.name, storage=storage, stamp_offset=stamp_offset)
            for n in names:
                (bag / n).replace(stage / n)
            shutil.rmtree(bag)
        return [out / n for n in names]
    if out.is_dir():
        raise UsageError(f"{out} is a directory; give the {fmt} file's name", argument="--out")
    _check_new_path(out, f"{fmt} file")
    with output_set(out.parent if str(out.parent) else Path("."), (out.name,)) as stage:
        (stage / out.name).write_text(_text(track, fmt), encoding="utf-8", newline="")
    return [out]


def _text(track: Track, fmt: str) -> str:
    if fmt == "tum":
        return tum_text(track)
    return json.dumps(json_document(track), indent=1) + "\n"


def _check_frame(frame: str) -> str:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_/]*", frame or ""):
        raise UsageError(f"{frame!r} is not a frame name (letters, digits, _ and /, not "
                         "starting with / or a digit)", argument="--frame")
    return frame


def run_export_cli(args) -> int:
    """``stable-transport export TRAJECTORY.csv --scenario SCENARIO --format F --out PATH
    [--frame NAME]``: check, convert and write; prints one line."""
    from stable_transport.scenario import load_scenario  # noqa: PLC0415

    frame = _check_frame(args.frame)
    if args.format == "ros2-bag":
        _typestore()
    scenario = load_scenario(args.scenario)
    track = load_track(args.trajectory, scenario, frame=frame, scenario_file=args.scenario)
    offset = float(getattr(args, "stamp_offset", 0.0) or 0.0)
    storage = getattr(args, "storage", None) or "sqlite3"
    if args.format != "ros2-bag" and (offset or storage != "sqlite3"):
        raise UsageError("--stamp-offset and --storage are for --format ros2-bag",
                         argument="--stamp-offset" if offset else "--storage")
    files = export(track, args.format, args.out, storage=storage, stamp_offset=offset)
    if args.out == "-":
        return 0
    unit = next(k for k, v in METRES.items() if v == track.metres_per_unit)
    what = {"ros2-bag": f"topics {', '.join(TOPICS.values())}", "tum": "TUM poses",
            "json": "JSON poses and twists"}[args.format]
    print(f"wrote {args.out}: {len(track.t)} poses over {track.t[-1] - track.t[0]:.3f} s in "
          f"frame {frame} ({what}; {unit} -> m, REP 103); files: "
          + ", ".join(str(f) for f in files))
    return 0


__all__ = ["FORMATS", "MAX_STAMP", "STORAGES", "TOPICS", "Track", "check_trajectory", "export",
           "json_document", "load_track", "run_export_cli", "stamps_ns", "tum_text",
           "write_bag"]
