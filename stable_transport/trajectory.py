"""A planned trajectory: constant body twists held for durations, its certificate and CSV.

The CSV has a row every time step ``dt`` within each control segment, from the segment's
start (so every control switch falls on a row; a segment that does not last a whole number
of steps ends with a shorter one), and a last row at the end time. Columns: ``t, x, y, theta`` (the
assembly frame's pose on the floor, theta in radians), ``vx, vy, w`` (the body twist held from
that row to the next: velocity of the frame's origin in the frame, and the angular velocity),
``cor_x, cor_y`` (its COR in the assembly frame, ``nan`` for translations), ``label`` and
``margin`` (the classifier's verdict on that twist: the certificate) and ``segment`` (index of
the control segment). The last row repeats the final segment's twist. Numbers are written with
``%.10g``: the same trajectory always gives the same bytes.

When the writer is given the assembly, the file starts with one comment line naming the format
version, the assembly's content hash and the length unit (``# stable-transport trajectory 1;
assembly 3f2a...; length cm``), so a reader can tell another scenario's file.
:func:`read_trajectory` is the one validating reader (``simulate --trajectory``, ``export``,
the benchmarks and tests): anything it refuses is a
:class:`~stable_transport.errors.ScenarioError` naming the file, the line or column, and what
is wrong. This is the input/output layer (like :mod:`stable_transport.scenario`); the
planner (:mod:`stable_transport.planners`) builds a :class:`Trajectory` and the simulator replays
its CSV.
"""

from __future__ import annotations

import contextlib
import contextvars
import io
import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import se2
from .errors import ScenarioError
from .model import assembly_key
from .twist import twist_cor

CSV_COLUMNS = ("t", "x", "y", "theta", "vx", "vy", "w", "cor_x", "cor_y", "label", "margin",
               "segment")


@dataclass(frozen=True)
class Trajectory:
    """``start`` pose (3,); per segment: ``twists`` (S, 3), ``durations`` (S,), the
    certificate ``labels`` (S,) and ``margins`` (S,); ``dt`` the sampling step."""

    start: np.ndarray
    twists: np.ndarray
    durations: np.ndarray
    labels: np.ndarray
    margins: np.ndarray
    dt: float

    def __post_init__(self):
        for name in ("start", "twists", "durations", "margins"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        lab = np.array([str(getattr(x, "value", x)) for x in self.labels], dtype="<U1")
        lab.setflags(write=False)
        object.__setattr__(self, "labels", lab)

    @property
    def n_segments(self) -> int:
        return len(self.durations)

    @property
    def duration(self) -> float:
        """Travel time (the path cost)."""
        return float(self.durations.sum())

    @property
    def length(self) -> float:
        """Distance travelled by the assembly frame's origin."""
        return float(np.sum(np.linalg.norm(self.twists[:, :2], axis=1) * self.durations))

    @property
    def switches(self) -> int:
        """Number of control switches (changes of twist between consecutive segments)."""
        if self.n_segments < 2:
            return 0
        return int(np.count_nonzero(np.any(np.diff(self.twists, axis=0) != 0, axis=1)))

    @property
    def min_margin(self) -> float:
        return float(self.margins.min()) if self.n_segments else math.inf

    @property
    def certified(self) -> bool:
        """Every segment's twist re-labelled P with a positive margin."""
        return bool(np.all(self.labels == "P") and np.all(self.margins > 0))

    def segment_starts(self) -> np.ndarray:
        """Pose at the start of each segment and the end pose: (S + 1, 3)."""
        poses = [np.asarray(self.start)]
        for tw, d in zip(self.twists, self.durations, strict=True):
            poses.append(se2.compose(poses[-1], se2.exp(tw, d)))
        return np.array(poses)

    @property
    def end(self) -> np.ndarray:
        return self.segment_starts()[-1]

    def sample(self, dt: float | None = None) -> dict[str, np.ndarray]:
        """Rows at ``0, dt, 2 dt, ...`` from each segment's start, within it, and the end time
        (CSV columns)."""
        dt = self.dt if dt is None else float(dt)
        starts = self.segment_starts()
        t0 = np.concatenate([[0.0], np.cumsum(self.durations)])
        ts, poses, seg = [], [], []
        for i, d in enumerate(self.durations):
            n = max(1, int(math.ceil(d / dt - 1e-6)))
            local = np.arange(n) * dt
            ts.append(t0[i] + local)
            poses.append(se2.compose(starts[i], se2.exp(self.twists[i], local)))
            seg.append(np.full(n, i))
        ts.append([t0[-1]])
        poses.append(starts[-1:])
        seg.append([self.n_segments - 1])
        t = np.concatenate(ts)
        p = np.vstack(poses)
        s = np.concatenate(seg).astype(int)
        tw = self.twists[s]
        cor, _ = twist_cor(tw)
        return {"t": t, "x": p[:, 0], "y": p[:, 1], "theta": p[:, 2], "vx": tw[:, 0],
                "vy": tw[:, 1], "w": tw[:, 2], "cor_x": cor[:, 0], "cor_y": cor[:, 1],
                "label": self.labels[s], "margin": self.margins[s], "segment": s}

    def to_pandas(self, dt: float | None = None):
        """:meth:`sample` as a ``pandas.DataFrame`` (the CSV's columns; pandas is not a
        dependency: ``pip install pandas``). ``sample()`` is the same as numpy arrays."""
        try:
            import pandas as pd  # noqa: PLC0415
        except ImportError:
            raise ImportError("Trajectory.to_pandas() needs pandas (pip install pandas); "
                              "Trajectory.sample() gives the same columns as numpy arrays"
                              ) from None
        return pd.DataFrame(self.sample(dt), columns=list(CSV_COLUMNS))

    def csv_text(self, dt: float | None = None, *, assembly=None, units=None) -> str:
        """The CSV (module docstring); with ``assembly``, led by the metadata line."""
        rows = self.sample(dt)
        out = io.StringIO()
        if assembly is not None:
            out.write(csv_metadata(assembly, units) + "\n")
        out.write(",".join(CSV_COLUMNS) + "\n")
        num = [c for c in CSV_COLUMNS if c not in ("label", "segment")]
        for k in range(len(rows["t"])):
            vals = {c: _fmt(rows[c][k]) for c in num}
            vals["label"] = str(rows["label"][k])
            vals["segment"] = str(int(rows["segment"][k]))
            out.write(",".join(vals[c] for c in CSV_COLUMNS) + "\n")
        return out.getvalue()

    def write_csv(self, path, dt: float | None = None, *, assembly=None, units=None) -> Path:
        p = Path(path)
        p.write_text(self.csv_text(dt, assembly=assembly, units=units), encoding="utf-8",
                     newline="")
        return p


def _fmt(x) -> str:
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    s = f"{x:.10g}"
    return "0" if s == "-0" else s


CSV_FORMAT = "stable-transport trajectory"
CSV_VERSION = 1
REQUIRED_COLUMNS = ("t", "x", "y", "theta", "vx", "vy", "w")
MAX_CSV_BYTES = 64 * 2**20
"""Largest trajectory CSV read (64 MiB, about 500 000 rows)."""
MAX_ROWS = 1_000_000
MAX_ABS = 1e12
"""Largest magnitude of any time, coordinate or twist component in a trajectory CSV."""
LABELS = ("P", "I", "U")


def csv_metadata(assembly, units=None) -> str:
    """The leading comment line: format version, assembly content hash, length unit."""
    unit = (dict(units or {}).get("length") or "-").replace(";", "_").split()[0]
    return (f"# {CSV_FORMAT} {CSV_VERSION}; assembly {assembly_key(assembly)[:16]}; "
            f"length {unit}")


@dataclass(frozen=True)
class TrajectoryFile:
    """A validated trajectory CSV: its columns (numbers as float, ``label`` as str,
    ``segment`` as int), its metadata (None for files without the comment line) and the line
    number of its header (data row k is on line ``header_line + 1 + k``)."""

    path: str
    columns: dict
    assembly_hash: str | None
    length_unit: str | None
    header_line: int = 1

    def line(self, row: int) -> str:
        """``"line N"`` of data row ``row`` (the key of a message about that row)."""
        return f"line {self.header_line + 1 + int(row)}"

    @property
    def times(self) -> np.ndarray:
        return self.columns["t"]

    @property
    def poses(self) -> np.ndarray:
        """(K, 3) poses ``x, y, theta`` (radians)."""
        return np.column_stack([self.columns[c] for c in ("x", "y", "theta")])

    @property
    def twists(self) -> np.ndarray:
        """(K, 3) body twists held from each row to the next."""
        return np.column_stack([self.columns[c] for c in ("vx", "vy", "w")])


def _fail(path: str, message: str, key: str | None = None):
    raise ScenarioError(message, file=path, key=key)


def _metadata(path: str, line: str) -> tuple[str | None, str | None]:
    body = line.lstrip("#").strip()
    if not body.startswith(CSV_FORMAT):
        return None, None  # another comment: ignored
    fields = [f.strip() for f in body.split(";")]
    version = fields[0][len(CSV_FORMAT):].strip()
    if version != str(CSV_VERSION):
        _fail(path, f"format version {version or '?'} is not {CSV_VERSION}; plan it again",
              "line 1")
    meta = {}
    for f in fields[1:]:
        k, _, v = f.partition(" ")
        meta[k] = v.strip()
    h, unit = meta.get("assembly"), meta.get("length")
    if not h or not all(c in "0123456789abcdef" for c in h):
        _fail(path, "the metadata line has no valid assembly hash", "line 1")
    return h, (unit if unit and unit != "-" else None)


_FORCE = contextvars.ContextVar("stable_transport_trajectory_force", default=False)


@contextlib.contextmanager
def forced(on: bool = True):
    """Inside the block :func:`read_trajectory` accepts a file without its metadata line for
    an assembly (the CLI's ``--force``)."""
    token = _FORCE.set(bool(on))
    try:
        yield
    finally:
        _FORCE.reset(token)


def read_bounded(path: str, limit: int, what: str = "trajectory CSV") -> bytes:
    """The bytes of a *regular* file of at most ``limit`` bytes, read without blocking: a FIFO
    (even one nobody writes to), a device (``/dev/zero``, ``/dev/urandom``), a directory or a
    socket is refused before any byte is read, and never more than ``limit + 1`` bytes are read
    (a file growing while it is read is refused too). Raises ``ScenarioError``."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        _fail(path, f"cannot read the {what}: {e.strerror or e}")
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = ("a directory" if stat.S_ISDIR(st.st_mode) else
                    "a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode) else
                    "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                    "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
            _fail(path, f"is {kind}, not a regular file; give the {what} file itself")
        if st.st_size > limit:
            _fail(path, f"{st.st_size} bytes is more than the {limit} a {what} may have")
        chunks, total = [], 0
        while total <= limit:
            b = os.read(fd, min(limit + 1 - total, 1 << 20))
            if not b:
                break
            chunks.append(b)
            total += len(b)
        if total > limit:
            _fail(path, f"more than {limit} bytes (it grew while being read); a {what} may "
                  f"have at most {limit}")
        return b"".join(chunks)
    except OSError as e:
        _fail(path, f"cannot read the {what}: {e.strerror or e}")
    finally:
        os.close(fd)


def read_trajectory(path, *, assembly=None, units=None, force: bool | None = None
                    ) -> TrajectoryFile:
    """Read and validate a trajectory CSV (the one reader every caller uses).

    Refused, each as one ``ScenarioError`` line naming the file and the row or column: a file
    that cannot be read, is not a regular file (a FIFO, ``/dev/zero``: never waited on, never
    read, :func:`read_bounded`), is larger than ``MAX_CSV_BYTES`` or is not UTF-8; a metadata
    line of another format version, or (when ``assembly``/``units`` are given) of another
    assembly or length unit, or no metadata line at all when ``assembly`` is given (unless
    ``force``, default: inside :func:`forced`, the CLI's ``--force``); no header, a missing
    required column (``t, x, y, theta, vx, vy, w``), an unknown or repeated column; fewer than
    two rows, a row with the wrong number of fields (truncation), a value that is not a number,
    NaN or infinity (``cor_x, cor_y`` are NaN exactly for translations; ``margin`` may be
    infinite), a magnitude above ``MAX_ABS``, a label other than P/I/U, a segment index that is
    not a whole number or jumps, times that do not increase strictly, a COR that does not match
    its twist, and a pose that does not follow from the previous row's pose and twist
    (``pose_{k+1} = pose_k o exp((t_{k+1} - t_k) xi_k)`` to 1e-6 relative), which catches edited
    or corrupted numbers.
    """
    path = str(path)
    raw = read_bounded(path, MAX_CSV_BYTES)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        _fail(path, f"not UTF-8 text (byte {e.start}); expected a trajectory CSV from 'plan'")
    lines = text.splitlines()
    file_hash = file_unit = None
    k = 0
    while k < len(lines) and lines[k].startswith("#"):
        h, u = _metadata(path, lines[k])
        if h is not None:
            file_hash, file_unit = h, u
        k += 1
    if k >= len(lines) or not lines[k].strip():
        _fail(path, "no header; expected the columns " + ",".join(CSV_COLUMNS))
    header = [c.strip() for c in lines[k].split(",")]
    head_line = k + 1
    unknown = [c for c in header if c not in CSV_COLUMNS]
    if unknown:
        _fail(path, f"unknown column {unknown[0]!r}; the columns are " + ",".join(CSV_COLUMNS),
              "header")
    dup = sorted({c for c in header if header.count(c) > 1})
    if dup:
        _fail(path, f"column {dup[0]!r} appears twice", "header")
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        _fail(path, f"missing column(s) {', '.join(missing)}; need "
              + ",".join(REQUIRED_COLUMNS), "header")
    body = lines[k + 1:]
    while body and not body[-1].strip():
        body.pop()
    if len(body) > MAX_ROWS:
        _fail(path, f"{len(body)} rows is more than the {MAX_ROWS} a trajectory may have")
    if len(body) < 2:
        _fail(path, f"{len(body)} data row(s); a trajectory needs at least two")
    cells = []
    for r, ln in enumerate(body):
        f = ln.split(",")
        if len(f) != len(header):
            _fail(path, f"{len(f)} fields, the header has {len(header)} (truncated or "
                  "malformed file)", f"line {head_line + 1 + r}")
        cells.append([x.strip() for x in f])
    cols: dict = {}
    for j, name in enumerate(header):
        vals = [row[j] for row in cells]
        if name == "label":
            bad = [i for i, v in enumerate(vals) if v not in LABELS]
            if bad:
                _fail(path, f"label {vals[bad[0]]!r} is not P, I or U",
                      f"line {head_line + 1 + bad[0]}")
            cols[name] = np.array(vals, dtype="<U1")
            continue
        try:
            arr = np.array([float(v) for v in vals])
        except ValueError:
            bad = next(i for i, v in enumerate(vals) if not _is_float(v))
            _fail(path, f"{name} {vals[bad]!r} is not a number",
                  f"line {head_line + 1 + bad}")
        if name == "segment":
            if not np.all(np.isfinite(arr) & (arr == np.round(arr)) & (arr >= 0)):
                _fail(path, "segment indices must be whole numbers >= 0", "segment")
            d = np.diff(arr)
            if np.any((d < 0) | (d > 1)):
                _fail(path, "segment indices must grow by 0 or 1 from row to row", "segment")
            arr = arr.astype(int)
        cols[name] = arr
    _check_numbers(path, cols, head_line)
    _check_kinematics(path, cols, head_line)
    if assembly is not None and file_hash is None and not (_FORCE.get() if force is None
                                                           else force):
        _fail(path, "has no metadata line ('# stable-transport trajectory 1; assembly ...'), "
              "so nothing says which assembly it was planned for; plan it again, or give "
              "--force to use it anyway")
    if assembly is not None and file_hash is not None:
        mine = assembly_key(assembly)[:16]
        if file_hash != mine:
            _fail(path, f"planned for another assembly (hash {file_hash}, this scenario's is "
                  f"{mine}); give the scenario it was planned for, or plan this one")
    if units is not None and file_unit is not None:
        unit = dict(units).get("length")
        if unit and unit != file_unit:
            _fail(path, f"lengths are in {file_unit}, the scenario's in {unit}")
    return TrajectoryFile(path=path, columns=cols, assembly_hash=file_hash,
                          length_unit=file_unit, header_line=head_line)


def _is_float(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True


def _check_numbers(path: str, cols: dict, head_line: int) -> None:
    """Finite values (NaN COR only for translations), magnitudes, increasing times."""
    for name in REQUIRED_COLUMNS:
        a = cols[name]
        bad = np.flatnonzero(~np.isfinite(a) | (np.abs(a) > MAX_ABS))
        if len(bad):
            _fail(path, f"{name} = {a[bad[0]]:g}: values must be finite and at most "
                  f"{MAX_ABS:g} in magnitude", f"line {head_line + 1 + bad[0]}")
    if "margin" in cols and np.any(np.isnan(cols["margin"])):
        _fail(path, "margin is NaN", "margin")
    t = cols["t"]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if len(bad):
        _fail(path, "t must increase strictly", f"line {head_line + 2 + bad[0]}")
    trans = cols["w"] == 0
    for name in ("cor_x", "cor_y"):
        if name not in cols:
            continue
        a = cols[name]
        bad = np.flatnonzero(np.isnan(a) != trans)
        if len(bad):
            _fail(path, f"{name} must be nan exactly for translations (w = 0)",
                  f"line {head_line + 1 + bad[0]}")
        if np.any(np.isinf(a)):
            _fail(path, f"{name} must not be infinite", name)
    if "cor_x" in cols and "cor_y" in cols and np.any(~trans):
        rot = ~trans
        w = cols["w"][rot]
        want = np.column_stack([-cols["vy"][rot] / w, cols["vx"][rot] / w])
        got = np.column_stack([cols["cor_x"][rot], cols["cor_y"][rot]])
        err = np.linalg.norm(got - want, axis=1) / (1 + np.linalg.norm(want, axis=1))
        bad = np.flatnonzero(~(err <= 1e-6))
        if len(bad):
            _fail(path, "the COR does not match the twist (-vy/w, vx/w)",
                  f"line {head_line + 1 + np.flatnonzero(rot)[bad[0]]}")


def _check_kinematics(path: str, cols: dict, head_line: int) -> None:
    """Each pose follows from the previous row's pose and twist (closed-form exponential)."""
    P = np.column_stack([cols["x"], cols["y"], cols["theta"]])
    X = np.column_stack([cols["vx"], cols["vy"], cols["w"]])
    h = np.diff(cols["t"])
    pred = se2.compose(P[:-1], se2.exp(X[:-1], h))
    scale = 1.0 + np.maximum(np.abs(P[:-1, :2]).max(axis=1),
                             np.linalg.norm(X[:-1, :2], axis=1) * h)
    ep = np.linalg.norm(pred[:, :2] - P[1:, :2], axis=1) / scale
    ea = np.abs(se2.wrap(pred[:, 2] - P[1:, 2])) / (1.0 + np.abs(X[:-1, 2] * h)
                                                      + np.abs(P[1:, 2]))
    bad = np.flatnonzero(~((ep <= 1e-6) & (ea <= 1e-6)))
    if len(bad):
        _fail(path, "this pose does not follow from the previous row's pose and twist "
              "(edited or corrupted file?)", f"line {head_line + 2 + bad[0]}")


def read_csv(path) -> dict[str, np.ndarray]:
    """The validated columns of a trajectory CSV (:func:`read_trajectory`)."""
    return read_trajectory(path).columns


def pose_error(pose, goal) -> tuple[float, float]:
    """Position and absolute angle error between two poses."""
    p, g = np.asarray(pose, dtype=float), np.asarray(goal, dtype=float)
    return float(np.hypot(*(p[:2] - g[:2]))), float(abs(se2.wrap(p[2] - g[2])))
