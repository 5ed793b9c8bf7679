"""Hybrid-A* over certified motion primitives (issue 22, planning v3: the ``lattice`` strategy).

The search of Dolgov et al. 2008 ("Practical search techniques in path planning for
autonomous driving", hybrid A*) on the state lattice idea of Pivtoraiko and Kelly, with the
planner's own certified motions as the only moves:

- **moves**: the primitives of the search (:func:`stable_transport.planners.plan._turns_and_pushes`:
  the full-speed turning generators and the translations of the stable arc, with their
  reverses when the control set allows them), each held for ``STEPS`` propagation steps. Every
  move is swept-checked with the planner's compiled check
  (:func:`stable_transport.planners.fastgeom.motion_free`, the planner's buffer), so the path
  found is valid as it stands and every twist is certified (the same directions the
  certificate checks once each);
- **states**: continuous poses; the closed set and the duplicate test work on cells of
  ``(x, y, heading)`` (``CELL`` assembly sizes, ``HEADINGS`` bins): a cell keeps the cheapest
  pose that reached it, a cell once expanded is closed (hybrid A*'s pruning: a resolution
  limit, not a proof of anything);
- **cost**: travel time (every move lasts the same time); **heuristic**: ``WEIGHT`` times the
  larger of the cost-to-go of a disc inside the footprint (a 2-D Dijkstra over the grid of
  floor cells where that disc is free, :func:`disc_field`, divided by the linear speed) and the
  heading change to the goal over the angular speed (weighted A*: the first path is at most
  ``WEIGHT`` times the lattice's best, shortening then improves it);
- **goal**: a generated pose inside the goal tolerances, or the exact steering word
  (:func:`stable_transport.planners.fastgeom.steer`, the words of
  :class:`stable_transport.planners.steering.Steering`) tried from expanded poses within
  ``CONNECT_RADIUS`` assembly sizes of the goal (Dolgov's analytic expansion: every expansion
  near the goal, every k-th at k eighths of the radius), the period doubled after every
  ``STEER_BACKOFF`` tries (each of them failed: a word that joins ends the search).

The disc field also prunes: a floor cell whose centre the disc cannot reach from the goal is
never entered. The disc (the footprint's largest inscribed circle) is shrunk by half a field
cell's diagonal, so every free position of the disc's centre lies in a cell whose centre is
free for the shrunk disc, and any motion of the footprint keeps it in connected free cells:
the pruning never removes a pose from which the goal pose can be reached (the field starts at
the goal pose's cell only: a goal-region pose cut off from it by a wall thinner than the
tolerance would be pruned; a search heuristic, not a no-plan proof).

The search loop is one compiled kernel (numba, own binary heap with a stable tie-break on the
insertion order: no randomness, the same input gives the same path), run in short chunks so
that the Python side can respect a ``deadline`` (``time.perf_counter``) to a few milliseconds.
The output has the shape the planner builds from an OMPL solution: waypoint poses (start
first) and links ``((twist, duration), ...)``, consecutive moves with the same primitive merged
into one link, the final steering word as the last link.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np
import shapely

from . import fastgeom
from .fastgeom import motion_free, se2_step
from .optimize import FULL_TURN, heading_span, link_time

CELL = 0.25
"""Floor cell of the state lattice, in assembly sizes."""
HEADINGS = 48
"""Heading bins of the state lattice (7.5 degrees)."""
STEPS = 2
"""Propagation steps a move lasts (one step moves no body point more than half a size)."""
WEIGHT = 1.5
"""Weighted A*: the heuristic is multiplied by this (the first path is at most this many times
the lattice's cheapest)."""
FIELD_CELL = 0.125
"""Floor cell of the disc's cost-to-go field, in assembly sizes."""
CONNECT_RADIUS = 6.0
"""Expanded poses within this many assembly sizes of the goal try the exact steering word (at a
distance of k eighths of it, every k-th expansion; less often after ``STEER_BACKOFF`` tries)."""
CONNECT_CHECKS = 8
"""Candidate words collision-checked per steering try (the fastest first)."""
STEER_BACKOFF = 64
"""The steering tries' period doubles after every this many tries (each one failed: a word
that joins ends the search); 0: no backoff. A search that stays near the goal without a word
(a short manoeuvre beside walls) tried one at nearly every expansion, about 0.2 ms each."""
CHUNK_SECONDS = 0.01
"""The kernel runs in chunks of about this many seconds between looks at the clock."""
WINDOWS = 0
"""Heading windows tried when the first path holds a full turn (:func:`windows`; 8 gives
loop-free paths on the bug trap, but 16 % longer than the looped one, and shortening turns them
back into a looped path of the looped one's duration: off)."""
AVOID_WINDOWS = 8
"""Heading windows tried when the path must not make a full turn (``planning.loops: avoid``)."""
MAX_NODES = 4_000_000
"""At most this many search nodes (memory: about 60 bytes each)."""

_CONTINUE, _FOUND, _EMPTY, _FULL = 0, 1, 2, 3


@dataclass(frozen=True)
class LatticeResult:
    """A path (``wps``: poses, start first; ``links``: tuples of ``(twist, duration)``) or
    None, and the search's statistics."""

    wps: list | None
    links: list | None
    status: str
    """'found', 'exhausted' (no path on this lattice), 'unreachable' (the disc's field does not
    join start and goal), 'time', 'budget' or 'memory'."""
    expansions: int
    nodes: int
    checks: int
    """Swept-motion checks of moves (each ``STEPS`` propagation steps)."""
    steer_tries: int
    seconds: float
    first_solution_time: float | None

    @property
    def found(self) -> bool:
        return self.wps is not None


# ---------------------------------------------------------------------------------------------
# the disc's cost-to-go field


@nb.njit(cache=True)
def _heap_push(hf, hs, hi, n, f, s, i):
    """Binary min-heap on (f, s) in arrays; returns the new size."""
    k = n
    hf[k], hs[k], hi[k] = f, s, i
    while k > 0:
        p = (k - 1) >> 1
        if hf[p] < hf[k] or (hf[p] == hf[k] and hs[p] < hs[k]):
            break
        hf[p], hf[k] = hf[k], hf[p]
        hs[p], hs[k] = hs[k], hs[p]
        hi[p], hi[k] = hi[k], hi[p]
        k = p
    return n + 1


@nb.njit(cache=True)
def _heap_pop(hf, hs, hi, n):
    """Remove the top; returns (f, item, new size)."""
    f, item = hf[0], hi[0]
    n -= 1
    hf[0], hs[0], hi[0] = hf[n], hs[n], hi[n]
    k = 0
    while True:
        a, b = 2 * k + 1, 2 * k + 2
        m = k
        if a < n and (hf[a] < hf[m] or (hf[a] == hf[m] and hs[a] < hs[m])):
            m = a
        if b < n and (hf[b] < hf[m] or (hf[b] == hf[m] and hs[b] < hs[m])):
            m = b
        if m == k:
            break
        hf[m], hf[k] = hf[k], hf[m]
        hs[m], hs[k] = hs[k], hs[m]
        hi[m], hi[k] = hi[k], hi[m]
        k = m
    return f, item, n


@nb.njit(cache=True)
def _dijkstra(free, gi, gj, h):
    """Shortest 8-connected path lengths (cell steps h and h sqrt 2) from cell (gi, gj) over
    ``free`` cells; inf where not reached. A diagonal step needs both side cells free."""
    nx, ny = free.shape
    dist = np.full((nx, ny), np.inf)
    if not free[gi, gj]:
        return dist
    cap = 8 * nx * ny + 1
    hf, hs, hi = np.empty(cap), np.empty(cap, np.int64), np.empty(cap, np.int64)
    dist[gi, gj] = 0.0
    n = _heap_push(hf, hs, hi, 0, 0.0, 0, gi * ny + gj)
    seq = 1
    d2 = h * math.sqrt(2.0)
    while n > 0:
        d, c, n = _heap_pop(hf, hs, hi, n)
        i, j = c // ny, c % ny
        if d > dist[i, j]:
            continue
        for di in range(-1, 2):
            for dj in range(-1, 2):
                if di == 0 and dj == 0:
                    continue
                a, b = i + di, j + dj
                if a < 0 or b < 0 or a >= nx or b >= ny or not free[a, b]:
                    continue
                if di != 0 and dj != 0 and not (free[i + di, j] and free[i, j + dj]):
                    continue
                nd = d + (d2 if di != 0 and dj != 0 else h)
                if nd < dist[a, b]:
                    dist[a, b] = nd
                    n = _heap_push(hf, hs, hi, n, nd, seq, a * ny + b)
                    seq += 1
    return dist


@dataclass(frozen=True)
class DiscField:
    """Path length to the goal of the centre of a disc inside the footprint (body point
    ``centre``, radius ``radius``), on floor cells of side ``h`` from ``lo`` (inf: not
    reachable; module docstring)."""

    dist: np.ndarray
    lo: np.ndarray
    h: float
    centre: np.ndarray
    radius: float

    def at(self, pose) -> float:
        """The field at the disc centre's cell for the frame at ``pose``."""
        c, s = math.cos(pose[2]), math.sin(pose[2])
        x = pose[0] + c * self.centre[0] - s * self.centre[1]
        y = pose[1] + s * self.centre[0] + c * self.centre[1]
        i = int((x - self.lo[0]) // self.h)
        j = int((y - self.lo[1]) // self.h)
        nx, ny = self.dist.shape
        if i < 0 or j < 0 or i >= nx or j >= ny:
            return math.inf
        return float(self.dist[i, j])


def disc_field(bodies, grown, inner, goal, size: float) -> DiscField:
    """:class:`DiscField` for the footprint's largest inscribed disc, shrunk by half a cell's
    diagonal (module docstring), over the floor ``inner`` off the ``grown`` obstacles (the
    planner's: :attr:`World.grown`, :attr:`World.inner`)."""
    fp = shapely.union_all([shapely.Polygon(b) for b in bodies])
    circle = shapely.maximum_inscribed_circle(fp, tolerance=size * 1e-3)
    centre = np.asarray(circle.coords[0], float)
    r_in = float(circle.length)
    h = FIELD_CELL * size
    r = max(0.0, r_in - h * math.sqrt(0.5)) * (1 - 1e-9)
    lo, hi = np.asarray(inner, float)
    nx, ny = max(1, int(math.ceil((hi[0] - lo[0]) / h))), max(1, int(math.ceil((hi[1] - lo[1])
                                                                                / h)))
    xs = lo[0] + h * (np.arange(nx) + 0.5)
    ys = lo[1] + h * (np.arange(ny) + 0.5)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    free = (X - r >= lo[0]) & (X + r <= hi[0]) & (Y - r >= lo[1]) & (Y + r <= hi[1])
    if not grown.is_empty:
        blocked = grown.buffer(r, quad_segs=8) if r > 0 else grown
        shapely.prepare(blocked)
        free &= ~shapely.intersects_xy(blocked, X, Y)
    g = np.asarray(goal, float)
    c, s = math.cos(g[2]), math.sin(g[2])
    gx = g[0] + c * centre[0] - s * centre[1]
    gy = g[1] + s * centre[0] + c * centre[1]
    gi = min(nx - 1, max(0, int((gx - lo[0]) // h)))
    gj = min(ny - 1, max(0, int((gy - lo[1]) // h)))
    dist = _dijkstra(free, gi, gj, h)
    return DiscField(dist=dist, lo=lo, h=h, centre=centre, radius=r)


# ---------------------------------------------------------------------------------------------
# the search kernel


@nb.njit(cache=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True)
def _cell(x, y, th, lo_x, lo_y, cell, nx, ny, nk, wlo, whi):
    """Flat cell index, -1 off the floor; headings wrap round when ``wlo >= whi``, else the
    unwrapped heading must lie in ``[wlo, whi)`` (a window: no full turn fits in it)."""
    i = int((x - lo_x) // cell)
    j = int((y - lo_y) // cell)
    if i < 0 or j < 0 or i >= nx or j >= ny:
        return -1
    if wlo < whi:
        if th < wlo or th >= whi:
            return -1
        k = min(nk - 1, int((th - wlo) / (whi - wlo) * nk))
    else:
        k = int((_wrap(th) + math.pi) / (2.0 * math.pi) * nk) % nk
    return (k * nx + i) * ny + j


@nb.njit(cache=True)
def _heuristic(x, y, th, field, f_lo_x, f_lo_y, f_h, cx, cy, goal, v, om, gw):
    """Cost-to-go estimate (s): max(disc field / v, heading change / om); inf off the field's
    reach. ``gw``: the goal heading to turn to (unwrapped, a window's), or nan (any turn)."""
    c, s = math.cos(th), math.sin(th)
    px = x + c * cx - s * cy
    py = y + s * cx + c * cy
    i = int((px - f_lo_x) // f_h)
    j = int((py - f_lo_y) // f_h)
    if i < 0 or j < 0 or i >= field.shape[0] or j >= field.shape[1]:
        return math.inf
    d = field[i, j]
    if d == math.inf:
        return math.inf
    turn = abs(_wrap(goal[2] - th)) if math.isnan(gw) else abs(gw - th)
    return max(d / v, turn / om)


@nb.njit(cache=True)
def _search(g, b2, prims, T, lat, field, fgeo, goal, tols, steer_args, turns, pushes, poly,
            basis, reverse, dt, node_pose, node_g, node_parent, node_prim, cell_best,
            cell_closed, hf, hs, hi, counters, max_expansions, word):
    """Run up to ``max_expansions`` expansions. ``lat`` = (lo_x, lo_y, cell, nx, ny, nk,
    weight, connect_radius, window lo, window hi, window's goal heading, steering backoff),
    ``fgeo`` = (lo_x, lo_y, h, centre_x, centre_y), ``tols`` = (tol_position, tol_angle),
    ``steer_args`` = (ell, v, om, checks, tol). ``counters`` = [nodes, heap size, seq,
    expansions, checks, steer tries, found node, word length] (persistent between calls).
    Returns a status code."""
    lo_x, lo_y, cell = lat[0], lat[1], lat[2]
    nx, ny, nk = int(lat[3]), int(lat[4]), int(lat[5])
    weight, rc = lat[6], lat[7]
    wlo, whi, gw = lat[8], lat[9], lat[10]
    backoff = int(lat[11])
    ell, v, om, s_checks, s_tol = steer_args[0], steer_args[1], steer_args[2], \
        int(steer_args[3]), steer_args[4]
    n_nodes, n_heap, seq = counters[0], counters[1], counters[2]
    cap = node_g.shape[0]
    p0 = np.empty(3)
    done = 0
    status = 0
    while done < max_expansions:
        if n_heap == 0:
            status = 2
            break
        f, u, n_heap = _heap_pop(hf, hs, hi, n_heap)
        x, y, th = node_pose[u, 0], node_pose[u, 1], node_pose[u, 2]
        cu = _cell(x, y, th, lo_x, lo_y, cell, nx, ny, nk, wlo, whi)
        if cell_closed[cu]:
            continue
        if node_g[u] > cell_best[cu]:
            continue  # a cheaper pose of this cell is queued
        cell_closed[cu] = 1
        done += 1
        counters[3] += 1
        # analytic expansion: the exact steering word to the goal
        dg = math.hypot(x - goal[0], y - goal[1])
        # Dolgov's schedule: every expansion near the goal, every k-th at k eighths of the
        # radius; the period doubles after every ``backoff`` tries (each failed: a found
        # word ends the search)
        period = max(1, int(8.0 * dg / rc))
        if backoff > 0:
            period <<= min(40, counters[5] // backoff)
        if dg <= rc and counters[3] % period == 0:
            counters[5] += 1
            p0[0], p0[1], p0[2] = x, y, th
            k, segs = fastgeom.steer(g, b2, turns, pushes, poly, basis, ell, reverse, v, om,
                                     dt, p0, goal, math.inf, s_checks, s_tol)
            inside = k > 0
            if k > 0 and wlo < whi:  # the word's headings stay in the window
                a = th
                for r in range(k):
                    a += segs[r, 2] * segs[r, 3]
                    if a < wlo or a >= whi:
                        inside = False
            if inside:
                for r in range(k):
                    for c in range(4):
                        word[r, c] = segs[r, c]
                counters[6] = u
                counters[7] = k
                status = 1
                break
        gu = node_g[u]
        for m in range(prims.shape[0]):
            vx, vy, w = prims[m, 0], prims[m, 1], prims[m, 2]
            nxp, nyp, nth = se2_step(x, y, th, vx, vy, w, T)
            cn = _cell(nxp, nyp, nth, lo_x, lo_y, cell, nx, ny, nk, wlo, whi)
            if cn < 0 or cell_closed[cn]:
                continue
            gn = gu + T
            if gn >= cell_best[cn] - 1e-12:
                continue
            hn = _heuristic(nxp, nyp, nth, field, fgeo[0], fgeo[1], fgeo[2], fgeo[3], fgeo[4],
                            goal, v, om, gw)
            if hn == math.inf:
                continue
            counters[4] += 1
            if not motion_free(g, b2, x, y, th, vx, vy, w, T):
                continue
            if n_nodes >= cap:
                status = 3
                break
            node_pose[n_nodes, 0], node_pose[n_nodes, 1], node_pose[n_nodes, 2] = nxp, nyp, nth
            node_g[n_nodes] = gn
            node_parent[n_nodes] = u
            node_prim[n_nodes] = m
            cell_best[cn] = gn
            if (math.hypot(nxp - goal[0], nyp - goal[1]) <= tols[0]
                    and abs(_wrap(nth - goal[2])) <= tols[1]):
                counters[6] = n_nodes
                counters[7] = 0
                n_nodes += 1
                status = 1
                break
            n_heap = _heap_push(hf, hs, hi, n_heap, gn + weight * hn, seq, n_nodes)
            seq += 1
            n_nodes += 1
        if status != 0:
            break
    counters[0], counters[1], counters[2] = n_nodes, n_heap, seq
    return status


_FRESH: list = []


def fresh_cache() -> bool:
    """Make numba's on-disk copy of :func:`_search` current; True when it was flushed.

    numba keys a cached kernel by its own source file only, but :func:`_search` compiles the
    collision and steering kernels of :mod:`.fastgeom` into itself: after an edit or a
    checkout that changes ``fastgeom.py`` alone, the cached search would run the old
    collision code on the new packed geometry (seen here: a changed packed layout gave a
    search of 140 nodes where the current code needs 15,614). A stamp of both sources
    (SHA-256) is kept beside numba's cache; when it differs, the search's cache is flushed
    and compiled again. Once per process."""
    if _FRESH:
        return False
    import hashlib  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    _FRESH.append(True)
    digest = hashlib.sha256(b"".join(Path(f).read_bytes()
                                     for f in (fastgeom.__file__, __file__))).hexdigest()
    try:
        cache = _search._cache
        stamp = Path(cache._cache_path) / "lattice._search.sources"
        if stamp.is_file() and stamp.read_text() == digest:
            return False
        cache.flush()
        stamp.write_text(digest)
        return True
    except (AttributeError, OSError):  # numba's internals moved, or no cache: compile anyway
        return False


def warm_up() -> None:
    """Compile or load the kernels (numba's on-disk cache, :func:`fresh_cache`) before a timed
    search."""
    from .collision import World  # noqa: PLC0415

    fresh_cache()

    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    world = World(np.array([[-5.0, -5.0], [5.0, 5.0]]), (sq + 2.0,), (sq - 0.5,), 0.02)
    prims = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.5], [1.0, 0.0, -0.5]])
    search(world, prims, prims[1:], prims[:1], np.array([[-1.0, -1.0], [1.0, 1.0]]),
           np.eye(3), 1.0, False, 1.0, 1.0, step=0.5, dt=0.05, start=(-3.0, -3.0, 0.0),
           goal=(3.0, -3.0, 0.0), tol_position=0.2, tol_angle=0.2, size=1.0)


# ---------------------------------------------------------------------------------------------
# the Python side


class Search:
    """A hybrid-A* search from ``start`` to the goal region (module docstring) that can be
    continued: each :meth:`run` goes on from where the last one stopped (the open list, the
    closed cells and the counters are kept), so a search stopped by a deadline loses none of
    its work. ``prims`` (P, 3): the moves' twists; ``turns``, ``pushes``, ``poly``, ``basis``,
    ``ell``, ``reverse``: the steering words' twists and the control set's chart
    (:class:`Steering`'s kernel arguments); ``step``: the propagation step (s), ``dt`` the time
    grid; ``window``: ``(lo, hi)``, the unwrapped heading is kept in ``[lo, hi)``
    (``hi - lo < 2 pi``: no full turn), else headings wrap round. ``connect=False``: no
    steering words to the goal (the backward search, :func:`backward`, whose moves are the
    reversed primitives). The kernel's order of expansion does not depend on where the runs
    stop: a search run on in several calls under one step budget ends as one call would."""

    def __init__(self, world, prims, turns, pushes, poly, basis, ell: float, reverse: bool,
                 v: float, om: float, *, step: float, dt: float, start, goal,
                 tol_position: float, tol_angle: float, size: float, weight: float = WEIGHT,
                 cell: float = CELL, headings: int = HEADINGS, steps: int = STEPS,
                 field: DiscField | None = None, window: tuple | None = None,
                 connect: bool = True):
        fresh_cache()
        self.t0 = time.perf_counter()
        prims = np.array(prims, float, order="C").reshape(-1, 3)
        start, goal = np.array(start, float), np.array(goal, float)
        self.n_prims, self.steps = len(prims), int(steps)
        T = steps * step
        self.T, self.prims = float(T), prims
        self.done: LatticeResult | None = None
        self.chunk = 64
        if field is None:
            field = disc_field(world.bodies, world.grown, world.inner, goal, size)
        self.counters = np.zeros(8, np.int64)
        if not math.isfinite(field.at(start)):
            self.done = self._result("unreachable")
            return
        lo, hi = world.inner
        h = cell * size
        nx, ny = int(math.ceil((hi[0] - lo[0]) / h)), int(math.ceil((hi[1] - lo[1]) / h))
        nk = int(headings)
        wlo, whi, gw = 0.0, 0.0, math.nan
        if window is not None:
            wlo, whi = float(window[0]), float(window[1])
            nk = max(1, int(math.ceil(headings * (whi - wlo) / (2 * math.pi) - 1e-9)))
            gw = min(whi, max(wlo, wlo + (goal[2] - wlo) % (2 * math.pi)))
        ncell = nk * nx * ny
        cap = int(min(MAX_NODES, max(1024, ncell)))
        self.node_pose = node_pose = np.empty((cap, 3))
        node_g = np.empty(cap)
        self.node_parent = node_parent = np.empty(cap, np.int64)
        self.node_prim = node_prim = np.empty(cap, np.int32)
        cell_best = np.full(ncell, np.inf)
        cell_closed = np.zeros(ncell, np.uint8)
        hf, hs, hi_ = np.empty(cap), np.empty(cap, np.int64), np.empty(cap, np.int64)
        node_pose[0] = start
        node_g[0], node_parent[0], node_prim[0] = 0.0, -1, -1
        lat = np.array([lo[0], lo[1], h, nx, ny, nk, weight,
                        CONNECT_RADIUS * size if connect else -1.0, wlo, whi, gw,
                        STEER_BACKOFF], float)
        fgeo = np.array([field.lo[0], field.lo[1], field.h, field.centre[0], field.centre[1]])
        tols = np.array([tol_position, tol_angle], float)
        scale = 1.0 + 2.0 * float(max(np.max(np.abs(goal[:2])), np.max(np.abs(hi))))
        steer_args = np.array([ell, v, om, CONNECT_CHECKS, 1e-6 * scale], float)
        counters = self.counters
        hstart = _heuristic(start[0], start[1], start[2], field.dist, *fgeo, goal, v, om, gw)
        cs0 = _cell(start[0], start[1], start[2], lo[0], lo[1], h, nx, ny, nk, wlo, whi)
        if cs0 < 0:
            self.done = self._result("unreachable")
            return
        cell_best[cs0] = 0.0
        counters[1] = _heap_push(hf, hs, hi_, 0, weight * hstart, 0, 0)
        counters[0], counters[2] = 1, 1
        self.word = np.zeros((3, 4))
        turns = np.array(turns, float, order="C").reshape(-1, 3)
        pushes = np.array(pushes, float, order="C").reshape(-1, 3)
        poly = np.array(poly, float, order="C")
        basis = np.array(basis, float, order="C")
        self.args = (world.packed, 2 * world.buffer, prims, float(T), lat, field.dist, fgeo,
                     goal, tols, steer_args, turns, pushes, poly, basis, bool(reverse),
                     float(dt), node_pose, node_g, node_parent, node_prim, cell_best,
                     cell_closed, hf, hs, hi_, counters)

    def _result(self, status, wps=None, links=None) -> LatticeResult:
        c = self.counters
        return LatticeResult(wps=wps, links=links, status=status, expansions=int(c[3]),
                             nodes=int(c[0]), checks=int(c[4]), steer_tries=int(c[5]),
                             seconds=time.perf_counter() - self.t0,
                             first_solution_time=(time.perf_counter() - self.t0) if wps
                             else None)

    @property
    def open(self) -> bool:
        """True while a later :meth:`run` can still end otherwise (the last one was stopped
        by its deadline or its step budget)."""
        return self.done is None

    def run(self, deadline: float | None = None,
            max_steps: int | None = None) -> LatticeResult:
        """Go on until a path is found, the open list is empty ('exhausted'), the node cap is
        reached ('memory'), ``deadline`` (``perf_counter`` time) passes ('time') or the search
        has made ``max_steps`` propagation steps in all ('budget': each move check counts
        ``steps``). Times count from the search's creation; an ended search returns its end
        again."""
        if self.done is not None:
            return self.done
        counters, steps, n_prims = self.counters, self.steps, self.n_prims
        while True:
            if deadline is not None and time.perf_counter() >= deadline:
                return self._result("time")
            n = self.chunk
            if max_steps is not None:
                # an expansion checks at most every primitive: start none that could overrun
                n = min(n, (max_steps - int(counters[4]) * steps) // (steps * n_prims))
                if n <= 0:
                    return self._result("budget")
            t_c = time.perf_counter()
            status = _search(*self.args, n, self.word)
            el = time.perf_counter() - t_c
            if deadline is None or el <= 0:
                self.chunk = min(self.chunk * 2, 1 << 16)
            else:  # chunks of about CHUNK_SECONDS, never past the deadline by much
                self.chunk = int(max(8, min(self.chunk * 4, self.chunk * CHUNK_SECONDS / el)))
            if status == _FOUND:
                break
            if status == _EMPTY:
                self.done = self._result("exhausted")
                return self.done
            if status == _FULL:
                self.done = self._result("memory")
                return self.done
        wps, links = _trace(self.node_pose, self.node_parent, self.node_prim, self.prims,
                            self.T, int(counters[6]), self.word[: int(counters[7])])
        self.done = self._result("found", wps, links)
        return self.done


def search(world, prims, turns, pushes, poly, basis, ell: float, reverse: bool, v: float,
           om: float, *, deadline: float | None = None, max_steps: int | None = None,
           **kw) -> LatticeResult:
    """One :class:`Search` run to its end, ``deadline`` or ``max_steps`` (its arguments)."""
    return Search(world, prims, turns, pushes, poly, basis, ell, reverse, v, om,
                  **kw).run(deadline, max_steps)


def goal_seeds(goal, tol_position: float, tol_angle: float) -> np.ndarray:
    """Poses of the goal region a backward search starts from: the goal, its heading turned by
    the angle tolerance either way, and its position moved by the position tolerance (less a
    part in a thousand) along the four diagonals: (7, 3)."""
    g = np.asarray(goal, float)
    r = 0.999 * tol_position / math.sqrt(2.0)
    a = 0.999 * tol_angle
    out = [g, g + (0.0, 0.0, a), g - (0.0, 0.0, a)]
    out += [g + (sx * r, sy * r, 0.0) for sx in (-1, 1) for sy in (-1, 1)]
    return np.array(out)


@dataclass(frozen=True)
class Backward:
    """What :func:`backward` found: ``status`` ('exhausted', 'found', 'time', 'budget',
    'memory', 'no free seed', 'unreachable': a seed the start's disc field does not reach), the
    lattice ``poses`` its searches reached, and with 'found' the
    search (``path``) whose moves, run backwards from a goal seed, reached the start's
    tolerance region (:func:`forward_of`). ``search``: the search to go on with
    (``backward(..., resume=search)``) when the clock or the budget stopped it, else None."""

    status: str
    poses: int
    path: LatticeResult | None = None
    search: BackwardSearch | None = None


class BackwardSearch:
    """The searches of :func:`backward`, one per free goal seed in turn, that can be
    continued: each :meth:`run` goes on where the last one stopped (the seed's open
    :class:`Search` and the seeds still to search are kept), so the backward search can take
    turns with the forward one (:meth:`.strategies.Lattice._backward_turns`) and lose none of its
    work. Under a step budget it ends as one run would (each seed's search does)."""

    def __init__(self, cs, world, turns, pushes, *, step: float, dt: float, start, goal,
                 tol_position: float, tol_angle: float, size: float, cell: float = CELL,
                 headings: int = HEADINGS, steps: int = STEPS):
        self.seeds = [p for p in goal_seeds(goal, tol_position, tol_angle)
                      if world.pose_free(*p)]
        self.done: Backward | None = None if self.seeds else Backward("no free seed", 0)
        self.steps = int(steps)
        if self.done is not None:
            return
        world_, fam, *rest = _search_args(cs, world, turns, pushes)
        self._make = lambda p, field: Search(
            world_, -fam, *rest, step=step, dt=dt, start=p, goal=start,
            tol_position=tol_position, tol_angle=tol_angle, size=size, cell=cell,
            headings=headings, steps=steps, field=field, connect=False)
        self.field = None  # towards the start, made at the first run (it is the costly part)
        self._field_of = world, start, size  # the disc field towards the start, made late
        self.k, self.current, self.total, self.spent = 0, None, 0, 0

    @property
    def open(self) -> bool:
        """True while a later :meth:`run` can still end otherwise."""
        return self.done is None

    def run(self, deadline: float | None = None, max_steps: int | None = None) -> Backward:
        """Go on until a seed's search reaches the start's region ('found'), every seed's
        search is exhausted ('exhausted'), one runs out of nodes ('memory'), ``deadline``
        passes ('time') or ``max_steps`` propagation steps are made in all ('budget')."""
        if self.done is not None:
            return self.done
        if self.field is None:
            world, start, size = self._field_of
            self.field = disc_field(world.bodies, world.grown, world.inner, start, size)
        while self.k < len(self.seeds):
            if self.current is None:
                self.current = self._make(self.seeds[self.k], self.field)
            left = None if max_steps is None else max_steps - self.spent
            r = self.current.run(deadline, None if left is None else max(0, left))
            if r.status in ("time", "budget"):
                return Backward(r.status, self.total + r.nodes, None, self)
            self.total += r.nodes
            self.spent += r.checks * self.steps
            self.current = None
            self.k += 1
            if r.status != "exhausted":
                self.done = Backward(r.status, self.total, r if r.found else None)
                return self.done
        self.done = Backward("exhausted", self.total)
        return self.done


def backward(cs, world, turns, pushes, *, step: float, dt: float, start, goal,
             tol_position: float, tol_angle: float, size: float, deadline: float | None = None,
             max_steps: int | None = None, cell: float = CELL, headings: int = HEADINGS,
             steps: int = STEPS, resume: BackwardSearch | None = None) -> Backward:
    """Which lattice poses can reach the goal region? The search of :func:`search` on the
    moves of :func:`solve_round`, run backwards in time: from each free pose of
    :func:`goal_seeds`, with the moves reversed (a move and its reverse sweep the same region,
    so the collision checks are the same) and no steering words, towards the start's tolerance
    region. Status 'exhausted' when every seed's search ended with its open list empty (the
    lattice poses from which the goal region can be entered number ``poses``, the start not
    among them: a resolution-limited no); 'found' when a seed's search reached the start's
    region (its path, turned forwards by :func:`forward_of`, is a plan once a steering word
    joins the exact start to it); else no claim, and :attr:`Backward.search` goes on with
    ``resume`` (made with the same arguments; ``max_steps`` then counts its earlier steps
    too)."""
    if resume is None:
        resume = BackwardSearch(cs, world, turns, pushes, step=step, dt=dt, start=start,
                                goal=goal, tol_position=tol_position, tol_angle=tol_angle,
                                size=size, cell=cell, headings=headings, steps=steps)
    return resume.run(deadline, max_steps)


def forward_of(path: LatticeResult, start, steer, size: float) -> tuple[list, list] | None:
    """The plan a backward search found (:func:`backward`), forwards in time: its poses in
    reverse order, each move run forwards (the reversed primitive negated: the same motion
    the other way, over the same swept region), from the pose near the start to the goal seed;
    then the exact ``start`` joined by the fastest free steering word (``steer(p, q)``:
    :meth:`.steering.Steering.steer`) to the pose of that path within ``CONNECT_RADIUS``
    sizes that makes the whole plan fastest. ``(waypoints, links)`` as :func:`search` gives
    them, or None when no word joins."""
    wps = [np.asarray(p, float) for p in path.wps][::-1]
    links = [tuple((tuple(-float(c) for c in tw), float(d)) for tw, d in reversed(lk))
             for lk in path.links][::-1]
    s = np.asarray(start, float)
    after = np.concatenate([np.cumsum([link_time(lk) for lk in links][::-1])[::-1],
                            [0.0]])  # the path's time from each waypoint on
    best = None
    for k, q in enumerate(wps):
        if math.hypot(*(q[:2] - s[:2])) > CONNECT_RADIUS * size:
            continue
        if best is not None and after[k] >= best[0]:
            continue  # the path from here alone is no faster than the best plan
        word = steer(s, q, max_time=math.inf if best is None else best[0] - after[k])
        if word:  # (None: no free word; an empty word would be a link without a motion)
            total = link_time(word) + after[k]
            if best is None or total < best[0]:
                best = (total, k, word)
    if best is None:
        return None
    _, k, word = best
    return [s, *wps[k:]], [tuple(word), *links[k:]]


def _trace(node_pose, node_parent, node_prim, prims, T, end, word):
    """Waypoints and links from the root to node ``end`` (runs of one primitive merged), then
    the steering word (rows ``(vx, vy, w, duration)``) as the last link."""
    chain = []
    u = end
    while u >= 0:
        chain.append(u)
        u = int(node_parent[u])
    chain.reverse()
    wps = [np.array(node_pose[chain[0]])]
    links = []
    i = 1
    while i < len(chain):
        m = int(node_prim[chain[i]])
        j = i
        while j + 1 < len(chain) and int(node_prim[chain[j + 1]]) == m:
            j += 1
        links.append(((tuple(map(float, prims[m])), (j - i + 1) * T),))
        wps.append(np.array(node_pose[chain[j]]))
        i = j + 1
    if len(word):
        from .kinematics import se2_exp  # noqa: PLC0415

        lk = tuple(((float(r[0]), float(r[1]), float(r[2])), float(r[3])) for r in word)
        p = wps[-1]
        for tw, t in lk:
            p = se2_exp(p, tw, t)[0]
        links.append(lk)
        wps.append(np.asarray(p, float))
    return wps, links


@dataclass(frozen=True)
class RoundSolution:
    """A lattice search in the shape of :class:`stable_transport.planners.ompl_adapter.Solution`
    as ``_plan``'s round loop reads it, plus the path itself (``wps``, ``links``)."""

    found: bool
    status: str
    stopped_by: str
    propagations: int
    first_solution_time: float | None
    graph_states: int
    graph_motions: int
    wps: list | None
    links: list | None
    result: LatticeResult
    t_start: float = 0.0
    """``perf_counter`` time the search started."""
    binding: str = "lattice (hybrid A*, numba)"
    closest: float = math.inf
    segments: tuple = ()
    states: tuple = ()
    link: tuple = ()
    search: Search | None = None
    """The first search, to go on with (:meth:`Search.run`) when it was stopped by the clock
    or the budget (else None)."""


def solve_round(cs, world, turns, pushes, *, step: float, dt: float, start, goal,
                tol_position: float, tol_angle: float, size: float, deadline: float,
                max_steps: int | None = None, weight: float = WEIGHT, cell: float = CELL,
                headings: int = HEADINGS, steps: int = STEPS,
                avoid_loops: bool = False, resume: Search | None = None) -> RoundSolution:
    """One lattice search for the planner's round loop (``plan --planner lattice``): the moves
    are the search's primitives (``turns`` and ``pushes``, with their reverses when the control
    set allows them), the steering words those of :class:`Steering` on the same twists;
    ``weight``, ``cell``, ``headings`` and ``steps`` as in :class:`Search`. A path with a full
    turn is searched again in heading windows: ``WINDOWS`` of them, ``AVOID_WINDOWS`` with
    ``avoid_loops`` (``planning.loops: avoid``). ``resume``: an earlier round's open search
    (:attr:`RoundSolution.search`, made with the same arguments) goes on instead of a new one
    (``max_steps`` then counts its earlier steps too); its times count from its start, the
    propagation steps are this call's."""
    args = _search_args(cs, world, turns, pushes)
    kw = dict(step=step, dt=dt, start=start, goal=goal, tol_position=tol_position,
              tol_angle=tol_angle, size=size, weight=weight, cell=cell, headings=headings,
              steps=steps)
    field = None
    if resume is None:
        field = disc_field(world.bodies, world.grown, world.inner, goal, size)
        resume = Search(*args, **kw, field=field)
    before = int(resume.counters[4])
    r = resume.run(deadline, max_steps)
    t_start = resume.t0
    first = r.first_solution_time
    work = r.checks
    if r.found and heading_span(start[2], r.links) >= FULL_TURN:
        # a full turn: search again with the heading held in windows narrower than a turn
        best = None
        if field is None:
            field = disc_field(world.bodies, world.grown, world.inner, goal, size)
        for win in windows(float(start[2]), float(goal[2]),
                           AVOID_WINDOWS if avoid_loops else None):
            left = None if max_steps is None else max_steps - work * steps
            if (left is not None and left <= 0) or time.perf_counter() >= deadline:
                break
            rw = search(*args, **kw, deadline=deadline, max_steps=left, field=field,
                        window=win)
            work += rw.checks
            if rw.found and (best is None or _cost(rw.links) < _cost(best.links) - 1e-9):
                best = rw
        if best is not None:
            r = dataclasses.replace(best, checks=work, first_solution_time=first)
        else:
            r = dataclasses.replace(r, checks=work)
    stopped = {"found": "done", "time": "lattice time", "budget": "lattice budget"}.get(
        r.status, r.status)
    return RoundSolution(found=r.found, status="found" if r.found else f"lattice {r.status}",
                         stopped_by=stopped, propagations=(r.checks - before) * steps,
                         first_solution_time=first, graph_states=r.nodes,
                         graph_motions=max(0, r.nodes - 1), wps=r.wps, links=r.links, result=r,
                         t_start=t_start, search=resume if resume.open else None)


def _search_args(cs, world, turns, pushes) -> tuple:
    """:func:`search`'s positional arguments for the control set ``cs``: the world, the moves
    (the search's primitives, :func:`stable_transport.planners.plan.primitives`) and the
    steering words' twists and chart."""
    from .plan import primitives  # noqa: PLC0415  (the search's family: one definition)

    return (world, np.asarray(primitives(cs, turns, pushes), float), turns, pushes,
            cs.polygon, cs.basis, float(cs.length_scale), bool(cs.reverse),
            float(cs.speed_linear), float(cs.speed_angular))


def _cost(links) -> float:
    return float(sum(t for lk in links for _, t in lk))



def windows(theta0: float, theta_goal: float, n: int | None = None) -> list:
    """``n`` unwrapped heading windows ``[lo, hi)`` of width a full turn less two lattice bins,
    each holding the start heading at least a bin inside, the one whose goal heading needs the
    least net turn first (a path inside a window never makes a full turn)."""
    n = WINDOWS if n is None else n
    b = 2 * math.pi / HEADINGS
    width = 2 * math.pi - 2 * b
    out = []
    for k in range(n):
        a = b + k * (width - 2 * b) / max(1, n - 1)
        lo = theta0 - a
        gw = lo + (theta_goal - lo) % (2 * math.pi)
        out.append((abs(gw - theta0) if gw < lo + width else math.inf, k, (lo, lo + width)))
    return [w for _, _, w in sorted(out)]
