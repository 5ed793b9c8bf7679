"""Can the footprint reach the goal at all? A discrete search over free configuration space
(issue 22: "no plan" answered fast, as a proof where it can be).

The configuration space ``(x, y, theta)`` is cut into cells: squares of side ``h`` for the
origin of the assembly frame, ``headings`` bins of width ``2 hw`` for its heading. A cell is
**blocked** only when every pose in it collides, proven on a lattice:

- a floor square of the grid is *occupied* when it lies wholly inside an obstacle (its centre
  inside the obstacle eroded by half the square's diagonal) or wholly outside the workspace;
- for a heading bin with centre ``theta_k``, a lattice offset ``o = (i h, j h)`` *belongs* to the
  footprint when the body point ``R(-theta_k) o`` lies in the bodies' union at a distance of at
  least ``|o| hw`` from its boundary: then for every heading of the bin some body point sits at
  offset ``o`` from the origin (the point ``R(-theta) o`` travels at most ``|o| hw`` along its
  arc);
- a cell ``c`` of bin ``k`` is blocked when ``c + o`` is occupied for some offset ``o`` of bin
  ``k``: wherever the origin is in square ``c``, that body point lies in square ``c + o``,
  inside an obstacle or outside the workspace.

The heading bin's slack can sit on the obstacles' side instead (for thin bodies such as a
fixture's walls, which hold no point ``|o| hw`` deep): a cell is also blocked when some offset
``o`` with ``R(-theta_k) o`` in the bodies has ``depth(c + o) > h / sqrt(2) + |o| hw``, where
``depth`` is the distance from that square's centre to free floor (inside an obstacle or
outside the workspace, exact shapely distances): for every pose of the cell that body point
lies within ``h / sqrt(2) + |o| hw`` of the square's centre (the origin within the square, the
point's arc no longer than ``|o| hw``), so inside. Offsets are tested in ``DEPTH_LEVELS`` bands
of ``|o|``, each against its band's largest ``|o|``.

Any collision-free motion passes through a chain of cells that touch (faces, edges or
corners; headings wrap round), none of them blocked. So when no unblocked cell that meets the
goal region is connected to the start's cell (26-connectivity, with the heading periodic), no
motion of the assembly, whatever its controls, reaches the goal: a **proof**. The obstacles
are those of the planner (grown by its clearance, the workspace shrunk by it), so the proof
says no motion that keeps the planning clearance exists.

When the proof does not close, the same search with cells blocked as soon as the footprint at
the cell's centre collides (a sampled test, not a proof) says whether the goal is reachable at
this resolution: a **resolution-limited** answer, reported as such and never used to refuse a
plan.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely
from scipy import fft as sfft
from scipy import ndimage

HEADINGS = 36
"""Heading bins (10 degrees)."""
CELLS_PER_SIZE = 8
"""Floor squares per assembly size (coarser on large floors, ``MAX_CELLS``)."""
MAX_CELLS = 60_000
"""At most this many floor squares per heading bin."""
DEPTH_LEVELS = 3
"""Bands of lattice offsets by distance from the frame origin for the obstacle-side test."""


@dataclass(frozen=True)
class Reach:
    """The answer: ``reachable`` True / False, or None when the clock stopped the search;
    ``proof`` says a False is proven (module docstring), else resolution-limited."""

    reachable: bool | None
    proof: bool
    cell: float
    headings: int
    seconds: float

    def describe(self, unit: str = "") -> str:
        u = f" {unit}" if unit else ""
        res = f"{self.cell:.3g}{u} cells, {self.headings} heading bins"
        if self.reachable is None:
            return f"free-space search not finished in time ({res})"
        if self.reachable:
            return (f"goal reachable in the free configuration space ({res}; by any motion: "
                    "the turning radius of a stable push is not counted, so a path may "
                    "still not exist)")
        if self.proof:
            return ("proof: no motion of the assembly that keeps the planning clearance "
                    f"reaches the goal region (free configuration space searched at {res}, "
                    "every blocked cell wholly in collision)")
        return ("resolution-limited: no path through free cells at this resolution "
                f"({res}; cells tested at their centres, not a proof)")


def _grid(bodies, workspace, cell, cells_per_size):
    """``(workspace array, footprint polygon, reach of the footprint from the frame origin,
    cell size)``: ``cell``, or the footprint's size over ``cells_per_size`` (at least what keeps
    the floor grown by the reach under ``MAX_CELLS`` cells)."""
    ws = np.asarray(workspace, float)
    fp = shapely.union_all([shapely.Polygon(b) for b in bodies])
    pts = np.vstack([np.asarray(b, float) for b in bodies])
    rmax = float(np.max(np.hypot(pts[:, 0], pts[:, 1])))
    size = float(max(pts.max(axis=0) - pts.min(axis=0)))
    span = ws[1] - ws[0] + 2 * rmax
    h = cell if cell is not None else max(size / cells_per_size,
                                          math.sqrt(span[0] * span[1] / MAX_CELLS))
    return ws, fp, rmax, h


def _occupied(obstacles, lo, hi, xs, ys, h, inner: bool) -> np.ndarray:
    """Floor squares (len(xs), len(ys)) wholly in an obstacle or outside ``[lo, hi]``
    (``inner``), or whose centre is (``inner=False``); ``obstacles``: polygons or one shapely
    geometry."""
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    e = h / 2 if inner else 0.0
    out = (X + e < lo[0]) | (X - e > hi[0]) | (Y + e < lo[1]) | (Y - e > hi[1])
    u = obstacles if isinstance(obstacles, shapely.Geometry) else \
        shapely.union_all([shapely.Polygon(o) for o in obstacles]) if len(obstacles) else None
    if u is not None and not u.is_empty:
        if inner:
            u = u.buffer(-h * math.sqrt(0.5) * (1 + 1e-9), quad_segs=4)
        if not u.is_empty:
            shapely.prepare(u)
            out |= shapely.contains_xy(u, X, Y) if inner else shapely.intersects_xy(u, X, Y)
    return out


def _depth(obstacles, lo, hi, xs, ys) -> np.ndarray:
    """At each square's centre, a lower bound on its distance to free floor: the larger of its
    depth inside the obstacles' union and its distance outside ``[lo, hi]`` (0 on free floor;
    exact shapely distances)."""
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    out = np.hypot(np.maximum(0.0, np.maximum(lo[0] - X, X - hi[0])),
                   np.maximum(0.0, np.maximum(lo[1] - Y, Y - hi[1])))
    u = obstacles if isinstance(obstacles, shapely.Geometry) else \
        shapely.union_all([shapely.Polygon(o) for o in obstacles]) if len(obstacles) else None
    if u is not None and not u.is_empty:
        shapely.prepare(u)
        ins = shapely.contains_xy(u, X, Y)
        if ins.any():
            d = np.zeros(X.shape)
            # GEOS projects onto edges whose squared length can underflow (slivers 1e-292
            # thin): it flags a division by zero but still returns the exact distance
            with np.errstate(divide="ignore"):
                d[ins] = shapely.distance(u.boundary, shapely.points(X[ins], Y[ins]))
            out = np.maximum(out, np.where(np.isfinite(d), d, 0.0))  # 0: a lower bound
    return out


def _offsets(footprint, rmax, h, theta, hw, proof: bool) -> np.ndarray:
    """Lattice offsets (k, 2) of the footprint for the heading bin (module docstring)."""
    n = int(math.ceil(rmax / h)) + 1
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    ox, oy = i * h, j * h
    c, s = math.cos(theta), math.sin(theta)
    qx, qy = c * ox + s * oy, -s * ox + c * oy  # R(-theta) o
    inside = shapely.contains_xy(footprint, qx, qy) if proof else \
        shapely.intersects_xy(footprint, qx, qy)
    if proof and inside.any():
        idx = np.flatnonzero(inside)
        d = shapely.distance(footprint.boundary, shapely.points(qx[idx], qy[idx]))
        keep = d >= np.hypot(ox[idx], oy[idx]) * hw * (1 + 1e-9) + 1e-12
        inside[idx[~keep]] = False
    return np.column_stack([i[inside], j[inside]])


class _Correlator:
    """``blocked[c] = any(occ_l[c + o] for l, o in offsets_l)`` (out of range: not occupied)
    for the occupancy maps ``occ_l`` (``(L, nx, ny)``), each with its own offset set per call,
    as FFT correlations of integer counts: the maps' transforms are computed once, the offset
    sets' in one batched transform (:meth:`spectrum`, shared by every correlator of the same
    padded size), and the counts summed before one inverse transform (:meth:`apply`; a sum of
    non-negative whole counts is positive when one is; exact after rounding: the counts are
    far below the float's precision)."""

    def __init__(self, occ, reach: int):
        occs = np.asarray(occ)
        self.shape = occs.shape[1:]
        # offsets reach ``reach`` cells either way: a wrapped index of a cell of the map lands
        # in the zero padding when the padded length is at least ``m + reach``
        self.size = tuple(sfft.next_fast_len(m + reach, real=True) for m in self.shape)
        self.f_occ = sfft.rfft2(occs.astype(float), self.size)

    def spectrum(self, offsets):
        """``(maps used, transforms of their offset sets)`` for :meth:`apply`."""
        sets = list(offsets)
        use = [k for k, o in enumerate(sets) if len(o)]
        if not use:
            return use, None
        kern = np.zeros((len(use), *self.size))
        for row, k in enumerate(use):
            o = np.asarray(sets[k]).reshape(-1, 2)
            # correlation as a convolution: offset o goes to index -o (mod the padded size)
            kern[row, (-o[:, 0]) % self.size[0], (-o[:, 1]) % self.size[1]] = 1.0
        return use, sfft.rfft2(kern)

    def apply(self, use, f_kern) -> np.ndarray:
        if not use:
            return np.zeros(self.shape, bool)
        nx, ny = self.shape
        f_occ = self.f_occ if len(use) == len(self.f_occ) else self.f_occ[use]
        f = np.einsum("lij,lij->ij", f_occ, f_kern)
        count = sfft.irfft2(f, self.size)[:nx, :ny]
        return count > 0.5


def _connected(free, start_idx, goal_mask, open_border: bool = False) -> bool:
    """A 26-connected path of free cells (heading axis 0, periodic) joins the start cell to a
    goal cell; with ``open_border`` (a window of the floor) every free cell on the window's
    border counts as joined to the start (what lies outside is not searched)."""
    lab, n = ndimage.label(free, structure=np.ones((3, 3, 3), bool))
    parent = np.arange(n + 1)

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    last, first = lab[-1], lab[0]
    nx, ny = last.shape
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            a = last[max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj)]
            b = first[max(0, di):nx - max(0, -di), max(0, dj):ny - max(0, -dj)]
            m = (a > 0) & (b > 0)
            for p, q in set(zip(a[m].tolist(), b[m].tolist(), strict=True)):
                rp, rq = find(p), find(q)
                if rp != rq:
                    parent[rp] = rq
    roots = set()
    if start_idx is not None:
        s = lab[start_idx]
        if s == 0:
            return True  # the start cell blocked: cannot happen for a free start; no claim
        roots.add(find(int(s)))
    if open_border:
        edge = np.concatenate([lab[:, 0, :].ravel(), lab[:, -1, :].ravel(),
                               lab[:, :, 0].ravel(), lab[:, :, -1].ravel()])
        roots |= {find(int(e)) for e in np.unique(edge) if e > 0}
    goals = np.unique(lab[goal_mask & free])
    return any(find(int(g)) in roots for g in goals if g > 0)


FLOOD_CAP = 1_000_000
"""A window's depth-first search (:func:`_joined`) gives up after this many cells."""


def _joined(free, start_idx, goal_mask, open_border: bool) -> bool:
    """:func:`_connected`; in a window (``open_border``) first the compiled depth-first search
    from the goal's free cells (:func:`stable_transport.planners.fastgeom.flood_reaches`),
    which visits only the goal's own component when that is enclosed (a pocket: the proof's
    case) and soon meets the border when it is not; past ``FLOOD_CAP`` cells, the labelling."""
    if open_border and (start_idx is None or free[start_idx]):
        from .fastgeom import flood_reaches  # noqa: PLC0415

        sk, si, sj = start_idx if start_idx is not None else (-1, 0, 0)
        seeds = np.flatnonzero(goal_mask & free).astype(np.int64)
        got = flood_reaches(free, seeds, int(sk), int(si), int(sj), True, FLOOD_CAP)
        if got >= 0:
            return bool(got)
    return _connected(free, start_idx, goal_mask, open_border)


def _free(fp, rmax, h, thetas, obstacles, ws, xs, ys, proof: bool, deadline=None):
    """Free cells ``(len(thetas), len(xs), len(ys))`` (heading bins centred on ``thetas``,
    squares centred on ``xs`` x ``ys``), or None past ``deadline``. Proof mode blocks a cell by
    either test of the module docstring: the turn's slack inside the body, or inside the
    obstacles (``DEPTH_LEVELS`` bands of offsets).

    Quarter turns are exact on the square lattice: the offsets of the bin ``theta + pi/2`` are
    those of ``theta`` turned by a quarter (the same body point ``R(-theta) o``, at the same
    ``|o|``), so when the bins split the circle evenly into a multiple of 4, the offsets and their
    transforms are computed for the first quarter of the bins only, and bin ``k + r n/4`` is
    bin ``k``'s correlation with the occupancy turned back by ``r`` quarters, turned forward
    again (:func:`_quarter_bins`)."""
    hw = math.pi / len(thetas)
    occ = _occupied(obstacles, ws[0], ws[1], xs, ys, h, inner=proof)
    free = np.empty((len(thetas), len(xs), len(ys)), bool)
    reach_cells = int(math.ceil(rmax / h)) + 1
    if proof:  # one correlation of both tests: the body-slack map, then the depth bands
        depth = _depth(obstacles, ws[0], ws[1], xs, ys)
        radii = rmax * np.arange(1, DEPTH_LEVELS + 1) / DEPTH_LEVELS
        occ = np.stack([occ] + [depth > (h * math.sqrt(0.5) + r * hw) * (1 + 1e-9) + 1e-12
                                for r in radii])
    else:
        occ = occ[None]
    turns = 4 if _quarter_bins(thetas) else 1
    base = len(thetas) // turns
    # turned by r quarters: occ_r[d] = occ[R^r d + t] (np.rot90 by -r), R (i, j) = (-j, i)
    corrs = [_Correlator(np.rot90(occ, -r, axes=(1, 2)), reach_cells) for r in range(turns)]
    for k in range(base):
        if deadline is not None and time.perf_counter() > deadline:
            return None
        th = float(thetas[k])
        body = _offsets(fp, rmax, h, th, hw, proof)
        if proof:
            o = _offsets(fp, rmax, h, th, 0.0, proof)
            band = np.searchsorted(radii, np.hypot(*o.T) * h * (1 - 1e-12))
            sets = [body] + [o[band == j] for j in range(DEPTH_LEVELS)]
        else:
            sets = [body]
        spectra = {}
        for r, corr in enumerate(corrs):
            if corr.size not in spectra:
                spectra[corr.size] = corr.spectrum(sets)
            free[k + r * base] = ~np.rot90(corr.apply(*spectra[corr.size]), r)
    return free


def _quarter_bins(thetas) -> bool:
    """The bins split the circle evenly into a multiple of 4 (``theta_k = theta_0 + 2 pi k /
    n``), so bin ``k + n/4`` is bin ``k`` turned by a quarter."""
    n = len(thetas)
    if n % 4 or n == 0:
        return False
    step = 2 * math.pi / n
    return bool(np.allclose(np.asarray(thetas, float) - thetas[0], step * np.arange(n),
                            rtol=0.0, atol=1e-12))


def search(bodies, obstacles, workspace, start, goal, tol_position: float, tol_angle: float,
           *, headings: int = HEADINGS, cell: float | None = None,
           deadline: float | None = None, proof: bool = True,
           window: float | None = None) -> Reach:
    """The free-space search of the module docstring (``proof=False``: the sampled variant).
    ``obstacles`` and ``workspace`` as the planner checks them (grown, shrunk). With
    ``window`` only the floor within that distance of the goal is searched, its border open
    (joined to the start): a no is then a proof that the goal's free region is enclosed."""
    t0 = time.perf_counter()
    ws, fp, rmax, h = _grid(bodies, workspace, cell, CELLS_PER_SIZE)
    lo, hi = ws[0] - rmax, ws[1] + rmax  # the origin stays within rmax of the workspace
    g = np.asarray(goal, float)
    opened = False
    if window is not None:
        wlo, whi = np.maximum(lo, g[:2] - window), np.minimum(hi, g[:2] + window)
        opened = bool(np.any(wlo > lo) or np.any(whi < hi))
        lo, hi = wlo, whi
    xs = np.arange(lo[0] + h / 2, hi[0] + h, h)
    ys = np.arange(lo[1] + h / 2, hi[1] + h, h)
    hw = math.pi / headings
    thetas = -math.pi + hw + 2 * hw * np.arange(headings)
    free = _free(fp, rmax, h, thetas, obstacles, ws, xs, ys, proof, deadline)
    if free is None:
        return Reach(None, proof, h, headings, time.perf_counter() - t0)

    def index(x, y, th):
        kk = int(((th + math.pi) % (2 * math.pi)) // (2 * hw)) % headings
        return kk, int(min(len(xs) - 1, max(0, (x - lo[0]) // h))), \
            int(min(len(ys) - 1, max(0, (y - lo[1]) // h)))

    st_ = np.asarray(start, float)
    inside = bool(np.all(st_[:2] >= lo) and np.all(st_[:2] <= hi))
    s = index(*st_) if inside else None
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    near = np.hypot(np.maximum(0, np.abs(X - g[0]) - h / 2),
                    np.maximum(0, np.abs(Y - g[1]) - h / 2)) <= tol_position
    dth = np.abs((thetas - g[2] + math.pi) % (2 * math.pi) - math.pi)
    ok_th = dth <= tol_angle + hw
    goal_mask = ok_th[:, None, None] & near[None]
    reach = _joined(free, s, goal_mask, open_border=opened or s is None)
    return Reach(reach, proof, h, headings, time.perf_counter() - t0)


LADDER = ((8, 36, None), (24, 72, 4.0), (24, 72, 8.0), (16, 72, None), (24, 72, None))
"""Searches tried in turn while the proof does not close: floor squares per assembly size,
heading bins, and the window about the goal in assembly sizes (None: the whole floor). Fine
cells in a small window first: a goal in a pocket is proven enclosed cheaply."""
FIRST_RUNGS = 2
"""The rungs the planner runs before its search (the whole floor coarse, the goal's small
window); the rest (the larger window, the whole floor fine) only when its first lattice has
found no path (``plan``: every proof of the suite and of 69 random queries, seeds 2 and 31,
came from the first three; of 78 more (the suite, the held-out maps, random seeds 7, 8 and
44), the 8-size window closed one only, which the whole floor coarse had closed already).
Since stop 35 the 8-size window waits with the fine rungs: before, it ran in 5 of 15 random
queries whose first look found nothing (``--time-limit 10``; in the others the rate of the
rungs before it said it would not end in time), at 0.22-0.73 s of CPU, and closed none."""


def no_plan(bodies, obstacles, workspace, start, goal, tol_position, tol_angle, *,
            deadline: float | None = None, ladder=LADDER, sampled: bool = True,
            last: Reach | None = None) -> Reach:
    """The proof search along ``ladder`` until it closes (a proof), the ladder ends or the
    clock passes ``deadline`` (a search the clock stops answers nothing; a rung the floor's
    cell cap makes equal to an earlier one is skipped); then, ``sampled``, the sampled search
    at the finest resolution reached says whether the goal is reachable there (a
    resolution-limited no) when time remains. ``last``: the whole-floor answer of an earlier
    part of the ladder (``ladder=LADDER[FIRST_RUNGS:]`` goes on from
    ``LADDER[:FIRST_RUNGS]``): its resolution stands when no finer rung ends, and its rate
    of work tells whether a rung can end in time."""
    pts = np.vstack([np.asarray(b, float) for b in bodies])
    size = float(max(pts.max(axis=0) - pts.min(axis=0)))
    ws = np.asarray(workspace, float)
    span = ws[1] - ws[0] + 2 * float(np.max(np.hypot(pts[:, 0], pts[:, 1])))
    floor = math.sqrt(span[0] * span[1] / MAX_CELLS)

    def work(h, headings, win):  # cells x heading bins of a rung
        side = span if win is None else np.minimum(span, 2 * win * size)
        return float(side[0] * side[1]) / (h * h) * headings

    tried = set()
    rate = 0.0  # seconds per cell and heading bin, the slowest rung so far
    if last is not None:
        tried.add((last.cell, last.headings, None))
        rate = last.seconds / work(last.cell, last.headings, None)
    for per_size, headings, win in ladder:
        h = size / per_size if win is not None else max(size / per_size, floor)
        if (h, headings, win) in tried:
            continue  # the floor's cap made this rung the same as one before
        tried.add((h, headings, win))
        if deadline is not None and time.perf_counter() >= deadline:
            break
        if deadline is not None and time.perf_counter() + rate * work(h, headings, win) \
                >= deadline:
            continue  # it would not end in time (checked only between heading bins, a fine
            # rung at load ran 1.3 s past the deadline); a later, smaller one may
        got = search(bodies, obstacles, workspace, start, goal, tol_position, tol_angle,
                     proof=True, headings=headings, cell=h, deadline=deadline,
                     window=None if win is None else win * size)
        if got.reachable is not None:
            rate = max(rate, got.seconds / work(h, headings, win))
        if got.reachable is False:
            return got
        if got.reachable is True and win is None:
            last = got
    if last is None:
        return Reach(None, True, size / LADDER[0][0], LADDER[0][1], 0.0)
    if sampled and (deadline is None or time.perf_counter() + last.seconds < deadline):
        got = search(bodies, obstacles, workspace, start, goal, tol_position, tol_angle,
                     proof=False, headings=last.headings, cell=last.cell,
                     deadline=deadline)
        if got.reachable is False:
            return got
    return last


LEAD_CELLS_PER_SIZE, LEAD_HEADINGS = 4, 24
"""The lead's grid: floor squares per assembly size, heading bins."""


def lead(bodies, obstacles, workspace, start, goal, tol_position: float, tol_angle: float, *,
         speed_linear: float, speed_angular: float, cell: float | None = None,
         headings: int = LEAD_HEADINGS, margin: float = 0.0, directions=None,
         deadline: float | None = None):
    """A **lead** for the search (issue 22, Syclop's idea on our own grid): the cheapest chain
    of free cells (the sampled variant of :func:`search`, obstacles grown by ``margin``) from
    the start's cell to a cell meeting the goal region, 26-connected with the heading periodic,
    each move costing its travel time (``|dxy| / speed_linear + |dtheta| / speed_angular``);
    Dijkstra on the free cells (``scipy.sparse.csgraph``). With ``directions`` (body-frame
    angles of the translations the assembly can be pushed in) a move is allowed only when its
    direction, seen from the body, is within the grid's resolution of one of them (no turn in
    place: a car-like lead). Returns the cell-centre poses
    ``(n, 3)`` from start to goal, or None (no chain at this resolution, or past ``deadline``).
    Only a guide: nothing is certified or proven by it."""
    from scipy.sparse import coo_matrix  # noqa: PLC0415
    from scipy.sparse.csgraph import dijkstra  # noqa: PLC0415

    ws, fp, rmax, h = _grid(bodies, workspace, cell, LEAD_CELLS_PER_SIZE)
    lo, hi = ws[0], ws[1]
    xs = np.arange(lo[0] + h / 2, hi[0], h)
    ys = np.arange(lo[1] + h / 2, hi[1], h)
    obs = obstacles
    if margin > 0:
        u = obstacles if isinstance(obstacles, shapely.Geometry) else \
            shapely.union_all([shapely.Polygon(o) for o in obstacles])
        obs = u.buffer(margin, quad_segs=2) if not u.is_empty else u
        ws = np.array([ws[0] + margin, ws[1] - margin])
    hw = math.pi / headings
    thetas = -math.pi + hw + 2 * hw * np.arange(headings)
    free = _free(fp, rmax, h, thetas, obs, ws, xs, ys, proof=False, deadline=deadline)
    if free is None:
        return None
    nk, nx, ny = free.shape
    ids = -np.ones(free.shape, np.int64)
    ids[free] = np.arange(int(free.sum()))
    rows, cols, wts = [], [], []
    dirs = None if directions is None else np.asarray(directions, float).ravel()
    slack = math.pi / 8 + hw + math.radians(2)  # 8 grid directions, the heading bin
    for dk in (-1, 0, 1):
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if (di, dj) == (0, 0) and (dk == 0 or dirs is not None):
                    continue  # no turn in place for a pushed assembly
                a = ids[:, max(0, -di):nx - max(0, di), max(0, -dj):ny - max(0, dj)]
                b = np.roll(ids, -dk, axis=0)[:, max(0, di):nx - max(0, -di),
                                              max(0, dj):ny - max(0, -dj)]
                m = (a >= 0) & (b >= 0)
                if dirs is not None:  # the move's direction in the body frame is pushable
                    body = math.atan2(dj, di) - (thetas + dk * hw)
                    err = np.abs((body[:, None] - dirs[None, :] + math.pi) % (2 * math.pi)
                                 - math.pi).min(axis=1)
                    m &= (err <= slack)[:, None, None]
                rows.append(a[m])
                cols.append(b[m])
                wts.append(np.full(int(m.sum()), h * math.hypot(di, dj) / speed_linear
                                   + abs(dk) * 2 * hw / speed_angular + 1e-9))
    if deadline is not None and time.perf_counter() > deadline:
        return None
    n = int(free.sum())
    g = coo_matrix((np.concatenate(wts), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(n, n)).tocsr()

    def index(x, y, th):
        kk = int(((th + math.pi) % (2 * math.pi)) // (2 * hw)) % headings
        return kk, int(min(nx - 1, max(0, (x - lo[0]) // h))), \
            int(min(ny - 1, max(0, (y - lo[1]) // h)))

    s = ids[index(*start)]
    if s < 0:  # the start's cell blocked at this resolution: its free neighbour nearest
        k0, i0, j0 = index(*start)
        near = [ids[(k0 + dk) % nk, i0 + di, j0 + dj] for dk in (-1, 0, 1)
                for di in (-1, 0, 1) for dj in (-1, 0, 1)
                if 0 <= i0 + di < nx and 0 <= j0 + dj < ny]
        near = [c for c in near if c >= 0]
        if not near:
            return None
        s = near[0]
    dist, pred = dijkstra(g, directed=True, indices=int(s), return_predecessors=True)
    g_ = np.asarray(goal, float)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    near_g = np.hypot(X - g_[0], Y - g_[1]) <= max(tol_position, h)
    dth = np.abs((thetas - g_[2] + math.pi) % (2 * math.pi) - math.pi)
    goal_ids = ids[(dth <= tol_angle + hw)[:, None, None] & near_g[None] & free]
    if len(goal_ids) == 0 or not np.isfinite(dist[goal_ids]).any():
        return None
    node = int(goal_ids[np.argmin(dist[goal_ids])])
    chain = []
    while node >= 0:
        chain.append(node)
        node = int(pred[node])
    kk, ii, jj = np.nonzero(free)
    chain = np.array(chain[::-1])
    return np.column_stack([xs[ii[chain]], ys[jj[chain]], thetas[kk[chain]]])
