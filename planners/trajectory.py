"""A planned trajectory: constant body twists held for durations, its certificate and CSV.

The CSV has one row per time step ``dt`` (the planner's propagation step, so every control
switch falls on a row) and a last row at the end time. Columns: ``t, x, y, theta`` (the
assembly frame's pose on the floor, theta in radians), ``vx, vy, w`` (the body twist held from
that row to the next: velocity of the frame's origin in the frame, and the angular velocity),
``cor_x, cor_y`` (its COR in the assembly frame, ``nan`` for translations), ``label`` and
``margin`` (the classifier's verdict on that twist: the certificate) and ``segment`` (index of
the control segment). The last row repeats the final segment's twist. Numbers are written with
``%.10g``: the same trajectory always gives the same bytes.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stable_transport.twist import twist_cor

from .kinematics import se2_exp, wrap_angle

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
            poses.append(se2_exp(poses[-1], tw, d)[0])
        return np.array(poses)

    @property
    def end(self) -> np.ndarray:
        return self.segment_starts()[-1]

    def sample(self, dt: float | None = None) -> dict[str, np.ndarray]:
        """Rows at ``0, dt, 2 dt, ...`` within each segment and the end time (CSV columns)."""
        dt = self.dt if dt is None else float(dt)
        starts = self.segment_starts()
        t0 = np.concatenate([[0.0], np.cumsum(self.durations)])
        ts, poses, seg = [], [], []
        for i, d in enumerate(self.durations):
            n = max(1, int(math.ceil(d / dt - 1e-6)))
            local = np.arange(n) * dt
            ts.append(t0[i] + local)
            poses.append(se2_exp(starts[i], self.twists[i], local))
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

    def csv_text(self, dt: float | None = None) -> str:
        rows = self.sample(dt)
        out = io.StringIO()
        out.write(",".join(CSV_COLUMNS) + "\n")
        num = [c for c in CSV_COLUMNS if c not in ("label", "segment")]
        for k in range(len(rows["t"])):
            vals = {c: _fmt(rows[c][k]) for c in num}
            vals["label"] = str(rows["label"][k])
            vals["segment"] = str(int(rows["segment"][k]))
            out.write(",".join(vals[c] for c in CSV_COLUMNS) + "\n")
        return out.getvalue()

    def write_csv(self, path, dt: float | None = None) -> Path:
        p = Path(path)
        p.write_text(self.csv_text(dt), encoding="utf-8", newline="")
        return p


def _fmt(x) -> str:
    x = float(x)
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    s = f"{x:.10g}"
    return "0" if s == "-0" else s


def read_csv(path) -> dict[str, np.ndarray]:
    """Read a trajectory CSV back into columns (numbers as float, label as str)."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    cols = list(zip(*(ln.split(",") for ln in lines[1:]), strict=True))
    out = {}
    for name, vals in zip(header, cols, strict=True):
        out[name] = np.array(vals) if name == "label" else np.array(vals, dtype=float)
    return out


def pose_error(pose, goal) -> tuple[float, float]:
    """Position and absolute angle error between two poses."""
    p, g = np.asarray(pose, dtype=float), np.asarray(goal, dtype=float)
    return float(np.hypot(*(p[:2] - g[:2]))), float(abs(wrap_angle(p[2] - g[2])))
