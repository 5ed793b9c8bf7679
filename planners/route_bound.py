"""Route-heading certificate bound: the shortest path's length and the heading it needs, together.

The path bound prices the origin's shortest path around the grown obstacles, the free-space
certificate (:mod:`.free_bound`) what turning costs with no obstacles; neither sees that an
assembly facing away from its route must turn round before it makes progress along it. This
certificate does, obstacles included.

Take the nodes ``n_k`` of the visibility graph of the grown obstacles (:mod:`.bounds`: the goal
and the convex corners) and ``D_k`` the length of the shortest path from ``n_k`` to the goal
(``D = 0`` at the goal). For a pose ``(p, theta)`` and a node ``n_k`` visible from ``p`` let
``rho = |n_k - p|``, ``phi`` the bearing of ``n_k`` from ``p`` and ``psi = theta - phi``, and

    T_k(p, theta) = a (rho + D_k) + s(rho) h(psi),    V(p, theta) = min over visible k of T_k,

with ``a <= 1 / max |v|`` over the controls, ``s(rho) = min(1, rho / rho0)`` and ``h >= 0``
periodic and piecewise linear on ``n`` equal intervals. ``V`` is a certificate (``dV/dt >=
-1`` along every motion of the plan, so ``T >= V(start) - max over the goal region of V``):

* **each term**: with ``(u_par, u_perp) = R(psi) v`` (the origin's velocity along and across
  the bearing), ``d rho/dt = -u_par`` and ``d psi/dt = w + u_perp / rho``, so

      dT_k/dt = -a u_par - s'(rho) u_par h(psi) + s(rho) h'(psi) (w + u_perp / rho),

  linear in ``1 / rho`` for ``rho >= rho0`` and in ``rho`` below it: ``>= -1`` for every
  ``rho > 0`` once it holds at ``1/rho = 0``, at ``rho = rho0`` (both sides) and at ``rho = 0``
  (:func:`_rows`). These are the rows of a linear programme over ``h``; the control polytope
  (:func:`.free_bound.control_polytope`) holds every twist of the plan, so its vertices
  suffice;
* **no downward jump**: ``p`` starts to see ``n_k`` when it crosses a window, the ray from
  ``n_k`` through a corner ``c`` beyond ``c``; there ``c`` is visible, the bearings agree,
  ``rho_k = rho_c + |c - n_k|`` and ``D_c <= |c - n_k| + D_k`` (shortest paths), so ``T_k >=
  T_c`` (``s`` grows, ``h >= 0``): the minimum never drops when a term joins it, and may only
  rise when one leaves;
* **the ends**: ``V(start)`` needs every node visible from the start and each ``D_k`` exact
  (:func:`_node_distances`: through the last bend); the goal region is clear of the grown
  obstacles, so the goal's own term bounds ``V`` there by ``a tol + s(tol) max h``.

"Visible" means that the segment misses the interior of the grown obstacles, decided with
exact predicates (:func:`.bounds.clear_of`: GEOS relate after the quick shrunk test), for the
graph's edges and for ``V`` alike, so the windows pass exactly through the nodes; the corners
are every convex corner the anchor reaches, also those the reduced graph reaches only
through their last bend (:func:`_term_nodes`).

The same construction for the reversed motion, anchored at the start (``D_k`` the distance
from the start, the controls negated), prices the heading the goal asks for:
``T >= min over the goal region of W``, with every node any pose of the goal region may see
(a segment from the goal within ``tol`` of a free one: the obstacles eroded by ``tol``) and
each term's least value over the region.

The programme (HiGHS by cutting planes, :func:`_solve`) imposes its rows at sample headings;
the result is then **verified** between them (the second derivative of ``dT/dt`` in ``psi``
bounds the dip below the samples, :func:`verified_slope`) and scaled by ``1 / (1 + eps)`` when
the check finds ``dT/dt >= -(1 + eps)`` only, as in :mod:`.free_bound`. Pure
numpy/scipy/shapely/highspy.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import highspy
import numpy as np
import scipy.sparse as sp
import shapely
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import QhullError

from stable_transport.lp import _highs

from . import bounds as B
from .free_bound import control_polytope

KNOTS = 72
"""Intervals of the relative heading ``psi`` (5 degrees)."""
LP_SAMPLES = 5
"""Headings per interval at which the programme imposes ``dT/dt >= -1`` and the verification
evaluates it (ends included)."""
DISC_SIDES = 128
"""Sides of the polygon circumscribing the linear-speed disc (``a = 1 / max |v|``: 0.03 %
below ``1 / speed_linear``)."""
RHO0 = (2.0, 4.0)
"""``rho0`` in assembly sizes, tried in turn (each result a proven bound; the largest counts)."""
CUT_ROUNDS = 30
"""At most this many cutting-plane rounds per programme (the last solution is verified
whatever it is)."""
CUT_TOL = 1e-9
"""A decrease row violated by more than this joins the programme."""
LOOK = 32
"""Candidate last bends tested for visibility at a time (shortest first)."""
SAFETY = 1e-9
"""Relative margin on the verified slope (floating-point rounding of the check)."""


@dataclass(frozen=True)
class RouteBound:
    """Proven bounds (s; 0 when none): ``start`` prices the start's heading against its route
    (``V``), ``goal`` the goal's (``W``); ``duration`` is the larger."""

    start: float = 0.0
    goal: float = 0.0

    @property
    def duration(self) -> float:
        return max(self.start, self.goal)


@dataclass(frozen=True)
class _Graph:
    nodes: np.ndarray  # (n, 2): start, goal, then ring vertices
    corner: np.ndarray  # (n,) bool: a possible bend
    prev: np.ndarray
    succ: np.ndarray
    dist: np.ndarray  # (2, n): reduced-graph distances from the start and from the goal
    blocker: object  # the grown obstacles shrunk by a relative 1e-9 (prepared): a quick test
    union: object


def _graph(union, start, goal, deadline=None) -> _Graph | None:
    """The reduced visibility graph of :func:`.bounds.shortest_path` (all of ``union``'s
    vertices; an edge exactly when the segment misses the obstacles' interior) and its
    Dijkstra distances from both ends; None past ``deadline``."""
    if union.is_empty:
        return None
    got = B.visibility_graph(union, start, goal, deadline=deadline, exact=True)
    if got is None:
        return None
    nodes, prev, succ, corner, graph, blocker = got
    dist = dijkstra(graph, indices=[0, 1])
    return _Graph(nodes, corner, prev, succ, dist, blocker, union)


def _visible(g: _Graph, p, cand: np.ndarray, region=None, deadline=None) -> np.ndarray | None:
    """Which of the nodes ``cand`` the point ``p`` sees: the segment misses the interior of
    the grown obstacles (exact predicates, :func:`.bounds.clear_of`), or with ``region`` (a
    prepared geometry) misses ``region`` altogether."""
    out = np.ones(len(cand), bool)
    if g.union.is_empty or not len(cand):
        return out
    for a in range(0, len(cand), B.CHUNK):
        if deadline is not None and time.perf_counter() > deadline:
            return None
        c = cand[a:a + B.CHUNK]
        segs = shapely.linestrings(np.stack([np.broadcast_to(p, (len(c), 2)), g.nodes[c]],
                                            axis=1))
        out[a:a + B.CHUNK] = (B.clear_of(g.union, g.blocker, segs) if region is None
                              else ~shapely.intersects(region, segs))
    return out


def _node_distances(g: _Graph, ks: np.ndarray, end: int, deadline=None) -> np.ndarray | None:
    """Shortest-path lengths from the end ``end`` (0 start, 1 goal) to the nodes ``ks``: the
    reduced graph's distance is exact at a bend (the path arrives along a supporting line) but
    may be long at a path's last node, so each is the least ``D_b + |b - k|`` over the nodes
    ``b`` it sees along a line supporting ``b`` (the last bend), and its own."""
    out = g.dist[end, ks].copy()
    idx = np.arange(len(g.nodes))
    usable = (g.corner & (idx >= 2)) | (idx == end)
    usable &= np.isfinite(g.dist[end])
    for i, k in enumerate(ks):
        if i % B.ROW_BLOCK == 0:  # [i, j]: the line j -> ks[i] supports node j (in blocks)
            sup = B.supporting_at(g.nodes, g.prev, g.succ, ks[i:i + B.ROW_BLOCK])
        cand = np.nonzero(sup[i % B.ROW_BLOCK] & usable & (idx != k))[0]
        lengths = g.dist[end, cand] + np.hypot(*(g.nodes[cand] - g.nodes[k]).T)
        shorter = lengths < out[i]
        cand, lengths = cand[shorter], lengths[shorter]
        order = np.argsort(lengths, kind="stable")
        for a in range(0, len(order), LOOK):  # nearest first: the first one seen is the least
            if deadline is not None and time.perf_counter() > deadline:
                return None
            part = order[a:a + LOOK]
            vis = _visible(g, g.nodes[k], cand[part])
            if vis.any():
                out[i] = float(lengths[part][np.argmax(vis)])
                break
    return out


def _interp_rows(psi: np.ndarray, n: int) -> np.ndarray:
    """Rows (len(psi), n) with ``row @ h = h(psi)`` (piecewise linear, period 2 pi)."""
    t = (np.asarray(psi, float) % (2 * math.pi)) / (2 * math.pi / n)
    i = np.floor(t).astype(int) % n
    tau = t - np.floor(t)
    rows = np.zeros((len(t), n))
    np.add.at(rows, (np.arange(len(t)), i), 1 - tau)
    np.add.at(rows, (np.arange(len(t)), (i + 1) % n), tau)
    return rows


def _families(U, psi, rho0):
    """``(upar, gp, gh)`` of the four row families at the headings ``psi`` (S,) for the
    controls ``U`` (k, 3): ``dT/dt = -a upar + gp h'(psi) + gh h(psi)``; shapes (4, S, k)."""
    c, s = np.cos(psi)[:, None], np.sin(psi)[:, None]
    upar = c * U[:, 0] - s * U[:, 1]
    uperp = s * U[:, 0] + c * U[:, 1]
    w = np.broadcast_to(U[:, 2], upar.shape)
    zero = np.zeros_like(upar)
    gp = np.stack([w, w + uperp / rho0, w + uperp / rho0, uperp / rho0])
    gh = np.stack([zero, zero, -upar / rho0, -upar / rho0])
    return np.broadcast_to(upar, gp.shape), gp, gh


def _grid(U, rho0, n, samples):
    """:func:`_families` at ``samples`` headings per interval (ends included): ``(upar, gp,
    gh)`` of shape (4 families, n intervals, samples, vertices), and the samples' ``tau``."""
    tau = np.linspace(0.0, 1.0, samples)
    psi = (np.arange(n)[:, None] + tau[None, :]) * (2 * math.pi / n)
    shape = (4, n, samples, len(U))
    return tuple(x.reshape(shape) for x in _families(U, psi.ravel(), rho0)), tau


def _rows(U, a, rho0, n, samples, grid=None):
    """``-(gp h' + gh h) <= 1 - a upar`` at ``samples`` headings per interval, every family
    and vertex: a sparse (rows, n) matrix (two entries a row), the right-hand side and each
    row's ``gp``; the rows of one family, interval and heading are consecutive (one per
    vertex)."""
    d = 2 * math.pi / n
    (upar, gp, gh), tau = grid or _grid(U, rho0, n, samples)
    shape, j = upar.shape, np.arange(n)
    t = tau[None, None, :, None]
    cj = -(-gp / d + gh * (1 - t))
    ck = -(gp / d + gh * t)
    jj = np.broadcast_to(j[None, :, None, None], shape).ravel()
    rows = np.arange(cj.size)
    mat = sp.csr_matrix((np.concatenate([cj.ravel(), ck.ravel()]),
                         (np.concatenate([rows, rows]), np.concatenate([jj, (jj + 1) % n]))),
                        shape=(cj.size, n))
    return mat, (1 - a * upar).ravel(), gp.ravel()


def verified_slope(h: np.ndarray, U, a, rho0, samples: int = LP_SAMPLES, grid=None) -> float:
    """A proven lower bound on ``dT/dt`` of every term over every heading, ``rho`` and vertex
    of ``U``: on each interval ``h`` is linear and ``u_par``, ``u_perp`` are sinusoids, so
    ``dT/dt`` has second derivative at most ``L2 = |v| (a + (3 |h'| + max h) / rho0)`` in
    ``psi`` and lies above its samples' interpolant less ``L2 delta^2 / 8`` (``delta`` the
    spacing)."""
    n = len(h)
    d = 2 * math.pi / n
    (upar, gp, gh), tau = grid or _grid(U, rho0, n, samples)
    j = np.arange(n)
    k = (j + 1) % n
    hp = (h[k] - h[j]) / d  # (n,)
    hv = (1 - tau)[None, :] * h[j][:, None] + tau[None, :] * h[k][:, None]  # (n, S)
    g = -a * upar + gp * hp[None, :, None, None] + gh * hv[None, :, :, None]
    low = np.minimum(g[:, :, :-1], g[:, :, 1:]).min(axis=(0, 2))  # (n, m): per interval
    speed = np.linalg.norm(U[:, :2], axis=1)
    l2 = speed[None, :] * (a + (3 * np.abs(hp) + np.maximum(h[j], h[k]))[:, None] / rho0)
    return float(np.min(low - l2 * (d / (samples - 1)) ** 2 / 8))


def _solve(U, a, rho0, n, terms, goal_cap, seconds):
    """Maximise ``t - goal_cap max h`` with ``t <= c_i + s_i h(psi_i)`` for every term row
    ``(c_i, s_i, psi_i)``; the verified, scaled ``h`` and its ``eps`` (None if it fails)."""
    grid = _grid(U, rho0, n, LP_SAMPLES)  # once, for the rows and their verification
    a_dec, b_dec, gp = _rows(U, a, rho0, n, LP_SAMPLES, grid)
    c0, s0, psi = terms
    hrow = sp.csr_matrix(_interp_rows(psi, n) * s0[:, None])
    # variables (h (n), t, M): t - s h(psi) <= c ; h_j - M <= 0 ; decrease rows
    one = sp.csr_matrix(np.ones((len(c0), 1)))
    zc = sp.csr_matrix((len(c0), 1))
    a_t = sp.hstack([-hrow, one, zc])
    a_m = sp.hstack([sp.identity(n), sp.csr_matrix((n, 1)), -sp.csr_matrix(np.ones((n, 1)))])
    a_d = sp.hstack([a_dec, sp.csr_matrix((a_dec.shape[0], 2))])
    obj = np.zeros(n + 2)
    obj[n], obj[n + 1] = -1.0, goal_cap
    big = 1e3 * rho0 / max(float(np.max(np.linalg.norm(U[:, :2], axis=1))), 1e-12)
    hs = _highs()
    inf = highspy.kHighsInf
    hs.addVars(n + 2, np.r_[np.zeros(n), -inf, 0.0], np.r_[np.full(n, big), inf, inf])
    hs.changeColsCost(n + 2, np.arange(n + 2, dtype=np.int32), obj)
    _add_rows(hs, sp.vstack([a_t, a_m]).tocsr(), np.concatenate([c0, np.zeros(n)]))
    # cutting planes: first, of each family, interval and heading, the rows of the control
    # moving fastest along the bearing (the binding one for h = 0) and of the two turning the
    # relative heading fastest either way (the binding ones for a steep h), then every row the
    # solution violates, until none is; HiGHS starts each round from the last basis
    groups, m = a_dec.shape[0] // len(U), len(U)
    base = np.arange(groups) * m
    active = np.zeros(a_dec.shape[0], bool)
    turn = gp.reshape(groups, m)
    for pick in (np.argmin(b_dec.reshape(groups, m), axis=1), np.argmin(turn, axis=1),
                 np.argmax(turn, axis=1)):
        active[base + pick] = True
    _add_rows(hs, a_d[active], b_dec[active])
    x, t_end = None, time.perf_counter() + seconds
    for _ in range(CUT_ROUNDS):
        left = t_end - time.perf_counter()
        if left <= 0:
            break  # (the last solution is still verified: a proven bound, if a looser one)
        hs.setOptionValue("time_limit", left)
        hs.run()
        if hs.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            break
        x = np.asarray(hs.getSolution().col_value, float)
        new = (a_dec @ x[:n] - b_dec > CUT_TOL) & ~active
        if not new.any():
            break
        active |= new
        _add_rows(hs, a_d[new], b_dec[new])
    if x is None:
        return None
    h = np.maximum(x[:n], 0.0)
    slope = verified_slope(h, U, a, rho0, LP_SAMPLES, grid)
    if not (np.all(np.isfinite(h)) and math.isfinite(slope)):
        return None
    return h, max(0.0, -1.0 - slope) + SAFETY


def _add_rows(hs, mat: sp.csr_matrix, upper: np.ndarray) -> None:
    """``mat x <= upper`` as new rows of the HiGHS model ``hs``."""
    mat = sp.csr_matrix(mat)
    hs.addRows(mat.shape[0], np.full(mat.shape[0], -highspy.kHighsInf), upper,
               mat.nnz, mat.indptr[:-1].astype(np.int32), mat.indices.astype(np.int32),
               mat.data)


def _term_nodes(g: _Graph, end_anchor: int, deadline=None) -> np.ndarray | None:
    """The certificate's nodes: the anchor and every convex corner it reaches (not the other
    end: a term there would be the path bound itself). A corner no edge of the reduced graph
    reaches (no line supports it at both ends) may still be reached through its last bend,
    and every corner a path could graze must be a term (the windows' argument): those are
    kept when their exact distance is finite."""
    idx = np.arange(len(g.nodes))
    cand = (g.corner & (idx >= 2)) | (idx == end_anchor)
    ks = np.nonzero(cand & np.isfinite(g.dist[end_anchor]))[0]
    lost = np.nonzero(cand & ~np.isfinite(g.dist[end_anchor]))[0]
    if len(lost):
        d = _node_distances(g, lost, end_anchor, deadline)
        if d is None:
            return None
        ks = np.union1d(ks, lost[np.isfinite(d)])
    return ks


def _start_terms(g: _Graph, p, theta, end_anchor: int, deadline):
    """Term rows at an exact pose ``(p, theta)`` (the anchor is the other end): every node it
    sees, ``(rho, D, psi)``."""
    ks = _term_nodes(g, end_anchor, deadline)
    if ks is None:
        return None
    vis = _visible(g, p, ks, deadline=deadline)
    if vis is None:
        return None
    ks = ks[vis]
    dist = _node_distances(g, ks, end_anchor, deadline)
    if dist is None or not len(ks):
        return None
    v = g.nodes[ks] - p
    rho = np.hypot(*v.T)
    psi = theta - np.arctan2(v[:, 1], v[:, 0])
    return rho, dist, psi


def _region_nodes(g: _Graph, p, tol: float, end_anchor: int, deadline=None):
    """The term nodes some point within ``tol`` of ``p`` may see (a superset): a point ``q``
    sees ``n_k`` only if the segment from ``p`` keeps out of the points deeper than ``tol``
    in the obstacles (every point of it is within ``tol`` of the segment from ``q``). The
    buffer's chords cut the arcs at concave corners, so it erodes a little more (its vertices
    then lie outside the exact arcs)."""
    ks = _term_nodes(g, end_anchor, deadline)
    if ks is None:
        return None
    scale = float(np.max(np.abs(g.nodes))) + 1.0
    eroded = g.union.buffer(-(tol + 1e-9 * scale) / math.cos(math.pi / (4 * B.PATH_QUAD_SEGS)),
                            quad_segs=B.PATH_QUAD_SEGS)
    shapely.prepare(eroded)
    vis = _visible(g, p, ks, region=eroded, deadline=deadline)
    return None if vis is None else ks[vis]


def _region_terms(g: _Graph, p, theta, tol, tol_a, end_anchor: int, deadline):
    """Term rows bounding every term of every pose of the region (``|q - p| <= tol``,
    ``|theta' - theta| <= tol_a``) from below: the nodes any of its poses may see
    (:func:`_region_nodes`), each with its least ``rho`` and the headings (range ends and
    knots) where ``h`` is least."""
    ks = _region_nodes(g, p, tol, end_anchor, deadline)
    if ks is None:
        return None
    dist = _node_distances(g, ks, end_anchor, deadline)
    if dist is None or not len(ks):
        return None
    v = g.nodes[ks] - p
    r = np.hypot(*v.T)
    rho = np.maximum(r - tol, 0.0)
    spread = tol_a + np.where(r > tol, np.arcsin(np.minimum(1.0, tol / np.maximum(r, 1e-300))),
                              math.pi)
    return rho, dist, theta - np.arctan2(v[:, 1], v[:, 0]), np.minimum(spread, math.pi)


def _expand(rho, dist, psi, spread, n):
    """Rows at the ends of each heading range and the knots inside it (a piecewise-linear
    ``h`` is least there)."""
    d = 2 * math.pi / n
    out_r, out_d, out_p = [], [], []
    for r, D, c, w in zip(rho, dist, psi, spread, strict=True):
        pts = [c - w, c + w] + [k * d for k in range(math.ceil((c - w) / d),
                                                     math.floor((c + w) / d) + 1)]
        out_r += [r] * len(pts)
        out_d += [D] * len(pts)
        out_p += pts
    return np.array(out_r), np.array(out_d), np.array(out_p)


@dataclass(frozen=True)
class RouteCertificate:
    """One solved certificate: ``value(p, theta)`` is ``V`` (or ``W``) of the module docstring
    scaled by ``1 / (1 + eps)``, so it falls at most at rate 1 along every motion of the plan
    (``reverse``: rises at most at rate 1). For tests and figures; the bound itself needs
    ``V`` only at the ends."""

    graph: _Graph
    anchor: int  # 1: the goal (V), 0: the start (W)
    h: np.ndarray
    a: float
    rho0: float
    eps: float

    def value(self, p, theta: float) -> float:
        got = _start_terms(self.graph, np.asarray(p, float)[:2], theta, self.anchor, None)
        if got is None:
            return math.inf
        rho, dist, psi = got
        s = np.minimum(1.0, rho / self.rho0)
        t = self.a * (rho + dist) + s * (_interp_rows(psi, len(self.h)) @ self.h)
        return float(np.min(t)) / (1.0 + self.eps)


def route_bound(cs, geometry, start, goal, *, tol_position: float, tol_angle: float,
                size: float, deadline: float | None = None, keep: list | None = None
                ) -> RouteBound:
    """The two certificate bounds of the module docstring for one query (``geometry`` from
    :func:`.bounds.bound_geometry`, ``size`` the assembly's size: ``rho0 = RHO0 x size``).
    With ``deadline`` (``time.perf_counter()``) nothing starts after it and what completed
    counts. ``keep``: a list that receives each solved :class:`RouteCertificate`."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    _, pieces, union = geometry
    try:
        U = control_polytope(cs, DISC_SIDES)
    except (QhullError, ValueError):  # a degenerate cone: no certificate, no claim
        return RouteBound()
    a = 1.0 / float(np.max(np.linalg.norm(U[:, :2], axis=1)))
    g = _graph(union, start[:2], goal[:2], deadline)
    if g is None or not np.isfinite(g.dist[0, 1]) or g.dist[0, 1] <= 0:
        return RouteBound()
    n = KNOTS
    # V (anchored at the goal, at the start) needs the goal's own term to cover the goal
    # region: the region clear of the grown obstacles
    ends = []
    if B.goal_region_clear(pieces, goal, tol_position):
        got = _start_terms(g, start[:2], start[2], 1, deadline)
        if got is not None:
            ends.append((0, got, U))
    got = _region_terms(g, goal[:2], goal[2], tol_position, tol_angle, 0, deadline)
    if got is not None:  # W: anchored at the start, the controls reversed, over the goal region
        ends.append((1, _expand(*got, n), -U))
    best = [0.0, 0.0]
    for rho0 in (k * size for k in RHO0):
        for which, (rho, dist, psi), controls in ends:
            left = math.inf if deadline is None else deadline - time.perf_counter()
            if left <= 0:
                break
            cap = min(1.0, tol_position / rho0) if which == 0 else 0.0
            s = np.minimum(1.0, rho / rho0)
            got = _solve(controls, a, rho0, n, (a * (rho + dist), s, psi), cap,
                         left if math.isfinite(left) else 60.0)
            if got is None:
                continue
            h, eps = got
            value = float(np.min(a * (rho + dist) + s * (_interp_rows(psi, n) @ h)))
            if which == 0:  # less the most V can be over the goal region
                value -= a * tol_position + cap * float(np.max(h))
            best[which] = max(best[which], max(0.0, value) / (1.0 + eps))
            if keep is not None:
                keep.append(RouteCertificate(g, 1 - which, h, a, rho0, eps))
    return RouteBound(*best)
