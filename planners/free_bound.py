"""Free-space certificate bound: the time the control set needs, obstacles aside (issue 22).

Any function ``V(p, theta)`` of the assembly frame's pose with ``dV/dt >= -1`` along every
motion the plan may make bounds its duration: ``T >= V(start) - max over the goal region of V``.
Here ``V(p, theta) = c(theta) . (p - o) + f(theta)``, with ``c`` (2-vector) and ``f`` periodic
and piecewise linear in ``theta`` on ``n`` equal intervals (``o`` the centre of the box). Along a
twist ``(v, w)`` held at heading ``theta`` (``R(theta) v`` the origin's floor velocity)

    dV/dt = w c'(theta) . (p - o) + c(theta) . R(theta) v + w f'(theta),

linear in ``p`` and in the twist. The origin stays in the workspace shrunk by the footprint's
inscribed radius (the box: :func:`origin_box`), and every twist of the plan lies in a polytope
that holds the certified cone cut by the speed limits (:func:`control_polytope`: the disc
``|v| <= speed_linear`` replaced by the circumscribed 32-gon). So ``dV/dt >= -1`` holds
everywhere once it holds at the box's corners, the polytope's vertices and every heading. A
linear programme (HiGHS) maximises ``V(start) - max_goal V`` under that condition at the knots;
the result is then **verified** at every heading (samples and the Lipschitz bound of ``dV/dt``
in ``theta`` between them) and scaled by ``1 / (1 + eps)`` when the check finds ``dV/dt >= -(1 +
eps)`` only. The maximum over the goal region is exact (``V`` is linear in ``p``, so over the
position disc it is ``c . (p_goal - o) + |c| tol + f``, convex in ``theta`` on each interval:
its largest value is at the ends of the tolerance range or at a knot inside it).

This prices what the shortest-path bound ignores: turning round (a goal behind the start, a
heading reversed) costs time the origin's distance does not show. It does not see obstacles
(only the box). Pure numpy/scipy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog
from scipy.spatial import HalfspaceIntersection, QhullError

KNOTS = (24, 48)
"""Heading intervals tried in turn under a deadline (each result a proven bound; the largest
counts)."""
DISC_SIDES = 32
"""Sides of the polygon circumscribing the linear-speed disc (a superset of the controls)."""
CHECK_SAMPLES = 17
"""Headings per interval at which the verification evaluates ``dV/dt`` (ends included)."""
SAFETY = 1e-9
"""Relative margin added to the verified slope (floating-point rounding of the check)."""


@dataclass(frozen=True)
class FreeBound:
    """A proven free-space bound ``duration`` (s; 0 when none was found in time), the number of
    heading intervals it used, and the verification's slack ``eps`` (``dV/dt >= -(1 + eps)``
    before scaling)."""

    duration: float
    knots: int = 0
    eps: float = 0.0


def origin_box(workspace, inscribed_radius: float) -> tuple[tuple[float, float],
                                                            tuple[float, float]]:
    """Where the assembly frame's origin can be: the workspace shrunk by the signed inscribed
    radius (:func:`.bounds.inscribed_radius`; a negative radius grows it)."""
    (x0, y0), (x1, y1) = np.asarray(workspace, float)
    r = float(inscribed_radius)
    return (x0 + r, y0 + r), (x1 - r, y1 - r)


def control_polytope(cs, sides: int = DISC_SIDES) -> np.ndarray:
    """Vertices (k, 3) of a polytope holding every twist the plan may use: the certified cone
    (and its negation when reverse pushes are allowed) with ``|w| <= speed_angular`` and the
    origin's velocity in the ``sides``-gon circumscribing ``|v| <= speed_linear``."""
    g = np.asarray(cs.generators, float)
    vmax, wmax = float(cs.speed_linear), float(cs.speed_angular)
    if cs.kind == "line":  # straight pushes along d (and -d: then a generator too)
        return g * (vmax / np.linalg.norm(g[:, :2], axis=1, keepdims=True))
    centre = np.asarray(cs.center, float)
    normals = np.cross(g, np.roll(g, -1, axis=0))
    normals *= np.where(normals @ centre < 0, -1.0, 1.0)[:, None]
    a = 2 * np.pi * np.arange(sides) / sides
    rows = [np.column_stack([-normals, np.zeros(len(g))]),
            np.column_stack([np.cos(a), np.sin(a), np.zeros(sides), np.full(sides, -vmax)]),
            np.array([[0.0, 0.0, 1.0, -wmax], [0.0, 0.0, -1.0, -wmax]])]
    inner = 0.5 * centre / max(np.linalg.norm(centre[:2]) / vmax, abs(centre[2]) / wmax)
    verts = HalfspaceIntersection(np.vstack(rows), inner).intersections
    verts = np.unique(np.round(verts, 12), axis=0)
    verts = verts[np.linalg.norm(verts, axis=1) > 1e-12]  # the apex adds nothing
    return np.vstack([verts, -verts]) if cs.reverse else verts


def _interp(theta: float, n: int) -> tuple[int, float]:
    t = (float(theta) % (2 * math.pi)) / (2 * math.pi / n)
    i = int(math.floor(t))
    return i % n, t - i


def _goal_headings(goal_theta: float, tol_angle: float, n: int) -> list[float]:
    """The ends of the goal's heading range and the knots inside it (where the convex maximum
    over the goal region can be)."""
    h = 2 * math.pi / n
    lo, hi = goal_theta - min(tol_angle, math.pi), goal_theta + min(tol_angle, math.pi)
    return [lo, hi] + [k * h for k in range(math.ceil(lo / h), math.floor(hi / h) + 1)]


def _slope_rows(U: np.ndarray, corners: np.ndarray, n: int) -> sp.csr_matrix:
    """``-dV/dt <= 1`` at both ends of every interval, every box corner and every vertex:
    rows over the variables ``(c_x (n), c_y (n), f (n), M)``."""
    h = 2 * math.pi / n
    i = np.arange(n)[:, None, None, None]
    tau = np.array([0.0, 1.0])[None, :, None, None]
    th = (i + tau) * h
    px, py = corners[None, None, :, 0, None], corners[None, None, :, 1, None]
    vx, vy, w = (U[None, None, None, :, k] for k in range(3))
    rvx = np.cos(th) * vx - np.sin(th) * vy
    rvy = np.sin(th) * vx + np.cos(th) * vy
    shape = np.broadcast_shapes(th.shape, px.shape, vx.shape)
    coef = [-(w * (-px / h) + (1 - tau) * rvx), -(w * (px / h) + tau * rvx),
            -(w * (-py / h) + (1 - tau) * rvy), -(w * (py / h) + tau * rvy),
            -(-w / h), -(w / h)]
    j = (i + 1) % n
    col = [i, j, n + i, n + j, 2 * n + i, 2 * n + j]
    m = int(np.prod(shape))
    rows = np.tile(np.arange(m), 6)
    cols = np.concatenate([np.broadcast_to(c, shape).ravel() for c in col])
    vals = np.concatenate([np.broadcast_to(c, shape).ravel() for c in coef])
    return sp.csr_matrix((vals, (rows, cols)), shape=(m, 3 * n + 1))


def _value_row(pose, o, n: int, dp=(0.0, 0.0)) -> np.ndarray:
    """Coefficients of ``V(pose)`` (position moved by ``dp``) over the variables."""
    p = np.asarray(pose[:2], float) - o + np.asarray(dp, float)
    i, tau = _interp(pose[2], n)
    row = np.zeros(3 * n + 1)
    for k, wgt in ((i, 1 - tau), ((i + 1) % n, tau)):
        row[k] += wgt * p[0]
        row[n + k] += wgt * p[1]
        row[2 * n + k] += wgt
    return row


def verified_slope(c: np.ndarray, f: np.ndarray, U: np.ndarray, corners: np.ndarray,
                   samples: int = CHECK_SAMPLES) -> float:
    """A proven lower bound on ``dV/dt`` over every heading, box corner and vertex of ``U``:
    the least sampled value less the Lipschitz bound ``(|c'| + max |c|) |v|`` of ``dV/dt`` in
    ``theta`` times half the sample spacing."""
    n = len(f)
    h = 2 * math.pi / n
    j = (np.arange(n) + 1) % n
    cp, fp = (c[j] - c) / h, (f[j] - f) / h  # (n, 2), (n,)
    tau = np.linspace(0.0, 1.0, samples)
    th = (np.arange(n)[:, None] + tau[None, :]) * h  # (n, S)
    cc = (1 - tau)[None, :, None] * c[:, None, :] + tau[None, :, None] * c[j][:, None, :]
    ct, st = np.cos(th)[..., None], np.sin(th)[..., None]
    rvx = ct * U[:, 0] - st * U[:, 1]
    rvy = st * U[:, 0] + ct * U[:, 1]  # (n, S, k)
    w = U[:, 2]
    base = cc[..., 0:1] * rvx + cc[..., 1:2] * rvy + w * fp[:, None, None]
    cpp = cp @ corners.T  # (n, 4)
    g = base[:, :, None, :] + w * cpp[:, None, :, None]  # (n, S, 4, k)
    speed = np.linalg.norm(U[:, :2], axis=1)
    lip = (np.linalg.norm(cp, axis=1)
           + np.maximum(np.linalg.norm(c, axis=1), np.linalg.norm(c[j], axis=1)))
    slack = lip[:, None] * speed[None, :] * (h / (samples - 1)) / 2  # (n, k)
    return float(np.min(g.min(axis=1) - slack[:, None, :]))


def _solve(U, box, start, goal, tol_position, tol_angle, n, seconds) -> FreeBound:
    (x0, y0), (x1, y1) = box
    o = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    corners = np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]]) - o
    a_slope = _slope_rows(U, corners, n)
    rad = tol_position / math.cos(math.pi / 8)  # the octagon holding the position disc
    dirs = [(rad * math.cos(a), rad * math.sin(a)) for a in np.arange(8) * math.pi / 4]
    goal_rows = []
    for th in _goal_headings(float(goal[2]), tol_angle, n):
        for dp in dirs:
            row = _value_row((goal[0], goal[1], th), o, n, dp)
            row[-1] = -1.0  # V - M <= 0
            goal_rows.append(row)
    a_ub = sp.vstack([a_slope, sp.csr_matrix(np.array(goal_rows))]).tocsr()
    b_ub = np.concatenate([np.ones(a_slope.shape[0]), np.zeros(len(goal_rows))])
    obj = -_value_row(start, o, n)
    obj[-1] = 1.0  # minimise M - V(start)
    big = 10.0 / max(float(np.max(np.linalg.norm(U[:, :2], axis=1))), 1e-12)
    bounds = [(-big, big)] * (2 * n) + [(-1e6, 1e6)] * n + [(None, None)]
    res = linprog(obj, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs",
                  options={"time_limit": max(seconds, 1e-3)})
    if res.x is None or res.status not in (0, 1):
        return FreeBound(0.0)
    x = res.x
    c, f = np.column_stack([x[:n], x[n:2 * n]]), x[2 * n:3 * n]
    eps = max(0.0, -1.0 - verified_slope(c, f, U, corners)) + SAFETY

    def value_at(pose) -> float:
        return float(_value_row(pose, o, n)[:3 * n] @ x[:3 * n])

    def goal_max(th: float) -> float:  # exact over the position disc at heading th
        i, tau = _interp(th, n)
        k = (i + 1) % n
        cc, ff = (1 - tau) * c[i] + tau * c[k], (1 - tau) * f[i] + tau * f[k]
        return float(cc @ (np.asarray(goal[:2], float) - o) + np.linalg.norm(cc)
                     * tol_position + ff)

    top = max(goal_max(th) for th in _goal_headings(float(goal[2]), tol_angle, n))
    return FreeBound(max(0.0, (value_at(start) - top) / (1.0 + eps)), n, eps)


def free_bound(cs, box, start, goal, *, tol_position: float, tol_angle: float,
               deadline: float | None = None, knots=KNOTS) -> FreeBound:
    """The certificate bound of the module docstring for one query: ``box`` from
    :func:`origin_box`, poses ``(x, y, theta)`` (radians). With ``deadline``
    (``time.perf_counter()``) each programme gets the time left and none starts after it; the
    largest bound completed counts (0 when none)."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    try:
        U = control_polytope(cs)
    except (QhullError, ValueError):  # a degenerate cone: no certificate, no claim
        return FreeBound(0.0)
    best = FreeBound(0.0)
    for n in knots:
        left = math.inf if deadline is None else deadline - time.perf_counter()
        if left <= 0:
            break
        got = _solve(U, box, start, goal, tol_position, tol_angle, n,
                     left if math.isfinite(left) else 60.0)
        if got.duration > best.duration:
            best = got
    return best
