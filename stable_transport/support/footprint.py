"""The ``footprint`` support model: a proven outer polytope of the exact support wrench set.

For a part with support area F, CM c, support radius r and a rotation with velocity field
``V(x) = V(c) + w J (x - c)``, unit pressure at x applies to the plane the normalized wrench
``w(x) = (u(x), (x - c) x u(x) / r)``, ``u = V / |V|``. The support wrenches are exactly
``W = { E_p w(x) : p a probability measure on F, E_p x = c }`` (times f_max), a convex set,
and its support function in a direction a is the concave envelope of ``g_a = a . w`` over F
at c. By duality (docs/derivations.md, Section 4), for **every** lambda in R^2,

    h_W(a) <= max_{x in F} [ g_a(x) - lambda . (x - c) ],

so any bound of the right-hand side is a certified upper bound. It is bounded on a grid of
squares of half-side h covering F, each clipped to F (its vertices are those of the square
∩ F; a clipped cell that is not a rectangle adds ``M diam^2 / 2`` instead of ``M h^2``):
on a square at distance rho > 0 from the COR,
``|d^2 g_a / dt^2| <= |a_f| 3/rho^2 + |a_tau| (2/rho + 3 R/rho^2) / r`` along any segment
(R: the square's largest distance from c), so the square's maximum is at most the largest
corner value plus ``h^2`` times that bound (bilinear interpolation); on a square near the
COR, ``g_a(x) <= |a_f + a_tau J(x - c)/r|``, a convex function, whose maximum over the square
is at its corners. Each bound is evaluated at the grid's vertices, batched over twists.

Directions, in the frame of the CM's motion (``e_y`` along ``u(c)``, torque third): the six
axes give a box ``[lo, hi]``; the eight diagonals ``b / D`` (``b = (+-1, +-1, +-1)``,
``D = (hi - lo)/2``) cut its corners, each cut clamped to at most half an edge (``eta >= 2``
in the box's unit coordinates) so the cuts never meet. The polytope is then the box minus
eight corner tetrahedra, whose 24 vertices are the corners returned (a superset of W).
Translations: the unique wrench ``(d, 0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import Assembly, Part
from ..twist import as_twists, is_translation

N_FOOTPRINT_CORNERS = 24
TARGET_CELLS = 80
"""Squares covering a part's support area (the bound's resolution)."""
NEAR_CELLS = 3.0
"""A square closer than this many half-sides to the COR uses the convex |v| bound."""
FLOOR = 1e-12
"""Smallest half-width of the box (normalized units)."""


@dataclass(frozen=True)
class Cover:
    """Squares of half-side ``h`` covering a support area, each clipped to it: the squares'
    centres relative to the CM, the vertices of the clipped cells relative to the CM, each
    cell's curvature factor and the cells at each vertex (index ``C`` = none)."""

    h: float
    r: float
    centers: np.ndarray  # (C, 2)
    vertices: np.ndarray  # (V, 2): vertices of the squares clipped to the area
    factor: np.ndarray  # (C,) curvature factor: h^2 (whole square) or diam^2 / 2 (clipped)
    vertex_cells: np.ndarray  # (V, k) the cells at each vertex (C = none)
    reach: np.ndarray  # (C,) largest |x - c| over the square
    basis0: np.ndarray  # (3,) vertices whose triangle contains the CM


def support_region(part: Part):
    """('disk', r) or ('polygon', vertices) of a part's support area."""
    area = part.support_area
    if isinstance(area, str) and area == "disk":
        return "disk", float(part.support_radius)
    if area is None:
        return "polygon", np.asarray(part.polygon)
    return "polygon", np.asarray(area)


def make_cover(part: Part, target: int = TARGET_CELLS) -> Cover:
    """The squares of a grid meeting the part's support area (closed), about ``target``."""
    import shapely

    kind, region = support_region(part)
    c = np.asarray(part.cm, dtype=float)
    r = float(part.support_radius)
    if kind == "disk":
        lo, hi, area = c - region, c + region, np.pi * region ** 2
    else:
        lo, hi = region.min(axis=0), region.max(axis=0)
        area = shapely.Polygon(region).area
    side = float(np.sqrt(area / target))
    nx = max(1, int(np.ceil((hi[0] - lo[0]) / side)))
    ny = max(1, int(np.ceil((hi[1] - lo[1]) / side)))
    side = max((hi[0] - lo[0]) / nx, (hi[1] - lo[1]) / ny)
    h = 0.5 * side
    mid = 0.5 * (lo + hi)
    x0 = mid - 0.5 * side * np.array([nx, ny])
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    ii, jj = ii.ravel(), jj.ravel()
    centers = x0 + side * (np.column_stack([ii, jj]) + 0.5)
    if kind == "disk":
        d = np.clip(np.abs(centers - c) - h, 0.0, None)
        keep = np.hypot(d[:, 0], d[:, 1]) <= region * (1 + 1e-9)
    else:
        poly = shapely.Polygon(region).buffer(1e-9 * side)
        boxes = shapely.box(centers[:, 0] - h, centers[:, 1] - h, centers[:, 0] + h,
                            centers[:, 1] + h)
        keep = shapely.intersects(boxes, poly)
    ii, jj, centers = ii[keep], jj[keep], centers[keep]
    # each square clipped to the area: the vertices of (square ∩ area) carry its bound
    if kind == "disk":  # a circumscribed 128-gon holds the disk
        ang = np.linspace(0.0, 2 * np.pi, 128, endpoint=False)
        ring = c + region / np.cos(np.pi / 128) * np.column_stack([np.cos(ang), np.sin(ang)])
        shape = shapely.Polygon(ring)
    else:
        shape = shapely.Polygon(region)
    boxes = shapely.box(centers[:, 0] - h, centers[:, 1] - h, centers[:, 0] + h,
                        centers[:, 1] + h)
    pieces = shapely.intersection(boxes, shape)
    pts, owner, factor = [], [], np.empty(len(centers))
    for k, (piece, ctr) in enumerate(zip(pieces, centers, strict=True)):
        full = np.array([[ctr[0] + sx * h, ctr[1] + sy * h] for sx in (-1, 1) for sy in (-1, 1)])
        if piece.is_empty or abs(piece.area - side * side) <= 1e-12 * side * side:
            q, factor[k] = full, h * h  # the whole square: bilinear bound, M h^2
        elif abs(piece.area - shapely.envelope(piece).area) <= 1e-12 * side * side:
            # an axis-aligned rectangle of half-sides (a, b): bilinear bound, M (a^2 + b^2)/2
            x_0, y_0, x_1, y_1 = piece.bounds
            q = np.array([[x_0, y_0], [x_0, y_1], [x_1, y_0], [x_1, y_1]])
            factor[k] = 0.125 * ((x_1 - x_0) ** 2 + (y_1 - y_0) ** 2)
        else:
            q = np.asarray(shapely.get_coordinates(piece), dtype=float)
            if len(q) == 0:
                q = full
            # max over conv(q) <= max over q + (M/2) diam^2 (Caratheodory, docs 4.3)
            dq = q[:, None, :] - q[None, :, :]
            factor[k] = 0.5 * float((dq ** 2).sum(axis=2).max()) if len(q) > 1 else 0.0
        pts.append(q)
        owner.append(np.full(len(q), k))
    P = np.concatenate(pts)
    own = np.concatenate(owner)
    key = np.round((P - x0) / (1e-9 * side)).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    vertices = P[first]
    V, C = len(vertices), len(centers)
    pairs = np.unique(np.column_stack([inv, own]), axis=0)  # (vertex, cell), each once
    count = np.bincount(pairs[:, 0], minlength=V)
    vertex_cells = np.full((V, int(count.max())), C, dtype=np.int64)
    slot = np.zeros(V, dtype=int)
    for v, k in pairs:
        vertex_cells[v, slot[v]] = k
        slot[v] += 1
    cells = [np.unique(inv[own == k]) for k in range(C)]
    reach = np.linalg.norm(centers - c, axis=1) + np.sqrt(2.0) * h
    xi = vertices - c
    return Cover(h=h, r=r, centers=centers - c, vertices=xi, factor=factor,
                 vertex_cells=vertex_cells, reach=reach,
                 basis0=_triangle_around_cm(xi, cells, centers - c, h))


def _triangle_around_cm(xi, cells, centers, h) -> np.ndarray:
    """Three vertices of the cell holding the CM (the origin of ``xi``) whose triangle
    contains it: the start of the dual simplex (any cell containing the CM will do)."""
    from itertools import combinations

    near = np.flatnonzero(np.abs(centers).max(axis=1) <= h * (1 + 1e-9))
    for k in near:
        for tri in combinations(cells[k], 3):
            a, b, c = xi[list(tri)]
            M = np.array([[1.0, 1.0, 1.0], [a[0], b[0], c[0]], [a[1], b[1], c[1]]])
            if abs(np.linalg.det(M)) <= 1e-12 * h * h:
                continue
            lam = np.linalg.solve(M, [1.0, 0.0, 0.0])
            if np.all(lam >= -1e-12):
                return np.array(tri, dtype=np.int64)
    raise AssertionError("no triangle of the CM's cell contains the CM")


def part_cover(assembly: Assembly, i: int) -> Cover:
    """:func:`make_cover` of part i, memoized on the assembly."""
    return assembly.cached(("footprint_cover", i), lambda: make_cover(assembly.parts[i]))


_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                  dtype=float)
MAX_PIVOTS = 60
"""Dual simplex pivots per support value (the compiled kernel; any multiplier is sound)."""


def part_corners(cover: Cover, twists: np.ndarray) -> np.ndarray:
    """Normalized corners (N, 3, 24) of one part's outer polytope for N rotations (w != 0),
    ``twists`` given with the CM's velocity: rows ``(V_x(c), V_y(c), w)``."""
    N = len(twists)
    from ._kernel import footprint_bounds

    t = np.ascontiguousarray(twists, dtype=float)
    sp = np.hypot(t[:, 0], t[:, 1])
    e1 = np.where(sp[:, None] > 0, t[:, :2] / np.where(sp > 0, sp, 1.0)[:, None], [0.0, 1.0])
    m, D, eta = np.empty((N, 3)), np.empty((N, 3)), np.empty((N, 8))
    footprint_bounds(sp, np.ascontiguousarray(t[:, 2]), np.ascontiguousarray(e1),
                     cover.vertices, cover.centers, cover.reach, cover.factor,
                     cover.vertex_cells, cover.h, cover.r, NEAR_CELLS, cover.basis0,
                     MAX_PIVOTS, _SIGNS, FLOOR,
                     m, D, eta)
    return _polytope(m, D, eta, e1)


def part_support(cover: Cover, twists: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Upper bounds (N, R) of the support function of one part's normalized support wrench
    set in the directions ``U`` (R, 3), assembly frame, for N rotations (rows
    ``(V_x(c), V_y(c), w)``): each a certified bound of the concave envelope at the CM
    (module docstring), tighter than the 24-corner polytope's."""
    from ._kernel import footprint_support

    t = np.ascontiguousarray(twists, dtype=float)
    sp = np.hypot(t[:, 0], t[:, 1])
    e1 = np.where(sp[:, None] > 0, t[:, :2] / np.where(sp > 0, sp, 1.0)[:, None], [0.0, 1.0])
    out = np.empty((len(t), len(U)))
    footprint_support(sp, np.ascontiguousarray(t[:, 2]), np.ascontiguousarray(e1),
                      cover.vertices, cover.centers, cover.reach, cover.factor,
                      cover.vertex_cells, cover.h, cover.r, NEAR_CELLS, cover.basis0,
                      MAX_PIVOTS,
                      np.ascontiguousarray(U, dtype=float), out)
    return out


def footprint_support_values(assembly: Assembly, i: int, twists, U) -> np.ndarray:
    """Upper bounds (N, R) of part i's normalized support function in directions U (R, 3)
    for N twists (translations: the unique wrench's value)."""
    t = as_twists(twists)
    U = np.asarray(U, dtype=float)
    c = assembly.parts[i].cm
    w = t[:, 2]
    vc = np.column_stack([t[:, 0] - w * c[1], t[:, 1] + w * c[0]])
    out = np.empty((len(t), len(U)))
    trans = is_translation(t)
    if trans.any():
        d = vc[trans] / np.linalg.norm(vc[trans], axis=1, keepdims=True)
        out[trans] = d @ U[:, :2].T
    rot = ~trans
    if rot.any():
        out[rot] = part_support(part_cover(assembly, i), np.column_stack([vc[rot], w[rot]]), U)
    return out


def _polytope(m, D, eta, e1) -> np.ndarray:
    """The 24 corners (B, 3, 24), assembly frame, of the box ``m +- D`` (local frame, about
    ``(0, 1, 0)``) with its corners cut by the diagonal planes at ``eta``."""
    B = len(m)
    ex = np.column_stack([e1[:, 1], -e1[:, 0]])
    eta = np.clip(eta, 2.0, 3.0)  # cuts of at most half an edge never meet
    # corner s: t = (1,1,1) with component j set to eta - 2; z = s * t
    tt = np.ones((B, 8, 3, 3))  # (B, corner, which, component)
    for j in range(3):
        tt[:, :, j, j] = eta - 2.0
    z = tt * _SIGNS[None, :, None, :]
    loc = (m[:, None, None, :] + D[:, None, None, :] * z).reshape(B, 24, 3)
    fy = loc[..., 1] + 1.0
    fx = loc[..., 0]
    out = np.empty((B, 3, 24))
    out[:, 0] = fx * ex[:, None, 0] + fy * e1[:, None, 0]
    out[:, 1] = fx * ex[:, None, 1] + fy * e1[:, None, 1]
    out[:, 2] = loc[..., 2]
    return out


def footprint_corners(assembly: Assembly, i: int, twists) -> np.ndarray:
    """Normalized corners (N, 3, 24) of part i's footprint polytope for N twists."""
    t = as_twists(twists)
    c = assembly.parts[i].cm
    N = len(t)
    out = np.empty((N, 3, N_FOOTPRINT_CORNERS))
    w = t[:, 2]
    vc = np.column_stack([t[:, 0] - w * c[1], t[:, 1] + w * c[0]])
    trans = is_translation(t)
    if trans.any():
        d = vc[trans] / np.linalg.norm(vc[trans], axis=1, keepdims=True)
        out[trans] = np.concatenate([d, np.zeros((len(d), 1))], axis=1)[:, :, None]
    rot = ~trans
    if rot.any():
        out[rot] = part_corners(part_cover(assembly, i),
                                np.column_stack([vc[rot], w[rot]]))
    return out
