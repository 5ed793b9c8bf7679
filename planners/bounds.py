"""A proven lower bound on the duration of any plan for a query (issue 8).

Every plan moves the assembly frame's origin along a floor path whose speed is at most
``speed.linear`` and turns the frame at most at ``speed.angular``; so the duration ``T`` of any
plan, whatever its control set, satisfies

    T >= max( (G - tol_position) / speed_linear,  (|dtheta| - tol_angle) / speed_angular )

with ``G`` the length of the shortest obstacle-avoiding path of the origin from the start to the
goal position and ``dtheta`` the heading change (wrapped to [-pi, pi]).

The footprint tightens ``G``: when the disk of radius ``r`` about the origin lies inside the
bodies (pusher and parts) at every heading, the origin keeps a distance ``r`` from every
obstacle, so ``G`` is a shortest path around the obstacles grown by ``r``. The grown obstacles are
shapely buffers whose vertices lie on the circle, so they sit inside the exact Minkowski sums, and
the blocked-segment test uses them shrunk by a relative 1e-9: both err on the short side, so ``G``
never exceeds the true shortest length. When the origin lies outside the bodies (at distance
``d``), the obstacles are shrunk by ``d`` instead. ``G`` is found on the reduced visibility graph
of the grown obstacles' vertices (exact for polygonal obstacles) with Dijkstra (scipy): a shortest
path bends only at convex obstacle corners and meets each along a line that supports the
obstacle there, so only such pairs are tested for visibility (on the intel-lab map, 1,277
vertices, 0.17 s instead of 3.4-5.9 s; the test suite checks it against every pair). The goal
tolerance is subtracted only where the goal disk is clear of the grown obstacles (then every
point of it is within ``tol_position`` of the goal along a free straight line); otherwise the
straight-line distance minus the tolerance is used.

The workspace walls count (issue 22): every body lies inside the workspace rectangle, so with
``r > 0`` the origin stays in the rectangle shrunk by ``r`` (with ``r < 0`` in the rectangle grown
by ``|r|``); the outside of that rectangle is one more obstacle (a frame), merged with the
obstacles that touch it, so a path cannot run round an obstacle through the wall.

Cost bounded by the map (issue 22): the visibility graph keeps at most ``MAX_NODES`` vertices.
On a larger map only the obstacle pieces nearest the straight start-goal segment are kept (in
that order, the frame first, until the budget): a subset of the obstacles can only shorten the
shortest path, so the bound stays proven, only less tight. The gate bound looks at most at
``MAX_GATE_LINES`` candidate lines per axis (the widest obstacles across the axis) and only at the
obstacles a gate's footprint can reach.

Gates (the footprint and the heading together, :func:`gate_bound`): a line ``x = c`` with the
start's and the goal's origin on either side is crossed by the origin, and the first crossings
of lines ``c1 < c2 < ...`` come in that order. At a crossing the whole footprint must be free, so
the crossing pose ``(c, y, theta)`` lies in the free cells of the gate (cells of ``y`` and
``theta``; a cell is dropped only when the footprint at its centre meets an obstacle eroded by
the farthest any body point moves within the cell, so every pose of a dropped cell collides).
Between consecutive crossings the origin travels at least the straight distance between the
cells and turns at least the angular gap between them, so each leg lasts at least
``max(distance / v, turn / w)``; the least sum over free cells (dynamic programming over the
gates) bounds the duration. Gates run along the obstacles' centre lines, in ``x`` and,
separately, in ``y`` (only lines the end pose must have crossed, tolerance included); the larger
bound counts; the ``MAX_GATES`` most restrictive lines of each axis are used.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from .kinematics import wrap_angle

QUAD_SEGS = 8
"""Segments per quarter circle of the gate cells' eroded obstacles."""
PATH_QUAD_SEGS = 2
"""Segments per quarter circle of the grown obstacles of the origin's shortest path (their
vertices lie on the circle: inside the exact Minkowski sum, whatever the count)."""


GATE_HEADINGS = 36
"""Heading cells per gate (10 degrees)."""
GATE_CELLS = 8
"""Position cells per assembly size along a gate (``MAX_GATE_CELLS`` at most)."""
MAX_GATE_CELLS = 60
"""At most this many position cells along a gate (coarser cells on large floors)."""
MAX_GATES = 3
"""Gate lines per axis: the obstacles' centre lines with the fewest free cells (any subset of
the gates gives a valid bound)."""
MAX_GATE_LINES = 8
"""Candidate gate lines per axis examined (the centre lines of the obstacles widest across the
axis): bounds the gate bound's work on maps with many obstacles."""
MAX_NODES = 2700
"""At most this many vertices in the visibility graph (module docstring: nearest pieces
first); the last of ``NODE_BUDGETS``."""
NODE_BUDGETS = (100, 300, 900, 2700)
"""Under a deadline the visibility graph is built for these vertex budgets in turn, while time
remains (each result a proven bound; the largest completed one counts)."""
CHUNK = 4000
"""Segments tested per call between looks at the clock."""
ROW_BLOCK = 256
"""Rows of the reduced visibility graph's supporting-line test computed at a time (memory)."""


@dataclass(frozen=True)
class LowerBound:
    """``duration`` (s) and its parts: the origin's shortest path ``path_length`` (its time
    ``(path_length - tol) / v``), the heading term, and the inscribed radius used."""

    duration: float
    path_length: float
    path_time: float
    heading_time: float
    inscribed_radius: float
    waypoints: np.ndarray  # (k, 2): the origin's shortest path, start to goal
    gate_time: float = 0.0
    """The gate bound (footprint and heading at obstacle crossings); 0 when none applies."""
    free_time: float = 0.0
    """The free-space certificate bound (:mod:`.free_bound`: what turning costs, obstacles
    aside); 0 when none was computed."""
    route_time: float = 0.0
    """The route-heading certificate bound (:mod:`.route_bound`: the shortest path and the
    heading it needs at its ends, together); 0 when none was computed."""

    def ratio(self, duration: float) -> float:
        """``duration / lower bound`` (inf when the bound is 0 and the duration is not)."""
        if self.duration > 0:
            return float(duration) / self.duration
        return 1.0 if duration <= 0 else math.inf


def inscribed_radius(bodies) -> float:
    """Signed radius about the origin: the largest disk about the origin inside the union of
    ``bodies`` (> 0), or minus the origin's distance to the union when outside it (<= 0)."""
    union = shapely.union_all([shapely.Polygon(b) for b in bodies])
    o = shapely.Point(0.0, 0.0)
    if union.covers(o):
        return float(union.boundary.distance(o))
    return -float(union.distance(o))


def shortest_path(obstacles, start, goal, max_nodes: int = MAX_NODES, deadline=None
                  ) -> tuple[float, np.ndarray] | None:
    """Length and vertices of the shortest path from ``start`` to ``goal`` (2-D points) that
    avoids the interiors of ``obstacles`` (shapely geometry): a visibility graph of at most
    ``max_nodes`` vertices (the pieces nearest the segment ``start``-``goal`` when there are
    more: a lower bound on the true length then). None when the clock passes ``deadline``
    (``time.perf_counter()``) before the graph is complete."""
    s, g = np.asarray(start, float)[:2], np.asarray(goal, float)[:2]
    if obstacles.is_empty or np.all(s == g):
        return float(np.hypot(*(g - s))), np.array([s, g])
    polys = list(getattr(obstacles, "geoms", [obstacles]))
    counts = [sum(len(r.coords) - 1 for r in (p.exterior, *p.interiors)) for p in polys]
    if sum(counts) + 2 > max_nodes:  # nearest pieces first (a subset: still a lower bound)
        seg = shapely.LineString([s, g]) if np.any(s != g) else shapely.Point(s)
        dist = shapely.distance(np.array(polys, dtype=object), seg)
        keep, used = [], 2
        for k in np.argsort(dist, kind="stable"):
            if used + counts[k] > max_nodes:
                continue
            keep.append(polys[k])
            used += counts[k]
        polys = keep  # disjoint pieces of one union: their collection is their union
        obstacles = shapely.MultiPolygon(polys) if polys else shapely.Polygon()
        if obstacles.is_empty:
            return float(np.hypot(*(g - s))), np.array([s, g])
    got = _reduced_graph(polys, obstacles, s, g, deadline)
    if got is None:
        return None
    nodes, _, _, _, graph, _ = got
    dist, pred = dijkstra(graph, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        return math.inf, np.array([s])
    path, k = [1], 1
    while k != 0:
        k = int(pred[k])
        path.append(k)
    return float(dist[1]), nodes[path[::-1]]


def visibility_graph(obstacles, start, goal, deadline=None, exact: bool = False):
    """The reduced visibility graph of :func:`shortest_path` over all of ``obstacles``:
    ``(nodes, prev, succ, corner, graph, blocker)`` (nodes: start, goal, then the ring vertices;
    ``graph`` a sparse matrix of edge lengths; ``blocker`` the prepared obstacles shrunk by a
    relative 1e-9 that the segments were tested against), or None past ``deadline``.
    ``exact``: a segment is an edge exactly when it misses the obstacles' interior
    (:func:`clear_of`), not their shrunk copy."""
    s, g = np.asarray(start, float)[:2], np.asarray(goal, float)[:2]
    polys = [p for p in getattr(obstacles, "geoms", [obstacles]) if not p.is_empty]
    return _reduced_graph(polys, obstacles, s, g, deadline, exact)


def clear_of(obstacles, blocker, segs) -> np.ndarray:
    """Which segments miss the interior of ``obstacles`` (exact predicates, GEOS relate): the
    quick test against ``blocker`` (the obstacles shrunk by a relative 1e-9, so inside their
    interior) settles every segment it finds blocked, the exact one the rest."""
    out = ~shapely.intersects(blocker, segs)
    if out.any():
        out[out] = ~shapely.relate_pattern(obstacles, segs[out], "T********")
    return out


def _reduced_graph(polys, obstacles, s, g, deadline, exact: bool = False):
    nodes, prev, succ, corner = _ring_nodes(polys, s, g)
    scale = float(np.max(np.abs(nodes))) + 1.0
    blocker = obstacles.buffer(-1e-9 * scale)
    shapely.prepare(blocker)
    n = len(nodes)
    # the reduced visibility graph: a shortest path bends only at convex obstacle corners,
    # and leaves and enters each along a line that supports the obstacle there
    tangent = _supporting(nodes, prev, succ)
    tangent &= tangent.T
    tangent &= corner[:, None] & corner[None, :]
    i, j = np.nonzero(np.triu(tangent, 1))
    free = np.ones(len(i), bool)
    if not blocker.is_empty:
        for a in range(0, len(i), CHUNK):
            if deadline is not None and time.perf_counter() > deadline:
                return None
            segs = shapely.linestrings(np.stack([nodes[i[a:a + CHUNK]],
                                                 nodes[j[a:a + CHUNK]]], axis=1))
            free[a:a + CHUNK] = (clear_of(obstacles, blocker, segs) if exact
                                 else ~shapely.intersects(blocker, segs))
    w = np.hypot(*(nodes[i] - nodes[j]).T)
    keep = free & (w > 0)
    graph = csr_matrix((np.concatenate([w[keep], w[keep]]),
                        (np.concatenate([i[keep], j[keep]]), np.concatenate([j[keep], i[keep]]))),
                       shape=(n, n))
    return nodes, prev, succ, corner, graph, blocker


def supporting_at(nodes, prev, succ, ks) -> np.ndarray:
    """``(len(ks), n)`` booleans: whether the line from node ``j`` to node ``ks[i]`` supports
    the obstacle at ``j`` (:func:`_supporting`'s test, by columns; the ends always pass)."""
    c = nodes.mean(axis=0)
    p, e1, e2 = nodes - c, prev - nodes, succ - nodes
    scale = float(np.max(np.abs(p))) + 1.0
    q = p[np.asarray(ks, int)]
    sides = []
    for e in (e1, e2):
        own = p[:, 0] * e[:, 1] - p[:, 1] * e[:, 0]
        cross = e[None, :, 1] * q[:, None, 0] - e[None, :, 0] * q[:, None, 1] - own[None, :]
        zero = 1e-9 * scale * np.hypot(*e.T)[None, :]
        sides.append((cross >= -zero, cross <= zero))
    (up1, down1), (up2, down2) = sides
    out = (up1 & up2) | (down1 & down2)
    out[:, :2] = True
    return out


def _ring_nodes(polys, start, goal):
    """The visibility graph's nodes: ``start``, ``goal``, then every ring vertex of ``polys``;
    each vertex's neighbours on its ring (oriented with the obstacle on the left; the ends are
    their own), and whether it can be a bend of a shortest path: the ends, and the vertices
    where the ring turns left or goes straight on (a convex corner of the obstacle; at a
    concave one, or a corner of the free space's own convex boundary, no shortest path
    bends)."""
    pts, prev, succ = [start[None], goal[None]], [start[None], goal[None]], \
        [start[None], goal[None]]
    for p in polys:
        p = shapely.geometry.polygon.orient(p, 1.0)
        for ring in (p.exterior, *p.interiors):
            c = np.asarray(ring.coords, float)[:-1]
            pts.append(c)
            prev.append(np.roll(c, 1, axis=0))
            succ.append(np.roll(c, -1, axis=0))
    pts, prev, succ = np.vstack(pts), np.vstack(prev), np.vstack(succ)
    a, b = pts - prev, succ - pts
    turn = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    corner = turn >= -1e-9 * np.hypot(*a.T) * np.hypot(*b.T)
    corner[:2] = True
    return pts, prev, succ, corner


def _supporting(nodes, prev, succ) -> np.ndarray:
    """``(n, n)`` booleans: whether the line from node ``i`` to node ``j`` supports the
    obstacle at ``i``, both ring neighbours of ``i`` on one side of it (or on it, within a
    rounding margin: when in doubt, kept); the path's ends (rows 0 and 1) always pass. Only
    such lines leave or enter a bend of a shortest path (it wraps round the corner; a line with
    the neighbours on both sides enters the obstacle or could be shortened there). Computed in
    row blocks, with ``cross(p_j - p_i, e) = cross(p_j, e) - cross(p_i, e)`` about the nodes'
    centre."""
    c = nodes.mean(axis=0)
    p, e1, e2 = nodes - c, prev - nodes, succ - nodes
    scale = float(np.max(np.abs(p))) + 1.0
    out = np.empty((len(p), len(p)), bool)
    for a in range(0, len(p), ROW_BLOCK):
        rows = slice(a, a + ROW_BLOCK)
        sides = []
        for e in (e1[rows], e2[rows]):
            own = p[rows, 0] * e[:, 1] - p[rows, 1] * e[:, 0]
            cross = e[:, 1:2] * p[None, :, 0] - e[:, 0:1] * p[None, :, 1] - own[:, None]
            zero = 1e-9 * scale * np.hypot(*e.T)[:, None]
            sides.append((cross >= -zero, cross <= zero))
        (up1, down1), (up2, down2) = sides
        out[rows] = (up1 & up2) | (down1 & down2)
    out[:2] = True
    return out


def bound_geometry(bodies, obstacles, workspace=None, start=None, goal=None):
    """``(r, pieces, union)``: the inscribed radius, the obstacles grown by it (shrunk when the
    origin lies outside the bodies) and their union with the workspace frame (module
    docstring): the map's part of :func:`lower_bound`, computed once per query."""
    r = inscribed_radius(bodies)
    polys = np.array([shapely.Polygon(np.asarray(o, float)) for o in obstacles] + [None],
                     dtype=object)[:-1]  # (the None keeps numpy from stacking the vertices)
    if r > 0:
        grown = list(shapely.buffer(polys, r, quad_segs=PATH_QUAD_SEGS))
    elif r < 0:  # shrink a little more than |r| (the buffer's chords cut corners)
        grown = list(shapely.buffer(polys, r / math.cos(math.pi / (4 * PATH_QUAD_SEGS)),
                                    quad_segs=PATH_QUAD_SEGS))
    else:
        grown = list(polys)
    frame = []
    if workspace is not None:  # the origin stays in the workspace shrunk by r (grown by |r|)
        ws = np.asarray(workspace, float)
        inner = shapely.box(*(ws[0] + r), *(ws[1] - r))
        if r < 0:  # the buffer's chords: grow a little more, as for the obstacles
            k = 1 / math.cos(math.pi / (4 * PATH_QUAD_SEGS))
            inner = shapely.box(*(ws[0] + r * k), *(ws[1] - r * k))
        span = float(np.max(ws[1] - ws[0])) + abs(r) + 1.0
        outer = shapely.box(*(ws[0] - span), *(ws[1] + span))
        ends = [np.asarray(p, float)[:2] for p in (start, goal) if p is not None]
        if not inner.is_empty and (not ends or inner.covers(shapely.MultiPoint(ends))):
            frame = [outer.difference(inner)]
    pieces = shapely.union_all(grown) if grown else shapely.Polygon()
    if frame and not pieces.is_empty:  # merge only the pieces that touch the frame
        parts = np.array(list(getattr(pieces, "geoms", [pieces])), dtype=object)
        touch = shapely.intersects(frame[0], parts)
        union = shapely.union_all([shapely.union_all([frame[0], *parts[touch]]),
                                   *parts[~touch]]) if touch.any() else \
            shapely.union_all([frame[0], *parts])
    else:
        union = frame[0] if frame else pieces
    return r, pieces, union


def walled_in(geometry, start, goal) -> bool:
    """True when no path of the origin around the grown obstacles joins ``start`` and ``goal``
    (the path part of the bound is infinite): they lie in different pieces of the plane
    outside ``union`` (``geometry`` of :func:`bound_geometry`). Exact and cheap (one shapely
    difference, no visibility graph); the union is shrunk by a relative 1e-9 first, as in the
    visibility graph's segment test, so a pinch never separates. False (no claim) when either
    point is not in a free piece."""
    _, _, union = geometry
    s, g = np.asarray(start, float)[:2], np.asarray(goal, float)[:2]
    if union.is_empty:
        return False
    x0, y0, x1, y1 = union.bounds
    lo = np.minimum([x0, y0], np.minimum(s, g)) - 1.0
    hi = np.maximum([x1, y1], np.maximum(s, g)) + 1.0
    scale = 1.0 + float(np.max(np.abs(np.concatenate([lo, hi]))))
    free = shapely.box(*lo, *hi).difference(union.buffer(-1e-9 * scale))
    pieces = list(getattr(free, "geoms", [free]))
    ps, pg = shapely.Point(s), shapely.Point(g)
    home = next((p for p in pieces if p.covers(ps)), None)
    return home is not None and not home.covers(pg) and any(p.covers(pg) for p in pieces)


def _path_length(union, start, goal, deadline):
    if deadline is None:
        return shortest_path(union, start, goal)
    # growing vertex budgets while the clock allows (each a proven bound)
    length, pts = float(np.hypot(*(goal[:2] - start[:2]))), np.array([start[:2], goal[:2]])
    for k, budget in enumerate(NODE_BUDGETS):
        got = shortest_path(union, start, goal, budget, None if k == 0 else deadline)
        if got is None:
            break
        if got[0] >= length:
            length, pts = got
        if not math.isfinite(length) or budget >= _node_count(union):
            break
    return length, pts


def _node_count(geom) -> int:
    return sum(len(r.coords) - 1 for p in getattr(geom, "geoms", [geom]) if not p.is_empty
               for r in (p.exterior, *p.interiors))


def lower_bound(*, bodies, obstacles, start, goal, tol_position: float, tol_angle: float,
                speed_linear: float, speed_angular: float, workspace=None,
                gates: bool = True, deadline: float | None = None,
                geometry=None) -> LowerBound:
    """The duration bound of the module docstring for one query (the walls count when
    ``workspace`` is given; ``gates=False`` leaves the gate part for later,
    :func:`gate_bound`). With ``deadline`` (``time.perf_counter()``) the work stops there,
    keeping the tightest bound completed (``NODE_BUDGETS``; the first one always runs);
    ``geometry`` is :func:`bound_geometry`'s result when it was computed before."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    if geometry is None:
        geometry = bound_geometry(bodies, obstacles, workspace, start, goal)
    r, pieces, union = geometry
    length, pts = _path_length(union, start, goal, deadline)
    # the goal disk within the (convex) inner rectangle is star-shaped about the goal unless
    # an obstacle meets it: only the obstacles decide whether the tolerance is subtracted
    if goal_region_clear(pieces, goal, tol_position):
        reach = length - tol_position
    else:
        reach = float(np.hypot(*(goal[:2] - start[:2]))) - tol_position
    path_time = max(0.0, reach) / speed_linear
    dth = abs(float(wrap_angle(goal[2] - start[2])))
    heading_time = max(0.0, dth - tol_angle) / speed_angular
    gate_time = 0.0
    if gates and workspace is not None and obstacles and math.isfinite(length):
        gate_time = max(gate_bound(bodies=bodies, obstacles=obstacles, workspace=workspace,
                                   start=start, goal=goal, tol_position=tol_position,
                                   tol_angle=tol_angle, speed_linear=speed_linear,
                                   speed_angular=speed_angular, axis=ax) for ax in (0, 1))
    return LowerBound(duration=max(path_time, heading_time, gate_time), path_length=length,
                      path_time=path_time, heading_time=heading_time,
                      inscribed_radius=r, waypoints=pts, gate_time=gate_time)


def goal_region_clear(pieces, goal, tol_position: float) -> bool:
    """Whether the goal disc (radius ``tol_position``, the polygon holding it) misses the grown
    obstacles ``pieces`` (:func:`bound_geometry`): within the convex inner rectangle it is then
    star-shaped about the goal, every point of it sees the goal."""
    return pieces.is_empty or not shapely.intersects(pieces, shapely.Point(goal[:2]).buffer(
        tol_position * 1.0001 / math.cos(math.pi / (4 * QUAD_SEGS)), quad_segs=QUAD_SEGS))


def _arc_gap(lo1, hi1, lo2, hi2):
    """Least angular distance between the heading intervals [lo1, hi1] and [lo2, hi2]
    (radians, each shorter than pi; broadcast)."""
    c1, h1 = (lo1 + hi1) / 2, (hi1 - lo1) / 2
    c2, h2 = (lo2 + hi2) / 2, (hi2 - lo2) / 2
    d = np.abs(wrap_angle(c2 - c1))
    return np.maximum(0.0, d - h1 - h2)


def _footprint_union(bodies):
    return shapely.union_all([shapely.Polygon(b) for b in bodies])


def gate_bound(*, bodies, obstacles, workspace, start, goal, tol_position: float,
               tol_angle: float, speed_linear: float, speed_angular: float,
               axis: int = 0, deadline: float | None = None) -> float:
    """The gate bound of the module docstring along lines ``coord[axis] = c`` (0 if none;
    0 also when the clock passes ``deadline`` first: no gate, no claim)."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    ws = np.asarray(workspace, float)
    a0, a1 = float(start[axis]), float(goal[axis])
    # the end pose lies within tol_position of the goal: only lines it must have crossed
    lo_c, hi_c = min(a0, a1 + (tol_position if a1 < a0 else -tol_position)), \
        max(a0, a1 + (tol_position if a1 < a0 else -tol_position))
    other = 1 - axis
    width: dict = {}
    arrs = [np.asarray(o, float) for o in obstacles]
    for o in arrs:
        c = float(0.5 * (o[:, axis].min() + o[:, axis].max()))
        if lo_c < c < hi_c:
            width[c] = max(width.get(c, 0.0), float(np.ptp(o[:, other])))
    if not width:
        return 0.0
    # the widest obstacles across the axis first (any subset of lines gives a valid bound)
    cs = sorted(sorted(width, key=lambda c: (-width[c], c))[:MAX_GATE_LINES],
                reverse=a1 < a0)
    pts = np.vstack([np.asarray(b, float) for b in bodies])
    rmax = float(np.max(np.hypot(pts[:, 0], pts[:, 1])))
    size = float(max(pts.max(axis=0) - pts.min(axis=0)))
    h = max(size / GATE_CELLS, float(ws[1, other] - ws[0, other]) / MAX_GATE_CELLS)
    ys = np.arange(ws[0, other] + h / 2, ws[1, other], h)
    hw = math.pi / GATE_HEADINGS
    ths = -math.pi + hw + 2 * hw * np.arange(GATE_HEADINGS)
    delta = (h / 2) + rmax * 2 * math.sin(hw / 2)  # farthest a body point moves in a cell
    grow = delta / math.cos(math.pi / (4 * QUAD_SEGS))
    reach = rmax + grow  # a footprint crossing a line stays this close to it
    near = [o for o in arrs if o[:, axis].min() - reach <= max(cs)
            and o[:, axis].max() + reach >= min(cs)]
    eroded_each = [shapely.Polygon(o).buffer(-grow, quad_segs=QUAD_SEGS) for o in near]
    shape = np.asarray(_footprint_union(bodies).exterior.coords)[:-1] if isinstance(
        _footprint_union(bodies), shapely.Polygon) else None
    polys = [np.asarray(b, float) for b in bodies] if shape is None else [shape]
    gates = []
    for c in cs:
        if deadline is not None and time.perf_counter() > deadline:
            return 0.0
        local = [e for e, o in zip(eroded_each, near, strict=True)
                 if o[:, axis].min() - reach <= c <= o[:, axis].max() + reach]
        eroded = shapely.union_all(local) if local else shapely.Polygon()
        shapely.prepare(eroded)
        Y, TH = np.meshgrid(ys, ths, indexing="ij")
        Y, TH = Y.ravel(), TH.ravel()
        cx = np.full_like(Y, c)
        px, py = (cx, Y) if axis == 0 else (Y, cx)
        cosv, sinv = np.cos(TH)[:, None], np.sin(TH)[:, None]
        blocked = np.zeros(len(Y), bool)
        for b in polys:
            X = px[:, None] + cosv * b[None, :, 0] - sinv * b[None, :, 1]
            Yw = py[:, None] + sinv * b[None, :, 0] + cosv * b[None, :, 1]
            blocked |= ((X.min(axis=1) < ws[0, 0] - grow) | (X.max(axis=1) > ws[1, 0] + grow)
                        | (Yw.min(axis=1) < ws[0, 1] - grow) | (Yw.max(axis=1) > ws[1, 1] + grow))
            if not eroded.is_empty:
                idx = np.flatnonzero(~blocked)
                geo = shapely.polygons(np.stack([X[idx], Yw[idx]], axis=-1))
                blocked[idx[shapely.intersects(eroded, geo)]] = True
        keep = ~blocked
        if not keep.any():
            return math.inf  # no pose can cross this gate: no plan exists
        gates.append((px[keep], py[keep], TH[keep]))
    if len(gates) > MAX_GATES:  # the most restrictive gates, in their order along the axis
        pick = sorted(np.argsort([len(g[0]) for g in gates], kind="stable")[:MAX_GATES])
        gates = [gates[i] for i in pick]
    # dynamic programming over the gates: cost of reaching each free cell of gate k
    half = np.array([h / 2, h / 2])

    x0, y0, t0 = gates[0]
    d = np.hypot(np.maximum(0.0, np.abs(x0 - start[0]) - (half[0] if axis == 1 else 0.0)),
                 np.maximum(0.0, np.abs(y0 - start[1]) - (half[1] if axis == 0 else 0.0)))
    turn = _arc_gap(start[2], start[2], t0 - hw, t0 + hw)
    cost = np.maximum(d / speed_linear, turn / speed_angular)
    from .fastgeom import gate_stage  # noqa: PLC0415

    gx, gy = (0.0, h) if axis == 0 else (h, 0.0)
    for (xa, ya, ta), (xb, yb, tb) in zip(gates[:-1], gates[1:], strict=True):
        if deadline is not None and time.perf_counter() > deadline:
            return 0.0
        cost = gate_stage(cost, xa, ya, ta, xb, yb, tb, gx, gy, hw, speed_linear,
                          speed_angular)
    xl, yl, tl = gates[-1]
    d = np.hypot(np.maximum(0.0, np.abs(xl - goal[0]) - (half[0] if axis == 1 else 0.0)),
                 np.maximum(0.0, np.abs(yl - goal[1]) - (half[1] if axis == 0 else 0.0)))
    d = np.maximum(0.0, d - tol_position)
    turn = np.maximum(0.0, _arc_gap(goal[2], goal[2], tl - hw, tl + hw) - tol_angle)
    total = cost + np.maximum(d / speed_linear, turn / speed_angular)
    return float(total.min())
