"""Compiled scalar kernels for the planner's inner loop (numba ``njit``, ``cache=True``).

The planner's hot calls (one swept-motion check per propagation step, a few hundred per
steering call) work on 1-20 poses of one outline polygon against a handful of obstacles, where
numpy's and shapely's per-call overhead dominated (220-420 us a call). These kernels do the same
tests as scalar loops over a packed geometry array (:func:`pack_world`), built once per query,
with a uniform grid over the workspace box that lists the obstacles near each cell (a query
tests the obstacles of the cells its bounding box meets, each once: the answers of a scan over
every obstacle, in fewer tests):

- :func:`pose_hits`: the outline moved to a pose leaves the shrunk workspace box or intersects a
  grown obstacle polygon (closed sets: touching counts), i.e. ``not World.poses_free`` of the
  shapely reference; polygons intersect iff two edges meet or a vertex of one lies inside the
  other;
- :func:`flood_reaches`: the no-plan proof's connectivity in a window about the goal, a
  depth-first search from the goal's free cells that stops at the window's border;
- :func:`motion_free`: the swept motion of
:meth:`stable_transport.planners.collision.World.motion_free`:
  the disk fast path (every body point stays within ``radius + |v| t`` of the start position of
  the origin), else the poses at ``t = k duration / n``, ``k = 1..n``, with the same sub-step
  count ``n``.

The only documented difference from the shapely reference is on the conservative side: a hole
in a grown obstacle (possible only for an obstacle that nearly encloses a pocket) is filled.
``tests/test_planning_fastgeom.py`` replays thousands of random queries against shapely.
Compilation happens once per machine (numba's on-disk cache); :func:`warm_up` compiles or
loads the kernels before a timed search starts.
"""

from __future__ import annotations

import math
import time

import numba as nb
import numpy as np

# packed layout: header [n_bodies, n_obstacles, radius, lo_x, lo_y, hi_x, hi_y, max_vertices,
# grid_at, grid_x0, grid_y0, grid_cell, grid_nx, grid_ny], body table (n_bodies * 2: start,
# count), obstacle table (n_obstacles * 6: start, count, bbox), the vertices (x, y pairs) of
# the bodies and of the obstacles, then (at grid_at; 0: no grid) the grid's cell offsets
# (nx * ny + 1, row-major) and the obstacles listed in each cell
HEADER = 14
GRID_CELL = 1.0
"""Side of the obstacles' grid (:func:`pack_world`), in radii of the moving outline: a pose's
outline or a motion's disk meets the obstacles of a few cells only."""
GRID_MAX = 512
"""At most this many grid cells along each side (the cell grows on a large map)."""


def pack_world(outlines, obstacles, lo, hi, radius: float, grid: bool = True) -> np.ndarray:
    """One float64 array holding the moving outlines (each (k, 2)), obstacle polygons and the
    workspace box ``lo``-``hi`` (module docstring), with (``grid``) a uniform grid over the box
    listing in each cell the obstacles whose bounding box meets it: the kernels test only the
    obstacles of the cells a query's bounding box meets, each once (in the cell of the lower
    left corner of its box's overlap with the query's), so their answers are those of the
    scan over every obstacle (``grid=False``), in fewer tests."""
    outlines = [np.asarray(o, float).reshape(-1, 2) for o in outlines]
    obstacles = [np.asarray(o, float).reshape(-1, 2) for o in obstacles]
    nb_, no = len(outlines), len(obstacles)
    btab, otab = np.zeros((nb_, 2)), np.zeros((no, 6))
    verts = []
    start = HEADER + 2 * nb_ + 6 * no
    for i, o in enumerate(outlines):
        btab[i] = [start, len(o)]
        start += 2 * len(o)
        verts.append(o.reshape(-1))
    for i, o in enumerate(obstacles):
        otab[i] = [start, len(o), *o.min(axis=0), *o.max(axis=0)]
        start += 2 * len(o)
        verts.append(o.reshape(-1))
    kmax = max([len(o) for o in outlines + obstacles] + [1])
    gh, gnx, gny, cells = 1.0, 1, 1, np.zeros(0)
    if grid and no and radius > 0:
        span = max(float(hi[0] - lo[0]), float(hi[1] - lo[1]), 0.0)
        gh = max(GRID_CELL * float(radius), span / GRID_MAX)
        gnx = max(1, min(GRID_MAX, math.ceil((hi[0] - lo[0]) / gh)))
        gny = max(1, min(GRID_MAX, math.ceil((hi[1] - lo[1]) / gh)))
        per = [[] for _ in range(gnx * gny)]
        for k in range(no):
            i0, i1 = _cell_of(otab[k, 2], lo[0], gh, gnx), _cell_of(otab[k, 4], lo[0], gh, gnx)
            j0, j1 = _cell_of(otab[k, 3], lo[1], gh, gny), _cell_of(otab[k, 5], lo[1], gh, gny)
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    per[j * gnx + i].append(k)
        offsets = np.concatenate([[0], np.cumsum([len(c) for c in per])])
        cells = np.concatenate([offsets, [k for c in per for k in c]]).astype(float)
    at = start if len(cells) else 0
    head = np.array([nb_, no, radius, lo[0], lo[1], hi[0], hi[1], kmax, at, lo[0], lo[1], gh,
                     gnx, gny], float)
    return np.concatenate([head, btab.reshape(-1), otab.reshape(-1), *verts, cells])


@nb.njit(cache=True)
def _cell_of(v, v0, h, n):
    """The grid column (row) of coordinate ``v``: ``floor((v - v0) / h)`` held in
    ``[0, n)`` (the same in :func:`pack_world` and the kernels, so the lists agree)."""
    f = (v - v0) / h
    if not f >= 0.0:  # (also NaN)
        return 0
    if f >= n:
        return n - 1
    return min(n - 1, int(math.floor(f)))


@nb.njit(cache=True)
def _orient(ax, ay, bx, by, cx, cy):
    v = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    return 1 if v > 0 else (-1 if v < 0 else 0)


@nb.njit(cache=True)
def _on_seg(ax, ay, bx, by, px, py):
    return min(ax, bx) <= px <= max(ax, bx) and min(ay, by) <= py <= max(ay, by)


@nb.njit(cache=True)
def segments_meet(ax, ay, bx, by, cx, cy, dx, dy):
    """Closed segments ab and cd share a point (orientation test, collinear cases included)."""
    o1 = _orient(ax, ay, bx, by, cx, cy)
    o2 = _orient(ax, ay, bx, by, dx, dy)
    o3 = _orient(cx, cy, dx, dy, ax, ay)
    o4 = _orient(cx, cy, dx, dy, bx, by)
    if o1 != o2 and o3 != o4:
        return True
    if o1 == 0 and _on_seg(ax, ay, bx, by, cx, cy):
        return True
    if o2 == 0 and _on_seg(ax, ay, bx, by, dx, dy):
        return True
    if o3 == 0 and _on_seg(cx, cy, dx, dy, ax, ay):
        return True
    return o4 == 0 and _on_seg(cx, cy, dx, dy, bx, by)


@nb.njit(cache=True)
def _inside(px, py, xs, ys, n):
    """Crossing-number point-in-polygon (boundary points are caught by the edge tests)."""
    c = False
    j = n - 1
    for i in range(n):
        if (ys[i] > py) != (ys[j] > py):
            xc = xs[j] + (py - ys[j]) * (xs[i] - xs[j]) / (ys[i] - ys[j])
            if px < xc:
                c = not c
        j = i
    return c


@nb.njit(cache=True)
def _body_meets(g, t, xs, ys, n, oxs, oys):
    """The placed outline ``xs, ys`` (``n`` vertices) meets the obstacle of table row ``t``
    (closed sets), their bounding boxes known to meet."""
    so, nv = int(g[t]), int(g[t + 1])
    for j in range(nv):
        oxs[j], oys[j] = g[so + 2 * j], g[so + 2 * j + 1]
    for i in range(n):
        i2 = i + 1 if i + 1 < n else 0
        for j in range(nv):
            j2 = j + 1 if j + 1 < nv else 0
            if segments_meet(xs[i], ys[i], xs[i2], ys[i2], oxs[j], oys[j], oxs[j2], oys[j2]):
                return True
    # no edges meet: one polygon holds the other, or they are apart
    return _inside(xs[0], ys[0], oxs, oys, nv) or _inside(oxs[0], oys[0], xs, ys, n)


@nb.njit(cache=True)
def _hits_body(g, b, x, y, c, s, xs, ys, oxs, oys):
    """Body b (its row in the body table) at pose (x, y, angle with cos c, sin s)."""
    st, n = int(g[HEADER + 2 * b]), int(g[HEADER + 2 * b + 1])
    lo_x, lo_y, hi_x, hi_y = g[3], g[4], g[5], g[6]
    mnx, mny, mxx, mxy = math.inf, math.inf, -math.inf, -math.inf
    for i in range(n):
        bx, by = g[st + 2 * i], g[st + 2 * i + 1]
        px, py = x + c * bx - s * by, y + s * bx + c * by
        if px < lo_x or px > hi_x or py < lo_y or py > hi_y:
            return True
        xs[i], ys[i] = px, py
        mnx, mxx = min(mnx, px), max(mxx, px)
        mny, mxy = min(mny, py), max(mxy, py)
    tab = HEADER + 2 * int(g[0])
    at = int(g[8])
    if at == 0:  # no grid: every obstacle
        for k in range(int(g[1])):
            t = tab + 6 * k
            if g[t + 2] > mxx or g[t + 4] < mnx or g[t + 3] > mxy or g[t + 5] < mny:
                continue  # bounding boxes apart
            if _body_meets(g, t, xs, ys, n, oxs, oys):
                return True
        return False
    x0, y0, h, nx, ny = g[9], g[10], g[11], int(g[12]), int(g[13])
    i0, i1 = _cell_of(mnx, x0, h, nx), _cell_of(mxx, x0, h, nx)
    j0, j1 = _cell_of(mny, y0, h, ny), _cell_of(mxy, y0, h, ny)
    lists = at + nx * ny + 1
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            cell = j * nx + i
            for q in range(int(g[at + cell]), int(g[at + cell + 1])):
                t = tab + 6 * int(g[lists + q])
                if g[t + 2] > mxx or g[t + 4] < mnx or g[t + 3] > mxy or g[t + 5] < mny:
                    continue  # bounding boxes apart
                if _cell_of(max(g[t + 2], mnx), x0, h, nx) != i or \
                        _cell_of(max(g[t + 3], mny), y0, h, ny) != j:
                    continue  # tested in another cell of this query
                if _body_meets(g, t, xs, ys, n, oxs, oys):
                    return True
    return False


@nb.njit(cache=True)
def _hits(g, x, y, th, xs, ys, oxs, oys):
    c, s = math.cos(th), math.sin(th)
    for b in range(int(g[0])):
        if _hits_body(g, b, x, y, c, s, xs, ys, oxs, oys):
            return True
    return False


@nb.njit(cache=True)
def pose_hits(g, x, y, th):
    """The bodies at pose (x, y, th) leave the box or meet an obstacle (module docstring)."""
    k = int(g[7])
    xs, ys, oxs, oys = np.empty(k), np.empty(k), np.empty(k), np.empty(k)
    return _hits(g, x, y, th, xs, ys, oxs, oys)


@nb.njit(cache=True)
def _dist_to_poly(px, py, g, t):
    st, nv = int(g[t]), int(g[t + 1])
    best = math.inf
    c = False
    j = nv - 1
    for i in range(nv):
        ax, ay = g[st + 2 * j], g[st + 2 * j + 1]
        bx, by = g[st + 2 * i], g[st + 2 * i + 1]
        ex, ey = bx - ax, by - ay
        ll = ex * ex + ey * ey
        u = 0.0 if ll == 0 else max(0.0, min(1.0, ((px - ax) * ex + (py - ay) * ey) / ll))
        dx, dy = ax + u * ex - px, ay + u * ey - py
        best = min(best, math.sqrt(dx * dx + dy * dy))
        if (by > py) != (ay > py):
            if px < ax + (py - ay) * (bx - ax) / (by - ay):
                c = not c
        j = i
    return 0.0 if c else best


@nb.njit(cache=True)
def sc(phi):
    """``S = sin(phi) / phi`` and ``C = (1 - cos phi) / phi`` of the SE(2) exponential, stable
    near 0: C as ``2 sin^2(phi / 2) / phi``, which does not cancel (the numpy twin is
    `stable_transport.se2.sc`)."""
    if abs(phi) < 1e-9:
        return 1.0 - phi * phi / 6.0, phi / 2.0
    h = math.sin(0.5 * phi)
    return math.sin(phi) / phi, 2.0 * h * h / phi


@nb.njit(cache=True)
def se2_step(x, y, th, vx, vy, w, t):
    """Pose after holding the body twist (vx, vy, w) for time t (closed-form exponential)."""
    phi = w * t
    s, c = sc(phi)
    dx = t * (s * vx - c * vy)
    dy = t * (c * vx + s * vy)
    ct, st = math.cos(th), math.sin(th)
    return x + ct * dx - st * dy, y + st * dx + ct * dy, th + phi


@nb.njit(cache=True)
def _disk_meets(g, t, x, y, reach):
    """The disk of radius ``reach`` about (x, y) meets the obstacle of table row ``t``."""
    bx = max(g[t + 2] - x, 0.0, x - g[t + 4])
    by = max(g[t + 3] - y, 0.0, y - g[t + 5])
    if bx * bx + by * by > reach * reach:
        return False
    return _dist_to_poly(x, y, g, t) <= reach


@nb.njit(cache=True)
def _disk_clear(g, x, y, reach):
    """The disk of radius ``reach`` about (x, y) lies in the box and off every obstacle."""
    if not (x - reach >= g[3] and x + reach <= g[5] and y - reach >= g[4]
            and y + reach <= g[6]):
        return False
    tab = HEADER + 2 * int(g[0])
    at = int(g[8])
    if at == 0:  # no grid: every obstacle
        for k in range(int(g[1])):
            if _disk_meets(g, tab + 6 * k, x, y, reach):
                return False
        return True
    # the grid's walk as in _hits_body, written out: a shared generator or cursor function
    # made the longest lattice search (bugtrap_no_plan, 2.1 s) 16-17 % slower
    x0, y0, h, nx, ny = g[9], g[10], g[11], int(g[12]), int(g[13])
    qx0, qy0 = x - reach, y - reach
    i0, i1 = _cell_of(qx0, x0, h, nx), _cell_of(x + reach, x0, h, nx)
    j0, j1 = _cell_of(qy0, y0, h, ny), _cell_of(y + reach, y0, h, ny)
    lists = at + nx * ny + 1
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            cell = j * nx + i
            for q in range(int(g[at + cell]), int(g[at + cell + 1])):
                t = tab + 6 * int(g[lists + q])
                if g[t + 2] > x + reach or g[t + 4] < qx0 or g[t + 3] > y + reach or \
                        g[t + 5] < qy0:
                    continue  # bounding boxes apart
                if _cell_of(max(g[t + 2], qx0), x0, h, nx) != i or \
                        _cell_of(max(g[t + 3], qy0), y0, h, ny) != j:
                    continue  # tested in another cell of this query
                if _disk_meets(g, t, x, y, reach):
                    return False
    return True


CHUNK = 8
"""Sub-steps covered by one swept-disk test before single poses are checked."""


@nb.njit(cache=True)
def motion_free(g, buffer2, x, y, th, vx, vy, w, duration):
    """The swept motion from (x, y, th) under (vx, vy, w) for ``duration`` is free;
    ``buffer2`` is the largest point displacement between checked poses (2 * buffer).

    The poses at ``t_i = i duration / n`` (``i = 1..n``, ``n`` sub-steps) are checked; a run of
    up to ``CHUNK`` of them is skipped when the disk of radius ``radius + |v| (t_end - t_start)``
    about the origin's position at the run's start is clear (every body point stays in it), and
    the whole motion passes at once when that disk is clear for all of it. The skips never
    change the answer: they pass only poses that would pass.
    """
    radius = g[2]
    v = math.sqrt(vx * vx + vy * vy)
    if _disk_clear(g, x, y, radius + v * duration):
        return True
    speed = v + abs(w) * radius
    n = 1 if speed == 0 else max(1, int(math.ceil(duration / (buffer2 / speed))))
    k = int(g[7])
    xs, ys, oxs, oys = np.empty(k), np.empty(k), np.empty(k), np.empty(k)
    i = 1
    while i <= n:
        m = min(CHUNK, n - i + 1)
        if m > 1:
            px, py, pt = se2_step(x, y, th, vx, vy, w, duration * (i - 1) / n)
            if _disk_clear(g, px, py, radius + v * duration * m / n):
                i += m
                continue
        for j in range(i, i + m):
            px, py, pt = se2_step(x, y, th, vx, vy, w, duration * j / n)
            if _hits(g, px, py, pt, xs, ys, oxs, oys):
                return False
        i += m
    return True


@nb.njit(cache=True)
def propagate(g, buffer2, x, y, th, vx, vy, w, duration):
    """One propagation step: the end pose and whether its swept motion is free."""
    nx, ny, nth = se2_step(x, y, th, vx, vy, w, duration)
    return nx, ny, nth, motion_free(g, buffer2, x, y, th, vx, vy, w, duration)


_WARM: list = []


@nb.njit(cache=True)
def flood_reaches(free, seeds, sk, si, sj, open_border, cap):
    """Depth-first search over the free cells ``free`` (nk, nx, ny) of the no-plan proof
    (:mod:`stable_transport.planners.reachability`), 26-connected with the heading axis 0
    periodic, from the free cells ``seeds`` (flat indices: the goal's): 1 once it reaches the
    start cell ``(sk, si, sj)`` (``sk < 0``: none) or, with ``open_border``, a cell on the
    floor's border; 0 when the seeds' components are used up without either (not connected);
    -1 past ``cap`` cells (no answer: the caller labels the whole grid instead)."""
    nk, nx, ny = free.shape
    if len(seeds) > cap:
        return -1
    seen = np.zeros(nk * nx * ny, np.bool_)
    stack = np.empty(cap, np.int64)
    top = len(seeds)
    stack[:top] = seeds
    seen[seeds] = True
    count = top
    while top > 0:
        top -= 1
        idx = stack[top]
        k = idx // (nx * ny)
        i = (idx // ny) % nx
        j = idx % ny
        if k == sk and i == si and j == sj:
            return 1
        if open_border and (i == 0 or j == 0 or i == nx - 1 or j == ny - 1):
            return 1
        for dk in (-1, 0, 1):
            kk = (k + dk) % nk
            for di in (-1, 0, 1):
                ii = i + di
                if ii < 0 or ii >= nx:
                    continue
                for dj in (-1, 0, 1):
                    jj = j + dj
                    n = (kk * nx + ii) * ny + jj
                    if jj < 0 or jj >= ny or seen[n] or not free[kk, ii, jj]:
                        continue
                    if count >= cap:
                        return -1
                    seen[n] = True
                    stack[top] = n
                    top += 1
                    count += 1
    return 0


def compiled_now() -> bool:
    """True when this process compiled a kernel instead of loading it from numba's cache."""
    return any(getattr(f, "stats", None) is not None and f.stats.cache_misses
               for f in (motion_free, steer, gate_stage, propagate, pose_hits))


def _cached(kernel) -> bool:
    """Whether numba's on-disk cache holds a compiled copy of ``kernel`` for this source (its
    index exists and matches the source file; numba's own loader, read before the call)."""
    try:
        return bool(kernel._cache._cache_file._load_index())
    except Exception:  # noqa: BLE001 - numba internals moved: assume it compiles
        return False


def warm_up() -> float:
    """Compile (first run on a machine: about 12 s of CPU) or load (about 0.3 s) the kernels;
    returns the seconds it took. Before compiling, and after each kernel compiled, a one-line
    note goes to the command line (``stable_transport.cache`` notes; the ``stable_transport``
    logger too), so a first run does not sit silent."""
    if _WARM:
        return 0.0
    import logging  # noqa: PLC0415

    from stable_transport.cache import _note  # noqa: PLC0415

    t0 = time.perf_counter()
    g = pack_world([np.array([[0.0, 0], [1, 0], [1, 1]])], [np.array([[5.0, 5], [6, 5], [6, 6]])],
                   (-10.0, -10.0), (10.0, 10.0), 1.5)
    turns = np.array([[1.0, -1.0, 0.5], [1.0, 1.0, -0.5]])
    pushes = np.array([[1.0, 0.0, 0.0], [0.7, 0.7, 0.0]])
    poly = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    x = np.array([0.0, 1.0])
    calls = [
        (segments_meet, lambda: segments_meet(0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0)),
        (pose_hits, lambda: pose_hits(g, 0.0, 0.0, 0.0)),
        (motion_free, lambda: motion_free(g, 0.1, 0.0, 0.0, 0.0, 1.0, 0.0, 0.1, 2.0)),
        (propagate, lambda: propagate(g, 0.1, 0.0, 0.0, 0.0, 1.0, 0.0, 0.1, 2.0)),
        (steer, lambda: steer(g, 0.1, turns, pushes, poly, np.eye(3), 1.0, False, 1.0, 1.0,
                              0.05, np.array([0.0, 0.0, 0.0]), np.array([2.0, 1.0, 0.5]),
                              math.inf, 4, 1e-6)),
        (gate_stage, lambda: gate_stage(x, x, x, x, x, x, x, 0.1, 0.1, 0.1, 1.0, 1.0)),
        (flood_reaches, lambda: flood_reaches(np.ones((2, 2, 2), np.bool_),
                                              np.array([0], np.int64), -1, 0, 0, True, 8)),
    ]
    pending = [k for k, _ in calls if not _cached(k)]
    log = logging.getLogger("stable_transport")

    def say(message: str) -> None:
        _note(message)
        log.info(message)

    if pending:
        say(f"compiling {len(pending)} planning kernels with numba (first run on this machine "
            "or after an update: about 12 s of CPU, once, longer on a busy machine; later "
            "runs load them from numba's cache)")
    done = 0
    for kernel, call in calls:
        t = time.perf_counter()
        call()
        if kernel in pending:
            done += 1
            say(f"planning kernel {done}/{len(pending)} compiled: "
                f"{getattr(kernel, '__name__', 'kernel')} ({time.perf_counter() - t:.1f} s)")
    _WARM.append(True)
    return time.perf_counter() - t0


# --- steering words (planners.steering): every candidate in one compiled pass ------------------

TAU = 2.0 * math.pi


@nb.njit(cache=True)
def _quant(t, dt):
    return math.ceil(t / dt - 1e-9) * dt if t > 1e-9 else 0.0


@nb.njit(cache=True)
def _in_cone(poly, basis, ell, reverse, vx, vy, w, tol):
    """Membership of one twist in the certified cone (ControlSet.contains, scalar)."""
    for sgn in (1.0, -1.0):
        if sgn < 0 and not reverse:
            break
        s0, s1, s2 = sgn * vx, sgn * vy, sgn * ell * w
        n = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        z = s0 * basis[0, 0] + s1 * basis[0, 1] + s2 * basis[0, 2]
        if not z > tol * n:
            continue
        a = (s0 * basis[1, 0] + s1 * basis[1, 1] + s2 * basis[1, 2]) / z
        b = (s0 * basis[2, 0] + s1 * basis[2, 1] + s2 * basis[2, 2]) / z
        k = poly.shape[0]
        inside = True
        for i in range(k):
            x0, y0 = poly[i, 0], poly[i, 1]
            j = i + 1 if i + 1 < k else 0
            ex, ey = poly[j, 0] - x0, poly[j, 1] - y0
            if ex * (b - y0) - ey * (a - x0) < -tol * math.sqrt(ex * ex + ey * ey):
                inside = False
                break
        if inside:
            return True
    return False


@nb.njit(cache=True)
def word_candidates(turns, pushes, p0, pg, dt, max_time):
    """Every solvable word from pose p0 to pose pg (module planners.steering): rounded totals
    (C,) and the words (C, 3, 4) as rows (vx, vy, w, exact duration)."""
    A, J = turns.shape[0], pushes.shape[0]
    cap = 2 * A * J * A + J * A * J
    tot = np.empty(cap)
    words = np.zeros((cap, 3, 4))
    c0, s0 = math.cos(p0[2]), math.sin(p0[2])
    cg, sg = math.cos(pg[2]), math.sin(pg[2])
    qx, qy, wa = np.empty(A), np.empty(A), np.empty(A)
    for i in range(A):
        wa[i] = turns[i, 2]
        qx[i], qy[i] = -turns[i, 1] / wa[i], turns[i, 0] / wa[i]
    ux, uy, sp = np.empty(J), np.empty(J), np.empty(J)
    for j in range(J):
        sp[j] = math.sqrt(pushes[j, 0] ** 2 + pushes[j, 1] ** 2)
        ux[j], uy[j] = pushes[j, 0] / sp[j], pushes[j, 1] / sp[j]
    n = 0
    # turn - push - turn
    for i in range(A):
        q1x, q1y = p0[0] + c0 * qx[i] - s0 * qy[i], p0[1] + s0 * qx[i] + c0 * qy[i]
        sg1 = 1.0 if wa[i] > 0 else -1.0
        for k in range(A):
            q2x, q2y = pg[0] + cg * qx[k] - sg * qy[k], pg[1] + sg * qx[k] + cg * qy[k]
            dx, dy = q2x - q1x, q2y - q1y
            ex, ey = qx[k] - qx[i], qy[k] - qy[i]
            dd, ee = dx * dx + dy * dy, ex * ex + ey * ey
            angd = math.atan2(dy, dx)
            sg2 = 1.0 if wa[k] > 0 else -1.0
            for j in range(J):
                b = ex * ux[j] + ey * uy[j]
                disc = b * b - ee + dd
                if disc < 0:
                    continue
                sq = math.sqrt(disc)
                for root in range(2):
                    L = -b + sq if root == 0 else -b - sq
                    if L < 0 or (root == 1 and sq == 0):
                        continue
                    vx, vy = ex + L * ux[j], ey + L * uy[j]
                    h = angd - math.atan2(vy, vx)
                    t1 = ((sg1 * (h - p0[2])) % TAU) / abs(wa[i])
                    tp = L / sp[j]
                    t2 = ((sg2 * (pg[2] - h)) % TAU) / abs(wa[k])
                    total = _quant(t1, dt) + _quant(tp, dt) + _quant(t2, dt)
                    if total >= max_time:
                        continue
                    tot[n] = total
                    for r in range(3):
                        words[n, 0, r] = turns[i, r]
                        words[n, 1, r] = pushes[j, r]
                        words[n, 2, r] = turns[k, r]
                    words[n, 0, 3], words[n, 1, 3], words[n, 2, 3] = t1, tp, t2
                    n += 1
    # push - turn - push
    rx0, ry0 = pg[0] - p0[0], pg[1] - p0[1]
    for i in range(A):
        sg1 = 1.0 if wa[i] > 0 else -1.0
        tt = ((sg1 * (pg[2] - p0[2])) % TAU) / abs(wa[i])
        rx = rx0 - (c0 * qx[i] - s0 * qy[i]) + (cg * qx[i] - sg * qy[i])
        ry = ry0 - (s0 * qx[i] + c0 * qy[i]) + (sg * qx[i] + cg * qy[i])
        for j1 in range(J):
            ax, ay = c0 * ux[j1] - s0 * uy[j1], s0 * ux[j1] + c0 * uy[j1]
            for j2 in range(J):
                cx, cy = cg * ux[j2] - sg * uy[j2], sg * ux[j2] + cg * uy[j2]
                det = ax * cy - ay * cx
                if abs(det) <= 1e-9:
                    continue
                L1 = (rx * cy - ry * cx) / det
                L2 = (ax * ry - ay * rx) / det
                if L1 < 0 or L2 < 0:
                    continue
                t1, t2 = L1 / sp[j1], L2 / sp[j2]
                total = _quant(t1, dt) + _quant(tt, dt) + _quant(t2, dt)
                if total >= max_time:
                    continue
                tot[n] = total
                for r in range(3):
                    words[n, 0, r] = pushes[j1, r]
                    words[n, 1, r] = turns[i, r]
                    words[n, 2, r] = pushes[j2, r]
                words[n, 0, 3], words[n, 1, 3], words[n, 2, 3] = t1, tt, t2
                n += 1
    return tot[:n], words[:n]


@nb.njit(cache=True)
def steer(g, buffer2, turns, pushes, poly, basis, ell, reverse, vmax, wmax, dt, p0, pg,
          max_time, max_checks, tol):
    """The fastest collision-free word from p0 to pg shorter than ``max_time``, on the time
    grid: ``(k, segs)`` with segs[:k] rows (vx, vy, w, duration); k = 0 when none is found.
    Candidates: :func:`word_candidates` and the one-twist word ``log(p0^-1 pg)`` when the cone
    holds it (``poly``, ``basis``, ``ell``, ``reverse``: the ControlSet's chart)."""
    tot, words = word_candidates(turns, pushes, p0, pg, dt, max_time)
    out = np.zeros((3, 4))
    # the one-twist word
    c0, s0 = math.cos(p0[2]), math.sin(p0[2])
    dxw, dyw = pg[0] - p0[0], pg[1] - p0[1]
    dx, dy = c0 * dxw + s0 * dyw, -s0 * dxw + c0 * dyw
    phi = (pg[2] - p0[2] + math.pi) % TAU - math.pi
    a, b = sc(phi)
    kk = a * a + b * b
    xv, yv = (a * dx + b * dy) / kk, (-b * dx + a * dy) / kk
    best1 = math.inf
    if (xv != 0 or yv != 0 or phi != 0) and _in_cone(poly, basis, ell, reverse, xv, yv, phi,
                                                     1e-9):
        lin, ang = math.sqrt(xv * xv + yv * yv), abs(phi)
        kf = min(vmax / lin if lin > 0 else math.inf, wmax / ang if ang > 0 else math.inf)
        t = 1.0 / kf
        best1 = _quant(t, dt)
        if best1 < max_time:
            tq = best1
            f = kf * (t / tq)
            if motion_free(g, buffer2, p0[0], p0[1], p0[2], xv * f, yv * f, phi * f, tq):
                out[0, 0], out[0, 1], out[0, 2], out[0, 3] = xv * f, yv * f, phi * f, tq
                # a faster multi-segment word may still exist: keep looking below best1
                max_time = best1
                tot_ok = tot < best1
                if not np.any(tot_ok):
                    return 1, out
            else:
                best1 = math.inf
        else:
            best1 = math.inf
    order = np.argsort(tot)
    seg = np.zeros((3, 4))
    checks = 0
    for idx in order:
        if tot[idx] >= max_time or checks >= max_checks:
            break
        checks += 1
        x, y, th = p0[0], p0[1], p0[2]
        ok = True
        m = 0
        for r in range(3):
            t = words[idx, r, 3]
            if t <= 1e-9:
                continue
            tq = math.ceil(t / dt - 1e-9) * dt
            f = t / tq
            vx, vy, w = words[idx, r, 0] * f, words[idx, r, 1] * f, words[idx, r, 2] * f
            if not motion_free(g, buffer2, x, y, th, vx, vy, w, tq):
                ok = False
                break
            x, y, th = se2_step(x, y, th, vx, vy, w, tq)
            seg[m, 0], seg[m, 1], seg[m, 2], seg[m, 3] = vx, vy, w, tq
            m += 1
        if not ok or m == 0:
            continue
        dth = (th - pg[2] + math.pi) % TAU - math.pi
        if math.hypot(x - pg[0], y - pg[1]) <= tol and abs(dth) <= 1e-7:
            return m, seg
    if best1 < math.inf:
        return 1, out
    return 0, out


@nb.njit(cache=True)
def gate_stage(cost, xa, ya, ta, xb, yb, tb, gap_x, gap_y, hw, v, w):
    """One stage of the gate bound's dynamic programming (planners.bounds.gate_bound):
    ``out[b] = min_a cost[a] + max(dist(a, b) / v, turn(a, b) / w)`` with the cell distance
    less ``gap_x``/``gap_y`` per axis and the heading gap less ``2 hw`` (cells' half widths)."""
    nb_ = xb.shape[0]
    out = np.full(nb_, np.inf)
    order = np.argsort(cost)
    for b in range(nb_):
        best = np.inf
        for a in order:
            ca = cost[a]
            if ca >= best:
                break  # the rest cost at least as much
            dx = max(0.0, abs(xb[b] - xa[a]) - gap_x)
            dy = max(0.0, abs(yb[b] - ya[a]) - gap_y)
            d = math.sqrt(dx * dx + dy * dy) / v
            dt = abs((tb[b] - ta[a] + math.pi) % TAU - math.pi)
            t = max(0.0, dt - 2 * hw) / w
            c = ca + (d if d > t else t)
            if c < best:
                best = c
        out[b] = best
    return out
