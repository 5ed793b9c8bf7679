"""An independent check of a planned trajectory against its scenario (issue 22).

It shares nothing with the planner's collision code (:mod:`stable_transport.planners.collision`,
``fastgeom``) or its pose integration: the CSV is parsed here, poses are integrated here (the
closed-form SE(2) exponential below), and collisions are decided by shapely on the scenario's
own obstacles (not grown) and its workspace rectangle. What it checks:

- **start and goal**: the first row is the scenario's start; the last row is within the goal
  tolerance (position and angle);
- **consistency**: integrating each row's twist for the time to the next row gives the next
  row's pose (to ``POSE_TOL`` times the assembly size: the CSV's 10 significant digits);
- **collisions**: every body (pusher and parts) at poses spaced so that no body point moves more
  than ``step`` (default 0.25 length units) between two checked poses: a row is cut into
  ``ceil((|v| + |w| r_max) dt / step)`` sub-steps, ``r_max`` the farthest body vertex from the
  frame origin (``|v + w x p| <= |v| + |w| |p|``). A pose collides when a body polygon
  intersects (shapely: shares any point with) an obstacle, or a vertex lies outside the
  workspace rectangle (a polygon lies in a rectangle iff its vertices do). An overlap thinner
  than ``step`` between checked poses could be missed: the planner keeps a clearance buffer
  several times larger;
- **certified cone**: every twist held for a positive time lies in the control set's convex cone
  (or its negative when reverse pushes are certified): ``n_i . t >= -CONE_TOL |t|`` for the
  normals ``n_i = g_i x g_(i+1)`` of consecutive generators; its speeds are within the
  scenario's limits; its label is P with a positive margin, and the library's independent
  re-labelling (:func:`stable_transport.certify`) agrees;
- **turn radii**: ``|v| / |w|`` of every turning twist is at least the control set's minimum
  turning radius of its sense (clockwise ``w < 0``, counter-clockwise ``w > 0``), to a
  relative ``RADIUS_TOL`` (the set's radii are sampled on the cone's boundary);
- **loops** (reported, not a failure): the range of the unwrapped heading over the path,
  ``theta_0 + integral of w``; a path has a loop when that range exceeds 2 pi (a full turn).

Run: ``python benchmarks/check_trajectory.py SCENARIO.yaml trajectory.csv [--step 0.25]``
(exit status 0 when the trajectory passes, 1 when not).
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

STEP = 0.25
"""Largest displacement of any body point between two checked poses (length units)."""
POSE_TOL = 1e-6
"""Row-to-row consistency, relative to the assembly size (plus 1e-6 rad in angle)."""
CONE_TOL = 1e-9
"""Allowed (relative) distance outside the cone's facets."""
RADIUS_TOL = 1e-3
"""Allowed relative shortfall of a turn radius below the control set's minimum."""
GOAL_TOL = 1e-9
"""Relative allowance on the goal tolerance."""


@dataclass
class Check:
    """The outcome: ``ok`` when ``problems`` is empty; figures for the benchmark table."""

    problems: list = field(default_factory=list)
    poses_checked: int = 0
    collisions: int = 0
    first_collision: tuple | None = None
    outside_cone: int = 0
    relabel_disagreements: int = 0
    min_radius: tuple = (math.inf, math.inf)
    radius_limit: tuple = (math.inf, math.inf)
    heading_range: float = 0.0
    duration: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def loops(self) -> int:
        """Full turns within the path: ``floor(heading range / 2 pi)``."""
        return int(math.floor(self.heading_range / (2 * math.pi) + 1e-12))

    def summary(self) -> str:
        r = ", ".join("inf" if math.isinf(x) else f"{x:.4g}" for x in self.min_radius)
        lim = ", ".join("inf" if math.isinf(x) else f"{x:.4g}" for x in self.radius_limit)
        head = (f"{'ok' if self.ok else 'FAILED'}: {self.poses_checked} poses checked, "
                f"{self.collisions} colliding, {self.outside_cone} twists outside the cone, "
                f"turn radii cw/ccw {r} (limits {lim}), heading range "
                f"{math.degrees(self.heading_range):.1f} deg ({self.loops} loop(s))")
        return "\n".join([head] + [f"  - {p}" for p in self.problems])


def read_rows(path) -> dict[str, np.ndarray]:
    """The CSV's columns (comment lines skipped; ``label`` as str, the rest as float)."""
    lines = [ln for ln in Path(path).read_text().splitlines() if ln and not ln.startswith("#")]
    head = lines[0].split(",")
    cells = [ln.split(",") for ln in lines[1:]]
    out = {}
    for j, name in enumerate(head):
        col = [c[j] for c in cells]
        out[name] = np.array(col) if name == "label" else np.array(col, dtype=float)
    return out


def se2_step(poses: np.ndarray, twists: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Poses (N, 3) moved by body twists (N, 3) held for times (N,): the closed form
    ``R(theta) (1/w) [[sin wt, cos wt - 1], [1 - cos wt, sin wt]] v`` (``v t`` when ``w = 0``)."""
    vx, vy, w = twists[:, 0], twists[:, 1], twists[:, 2]
    a = w * t
    small = np.abs(a) < 1e-9
    ws = np.where(small, 1.0, w)
    s = np.where(small, t - w * w * t ** 3 / 6, np.sin(a) / ws)
    c = np.where(small, w * t * t / 2, (1 - np.cos(a)) / ws)
    lx, ly = vx * s - vy * c, vx * c + vy * s
    th = poses[:, 2]
    ct, st = np.cos(th), np.sin(th)
    return np.column_stack([poses[:, 0] + ct * lx - st * ly, poses[:, 1] + st * lx + ct * ly,
                            th + a])


def _bodies(assembly) -> list[np.ndarray]:
    return [np.asarray(assembly.pusher.polygon, float)] + [np.asarray(p.polygon, float)
                                                          for p in assembly.parts]


def _placed(body: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(N, k, 2) world coordinates of ``body`` (k, 2) at each pose."""
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    x = poses[:, 0][:, None] + c * body[None, :, 0] - s * body[None, :, 1]
    y = poses[:, 1][:, None] + s * body[None, :, 0] + c * body[None, :, 1]
    return np.stack([x, y], axis=2)


def colliding(scenario, poses: np.ndarray, chunk: int = 20000) -> np.ndarray:
    """True where the assembly at a pose (N, 3) meets an obstacle or leaves the workspace."""
    spec = scenario.planning
    (x0, y0), (x1, y1) = np.asarray(spec.workspace, float)
    obstacles = shapely.union_all([shapely.Polygon(o) for o in spec.obstacles]) \
        if spec.obstacles else None
    if obstacles is not None:
        shapely.prepare(obstacles)
    hit = np.zeros(len(poses), bool)
    for lo in range(0, len(poses), chunk):
        p = poses[lo:lo + chunk]
        h = np.zeros(len(p), bool)
        for body in _bodies(scenario.assembly):
            xy = _placed(body, p)
            h |= np.any((xy[..., 0] < x0) | (xy[..., 0] > x1) | (xy[..., 1] < y0)
                        | (xy[..., 1] > y1), axis=1)
            if obstacles is not None:
                h |= shapely.intersects(shapely.polygons(xy), obstacles)
        hit[lo:lo + chunk] = h
    return hit


def control_set_of(scenario):
    """The certified control set the planner uses (the cached one; built when absent)."""
    spec = scenario.planning
    try:
        from stable_transport.planners.plan import cached_control_set  # noqa: PLC0415

        return cached_control_set(scenario.assembly, spec.speed_linear, spec.speed_angular,
                                  scenario.content_hash, min_margin=spec.min_margin,
                                  require_unique=bool(getattr(spec, "require_unique", False)))
    except ImportError:  # the planner moved it: build the set directly
        from stable_transport.control_set import build_control_set  # noqa: PLC0415

        return build_control_set(scenario.assembly, speed_linear=spec.speed_linear,
                                 speed_angular=spec.speed_angular, min_margin=spec.min_margin)


def in_cone(cs, twists: np.ndarray) -> np.ndarray:
    """True where a twist (N, 3) lies in the control set's cone (or its negative, when
    reverse pushes are certified); the twist is compared in the cone's scaled coordinates
    ``(vx, vy, l w)``."""
    ell = float(cs.length_scale)
    t = np.asarray(twists, float) * np.array([1.0, 1.0, ell])
    g = np.asarray(cs.generators, float) * np.array([1.0, 1.0, ell])
    norm = np.linalg.norm(t, axis=1)
    if cs.kind == "line":
        d = g[0] / np.linalg.norm(g[0])
        cross = np.linalg.norm(np.cross(t, d), axis=1)
        ok = (cross <= 1e-9 * norm) & (t @ d > 0)
        return ok | ((cross <= 1e-9 * norm) & (t @ d < 0) & bool(cs.reverse))
    n = np.cross(g, np.roll(g, -1, axis=0))
    n = n * np.where(n @ g.mean(axis=0) >= 0, 1.0, -1.0)[:, None]
    n /= np.linalg.norm(n, axis=1)[:, None]
    fwd = np.all(t @ n.T >= -CONE_TOL * norm[:, None], axis=1)
    if cs.reverse:
        fwd |= np.all(-t @ n.T >= -CONE_TOL * norm[:, None], axis=1)
    return fwd


def check(scenario, rows: dict, *, step: float = STEP, relabel: bool = True) -> Check:
    """Check trajectory ``rows`` (:func:`read_rows`) against ``scenario`` (module docstring)."""
    spec = scenario.planning
    res = Check()
    t = rows["t"]
    poses = np.column_stack([rows["x"], rows["y"], rows["theta"]])
    tw = np.column_stack([rows["vx"], rows["vy"], rows["w"]])
    bodies = _bodies(scenario.assembly)
    pts = np.vstack(bodies)
    size = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    rmax = float(np.max(np.linalg.norm(pts, axis=1)))
    dt = np.diff(t)
    res.duration = float(t[-1] - t[0])
    if len(t) < 2 or np.any(dt < 0):
        res.problems.append("times are not increasing")
        return res
    # start and goal
    start = np.asarray(spec.start, float)
    goal = np.asarray(spec.goal, float)

    def ang(a):
        return abs((a + math.pi) % (2 * math.pi) - math.pi)

    if np.hypot(*(poses[0, :2] - start[:2])) > POSE_TOL * size or \
            ang(poses[0, 2] - start[2]) > 1e-6:
        res.problems.append(f"the first row {poses[0].round(4).tolist()} is not the start")
    ep = float(np.hypot(*(poses[-1, :2] - goal[:2])))
    ea = ang(poses[-1, 2] - goal[2])
    if ep > spec.goal_tolerance_position * (1 + GOAL_TOL) or \
            ea > spec.goal_tolerance_angle * (1 + GOAL_TOL):
        res.problems.append(f"the path ends {ep:.4g} / {math.degrees(ea):.4g} deg from the goal "
                            f"(tolerance {spec.goal_tolerance_position:g} / "
                            f"{math.degrees(spec.goal_tolerance_angle):g} deg)")
    # consistency of consecutive rows
    nxt = se2_step(poses[:-1], tw[:-1], dt)
    dpos = np.hypot(*(nxt[:, :2] - poses[1:, :2]).T)
    dang = np.abs((nxt[:, 2] - poses[1:, 2] + math.pi) % (2 * math.pi) - math.pi)
    bad = np.flatnonzero((dpos > POSE_TOL * size + 1e-9 * np.abs(poses[1:, :2]).max(axis=1))
                         | (dang > 1e-6))
    if len(bad):
        res.problems.append(f"{len(bad)} rows do not follow from the previous row's twist "
                            f"(first: row {int(bad[0]) + 1}, off by {dpos[bad[0]]:.3g})")
    # swept poses at <= step point displacement
    speed = np.linalg.norm(tw[:-1, :2], axis=1) + np.abs(tw[:-1, 2]) * rmax
    n = np.maximum(1, np.ceil(speed * dt / step - 1e-12)).astype(int)
    idx = np.repeat(np.arange(len(dt)), n)
    frac = (np.arange(len(idx)) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    sub = se2_step(poses[idx], tw[idx], dt[idx] * frac)
    sub = np.vstack([sub, poses[-1:]])
    hit = colliding(scenario, sub)
    res.poses_checked = len(sub)
    res.collisions = int(hit.sum())
    if res.collisions:
        k = int(np.flatnonzero(hit)[0])
        res.first_collision = tuple(float(v) for v in sub[k])
        res.problems.append(f"{res.collisions} of {len(sub)} checked poses collide (first at "
                            f"{np.round(sub[k], 3).tolist()})")
    # the twists held for a positive time: cone, speeds, labels, re-labelling, radii
    moving = dt > 0
    used = tw[:-1][moving]
    cs = control_set_of(scenario)
    out = ~in_cone(cs, used)
    res.outside_cone = int(out.sum())
    if res.outside_cone:
        res.problems.append(f"{res.outside_cone} twists lie outside the certified cone (first "
                            f"{used[np.flatnonzero(out)[0]].round(6).tolist()})")
    v = np.linalg.norm(used[:, :2], axis=1)
    w = used[:, 2]
    fast = (v > spec.speed_linear * (1 + 1e-9)) | (np.abs(w) > spec.speed_angular * (1 + 1e-9))
    if fast.any():
        res.problems.append(f"{int(fast.sum())} twists exceed the speed limits")
    if "label" in rows:
        lab = rows["label"][:-1][moving]
        mar = rows["margin"][:-1][moving] if "margin" in rows else np.ones(len(lab))
        notp = (lab != "P") | ~(mar > 0)
        if notp.any():
            res.problems.append(f"{int(notp.sum())} rows are not labelled P with a positive "
                                "margin")
    if relabel and len(used):
        from stable_transport import certify  # noqa: PLC0415

        uniq = np.unique(used, axis=0)
        cert = certify(scenario.assembly, uniq)
        labels = np.asarray([str(getattr(x, "value", x)) for x in cert.facet_labels])
        if not cert.certified or np.any(labels != "P"):
            res.relabel_disagreements = int(np.sum(labels != "P")) or 1
            res.problems.append(f"the independent re-labelling does not certify every twist: "
                                f"{cert.summary()}")
    radius = np.where(np.abs(w) > 1e-12, v / np.maximum(np.abs(w), 1e-300), np.inf)
    res.radius_limit = tuple(float(r) for r in cs.min_turning_radius)
    res.min_radius = tuple(float(radius[s * w > 1e-12].min(initial=np.inf)) for s in (-1, 1))
    for k, name in enumerate(("clockwise", "counter-clockwise")):
        if res.min_radius[k] < res.radius_limit[k] * (1 - RADIUS_TOL):
            res.problems.append(f"a {name} turn of radius {res.min_radius[k]:.4g} is tighter "
                                f"than the control set's {res.radius_limit[k]:.4g}")
    # loops: range of the unwrapped heading
    heading = np.concatenate([[poses[0, 2]], poses[0, 2] + np.cumsum(tw[:-1, 2] * dt)])
    res.heading_range = float(heading.max() - heading.min())
    return res


def check_file(scenario_path, csv_path, *, step: float = STEP) -> Check:
    from stable_transport.scenario import load_scenario  # noqa: PLC0415

    return check(load_scenario(scenario_path), read_rows(csv_path), step=step)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("csv")
    ap.add_argument("--step", type=float, default=STEP)
    args = ap.parse_args(argv)
    res = check_file(args.scenario, args.csv, step=args.step)
    print(res.summary())
    return 0 if res.ok else 1


if __name__ == "__main__":
    sys.exit(main())
