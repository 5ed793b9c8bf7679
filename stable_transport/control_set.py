"""The certified control set: a convex polyhedral cone of body twists inside the P set (issue 4).

Construction (all twist-space sampling is batched: one classifier call per stage).

1. Stable translations (Section V-C). No P translation: no P motion at all
   (:class:`NoStableMotion`). Two antipodal P directions only: the control set is that one line
   (``kind="line"``), straight pushes forwards and backwards; a single isolated P direction
   (a degenerate arc), or a ``c`` with no P twist around it, gives straight pushes forwards
   only. Otherwise the centre ``c`` is the P translation with the largest margin.
2. Chart. Twists are scaled to ``s = (vx, vy, l*w)`` (the unit velocity sphere's metric, length
   scale ``l``). A convex cone with ``c`` inside meets the plane ``s . c = 1`` in a convex polygon:
   ``s = c + a*e1 + b*e2`` with ``e1`` the in-plane translation perpendicular to ``c`` and ``e2``
   the pure rotation (gnomonic chart). Rays from ``c`` in ``n_rays`` directions are shot through
   the P set (P with margin >= ``min_margin``); their last P points are the polygon's vertices.
3. Certification. The convex hull of the vertices is sampled densely (edges and a fan of
   interior points); every sample must be P with margin >= ``min_margin``. Vertices of the fan
   triangles that hold a failing sample are pulled towards ``c`` and the test repeats, so the
   final cone is an inner approximation of the P set on every sample tested.
4. Report. Generators (the polygon's vertices as unit twists on the velocity sphere), minimum
   turning radius per sense (the least distance ``|v|/|w|`` from the assembly-frame origin to a
   COR of the cone, i.e. the tightest turn the planned frame can make), reverse motion (whether
   ``-v`` passes the same certificate for every sample ``v``: Reeds-Shepp-like if so, Dubins-like
   if not) and coverage (the fraction of P points of a Fibonacci lattice on the unit velocity
   sphere that lie in the cone, or in the cone or its negation when reverse is allowed).

Speeds: :func:`scale_to_speed` scales a twist so the frame origin's speed is ``speed_linear``
or ``|w|`` is ``speed_angular``, whichever binds first (the fastest allowed push along it).

Caching: :func:`build_control_set` memoizes the geometric part in memory per assembly *content*
(:func:`~stable_transport.model.assembly_key`), so a reloaded scenario does not recompute it;
:func:`stable_transport.cache.cached_control_set` adds an on-disk cache keyed the same way.
Pure numpy/scipy: no files, no printing.
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import types
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from .errors import StableTransportError
from .model import Assembly, assembly_key
from .twist import translation_twist

DEFAULT_RAYS = 24
DEFAULT_RADIAL_SAMPLES = 40
MAX_CHART_ANGLE = math.radians(80.0)
"""Largest angle from ``c`` the chart reaches (tan of it is the largest chart radius)."""
DEFAULT_MIN_MARGIN = 1e-3
MAX_SHRINK_ROUNDS = 30
SHRINK = 0.85
COVERAGE_SAMPLES = 2000
FULL_RATE_SAMPLES = 720
"""Body directions (0.5 degree apart) on which :meth:`ControlSet.full_rate_turns` looks for
the ends of its arcs before bisecting."""
END_INSET = 1e-6
"""Radians by which each full-rate turn is taken inside its arc of directions."""


class NoStableMotion(StableTransportError):
    """The assembly has no P pushing motion at all (Section V-C, case 1)."""


@dataclass(frozen=True)
class ControlSet:
    """A certified convex cone of body twists (module docstring).

    ``kind`` is ``"cone"`` or ``"line"``. ``generators`` (k, 3) are unit twists on the velocity
    sphere ``vx^2 + vy^2 + (l w)^2 = 1``, counter-clockwise around ``center``; for a line they
    are ``+d`` (and ``-d`` when reverse pushes are P too). ``polygon`` (k, 2) is the
    cross-section in chart coordinates ``(a, b)`` and ``basis`` = (c, e1, e2) in scaled
    coordinates (3, 3). ``min_turning_radius`` = (clockwise, counter-clockwise), inf where
    the cone has no rotation of that sense.
    ``certified_margin`` is the least margin seen over ``n_certified`` tested samples.
    """

    kind: str
    generators: np.ndarray
    center: np.ndarray
    polygon: np.ndarray
    basis: np.ndarray
    length_scale: float
    reverse: bool
    min_turning_radius: tuple[float, float]
    coverage: float
    certified_margin: float
    n_certified: int
    translation_kind: str
    speed_linear: float = 1.0
    speed_angular: float = 1.0

    @property
    def motion_model(self) -> str:
        """'Reeds-Shepp-like' (reverse allowed) or 'Dubins-like' (forward pushes only)."""
        return "Reeds-Shepp-like" if self.reverse else "Dubins-like"

    def with_speeds(self, speed_linear: float, speed_angular: float) -> ControlSet:
        """The same cone with other speed limits."""
        _check_speeds(speed_linear, speed_angular)
        return dataclasses.replace(self, speed_linear=float(speed_linear),
                                   speed_angular=float(speed_angular))

    def chart_to_twist(self, ab) -> np.ndarray:
        """Chart points (N, 2) -> unit twists (N, 3) on the velocity sphere."""
        return _chart_to_twist(np.atleast_2d(ab), self.basis, self.length_scale)

    def control(self, u) -> np.ndarray:
        """Box parameters (N, 3) in [0, 1]^3 -> full-speed twists (N, 3) in the control set.

        ``u[:, 0]`` is the angle around the polygon, ``u[:, 1]`` the fraction of the way from
        ``c`` to the boundary, ``u[:, 2] < 0.5`` selects reverse (when allowed). For a line only
        the sense is used.
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        rev = self.reverse & (u[:, 2] < 0.5)
        if self.kind == "line":
            t = np.where(rev[:, None], -self.generators[0], self.generators[0])
        else:
            t = self.chart_to_twist(_polygon_point(self.polygon, u[:, 0], u[:, 1]))
            t = np.where(rev[:, None], -t, t)
        return scale_to_speed(t, self.speed_linear, self.speed_angular)

    def translations(self, n: int = 5) -> np.ndarray:
        """``n`` translations spanning the cone's stable translation arc, ends included (unit
        twists (n, 3); a single one for a line). Each lies strictly inside the cone."""
        if self.kind == "line":
            return np.array(self.generators[:1])
        lo, hi = _chord(self.polygon, 1, 0.0)  # the chart's b = 0 line: translations
        a = np.linspace(lo, hi, n) * (1 - 1e-9)
        return self.chart_to_twist(np.column_stack([a, np.zeros(n)]))

    def turning_generators(self) -> np.ndarray:
        """The generators that rotate (both senses), unit twists (m, 3)."""
        g = np.asarray(self.generators)
        return g[np.abs(g[:, 2]) * self.length_scale > 1e-9]

    def full_rate_turns(self, samples: int = FULL_RATE_SAMPLES) -> np.ndarray:
        """The turns at both speed limits at once: twists ``(v d, s w)`` with ``|d| = 1``,
        ``v = speed_linear``, ``w = speed_angular``, ``s = +-1``, at the ends of each arc of
        body directions ``d`` that keeps them in the cone (not its negation), (k, 3).

        These are vertices of the plan's control polytope (the cone cut by both speed limits)
        that the full-speed generators miss when a generator turns slower than ``w`` or moves
        slower than ``v``: the fastest arcs of each sense, of radius ``v / w``. Each end is
        found on ``samples`` directions and refined by bisection to 1e-12 rad, then taken
        ``END_INSET`` rad inside its arc (:meth:`contains` then holds with no tolerance).
        Empty for a line, and when no direction or every direction gives such a twist (no
        arc ends)."""
        if self.kind == "line":
            return np.zeros((0, 3))
        v, w = self.speed_linear, self.speed_angular

        def twist(alpha, sense):
            alpha = np.atleast_1d(np.asarray(alpha, float))
            return np.column_stack([v * np.cos(alpha), v * np.sin(alpha),
                                    np.full(len(alpha), sense * w)])

        def inside(alpha, sense):
            return _in_cone(self, twist(alpha, sense), 0.0)

        out = []
        grid = 2 * math.pi * np.arange(samples) / samples
        for sense in (1.0, -1.0):
            ok = inside(grid, sense)
            if ok.all() or not ok.any():
                continue  # every direction (no end) or none
            for k in np.flatnonzero(ok != np.roll(ok, -1)):  # ok[k] != ok[k + 1]
                a, b = grid[k], grid[k] + 2 * math.pi / samples
                if not ok[k]:  # entering the arc: a out, b in
                    a, b = b, a
                for _ in range(60):  # a inside, b outside
                    m = 0.5 * (a + b)
                    a, b = (m, b) if inside(m, sense)[0] else (a, m)
                    if abs(b - a) < 1e-12:
                        break
                end = a + math.copysign(END_INSET, a - b)  # into the arc
                if inside(end, sense)[0]:
                    out.append(twist(end, sense)[0])
        return np.array(out).reshape(-1, 3)

    def heading_aligned_radius(self) -> tuple[float, np.ndarray]:
        """Certified Dubins radius: the least ``R`` with a body direction ``d`` of the stable
        translation arc such that ``(d, +1/R)`` and ``(d, -1/R)`` (heading-aligned turns: the
        origin moves along ``d``, the COR on the normal through it) both lie in the cone.

        Exact in the chart: for ``s = (d, l k)`` the chart coordinate ``a`` does not depend on
        the curvature ``k`` and ``b = l k / (d . c)`` is linear in it, so the largest ``k`` of
        each sense is where the vertical line ``a = const`` leaves the polygon. Returns ``(R,
        d)`` with ``R`` inflated by 1e-9 (strictly inside); ``inf`` when no direction turns
        both ways.
        """
        if self.kind == "line":
            return math.inf, np.array(self.generators[0][:2])
        lo, hi = _chord(self.polygon, 1, 0.0)
        best, best_d = math.inf, None
        c, e1 = self.basis[0], self.basis[1]
        for a in np.linspace(lo, hi, 401)[1:-1]:
            blo, bhi = _chord(self.polygon, 0, float(a))
            kmax = min(-blo, bhi)  # both senses
            if not kmax > 0:
                continue
            s = c + a * e1  # scaled translation (third component 0)
            d = s[:2] / np.linalg.norm(s[:2])
            dc = float(d @ c[:2])
            k = kmax * dc / self.length_scale  # curvature of the unit-speed twist (d, k)
            r = 1.0 / k
            if r < best:
                best, best_d = r, d
        if best_d is None:
            return math.inf, np.array(c[:2])
        return best * (1 + 1e-9), best_d

    def contains(self, twists, *, tol: float = 1e-9) -> np.ndarray:
        """True where a twist lies in the cone (or, with reverse allowed, in its negation)."""
        t = np.atleast_2d(np.asarray(twists, dtype=float))
        inside = _in_cone(self, t, tol)
        if self.reverse:
            inside |= _in_cone(self, -t, tol)
        return inside


def _check_speeds(speed_linear, speed_angular):
    if not (speed_linear > 0 and speed_angular > 0
            and math.isfinite(speed_linear) and math.isfinite(speed_angular)):
        raise ValueError(f"speed limits must be positive and finite, got linear={speed_linear}, "
                         f"angular={speed_angular}")


def scale_to_speed(twists, speed_linear: float, speed_angular: float) -> np.ndarray:
    """Scale each twist so ``|v| <= speed_linear`` and ``|w| <= speed_angular``, one of them equal.

    ``v`` is the velocity of the assembly frame's origin. (N, 3) -> (N, 3).
    """
    t = np.atleast_2d(np.asarray(twists, dtype=float))
    v = np.linalg.norm(t[:, :2], axis=1)
    w = np.abs(t[:, 2])
    with np.errstate(divide="ignore", over="ignore"):
        k = np.minimum(np.where(v > 0, speed_linear / v, np.inf),
                       np.where(w > 0, speed_angular / w, np.inf))
    return t * k[:, None]


def _default_length_scale(assembly: Assembly) -> float:
    pts = np.vstack([p.polygon for p in assembly.parts] + [assembly.pusher.polygon])
    return float(max(pts.max(axis=0) - pts.min(axis=0)))


def _chart_to_twist(ab: np.ndarray, basis: np.ndarray, length_scale: float) -> np.ndarray:
    s = basis[0] + ab[:, :1] * basis[1] + ab[:, 1:2] * basis[2]
    s = s / np.linalg.norm(s, axis=1, keepdims=True)
    return np.column_stack([s[:, 0], s[:, 1], s[:, 2] / length_scale])


def _scaled(twists: np.ndarray, length_scale: float) -> np.ndarray:
    t = np.atleast_2d(twists)
    return np.column_stack([t[:, 0], t[:, 1], length_scale * t[:, 2]])


def _polygon_point(polygon: np.ndarray, u_angle, u_radius) -> np.ndarray:
    """The point at fraction ``u_radius`` from 0 to the polygon boundary at angle 2 pi u_angle."""
    phi = 2 * np.pi * np.asarray(u_angle, dtype=float)
    d = np.column_stack([np.cos(phi), np.sin(phi)])
    p0 = polygon
    p1 = np.roll(polygon, -1, axis=0)
    # ray t*d meets the edge p0 + s (p1 - p0): solve [d, p0 - p1] [t, s] = p0 per edge
    e = p0 - p1
    det = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (p0[None, :, 0] * e[None, :, 1] - p0[None, :, 1] * e[None, :, 0]) / det
        s = (d[:, None, 0] * p0[None, :, 1] - d[:, None, 1] * p0[None, :, 0]) / det
    ok = (np.abs(det) > 1e-15) & (t > 0) & (s >= -1e-12) & (s <= 1 + 1e-12)
    reach = np.where(ok, t, np.inf).min(axis=1)
    return d * (np.asarray(u_radius, dtype=float) * reach)[:, None]


def _chord(polygon: np.ndarray, axis: int, value: float) -> tuple[float, float]:
    """The interval of the other coordinate where the line ``coord[axis] = value`` crosses
    the convex polygon (``(nan, nan)`` if it misses it)."""
    other = 1 - axis
    p0, p1 = polygon, np.roll(polygon, -1, axis=0)
    vals = []
    for a, b in zip(p0, p1, strict=True):
        da = b[axis] - a[axis]
        if da == 0:
            if a[axis] == value:
                vals.extend([a[other], b[other]])
            continue
        t = (value - a[axis]) / da
        if 0 <= t <= 1:
            vals.append(a[other] + t * (b[other] - a[other]))
    return (min(vals), max(vals)) if vals else (math.nan, math.nan)


def _in_polygon(polygon: np.ndarray, pts: np.ndarray, tol: float) -> np.ndarray:
    p0 = polygon
    e = np.roll(polygon, -1, axis=0) - p0
    cross = e[None, :, 0] * (pts[:, None, 1] - p0[None, :, 1]) - \
        e[None, :, 1] * (pts[:, None, 0] - p0[None, :, 0])
    return np.all(cross >= -tol * np.linalg.norm(e, axis=1)[None, :], axis=1)


def _in_cone(cs: ControlSet, t: np.ndarray, tol: float) -> np.ndarray:
    s = _scaled(t, cs.length_scale)
    if cs.kind == "line":
        g = _scaled(cs.generators, cs.length_scale)
        n = np.linalg.norm(s, axis=1)
        fwd = s @ g[0] >= (1 - tol) * n
        return fwd | (s @ -g[0] >= (1 - tol) * n) if cs.reverse else fwd
    z = s @ cs.basis[0]
    pos = z > tol * np.linalg.norm(s, axis=1)
    zz = np.where(pos, z, 1.0)
    ab = np.column_stack([s @ cs.basis[1], s @ cs.basis[2]]) / zz[:, None]
    return pos & _in_polygon(cs.polygon, ab, tol)


def _fibonacci_sphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = 1 - 2 * i / n
    r = np.sqrt(1 - z * z)
    phi = np.pi * (1 + 5 ** 0.5) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _fan_samples(polygon: np.ndarray, per_edge: int, rings: int):
    """Samples of a star polygon about 0: boundary and interior rings; and their fan triangle."""
    k = len(polygon)
    p1 = np.roll(polygon, -1, axis=0)
    s = np.linspace(0.0, 1.0, per_edge, endpoint=False)
    edge = polygon[:, None, :] + s[None, :, None] * (p1 - polygon)[:, None, :]  # (k, m, 2)
    radii = np.linspace(1.0, 0.0, rings, endpoint=False)
    pts = radii[:, None, None, None] * edge[None]  # (rings, k, m, 2)
    tri = np.broadcast_to(np.arange(k)[None, :, None], pts.shape[:3])
    return pts.reshape(-1, 2), tri.reshape(-1)


def _hull(polygon: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull, QhullError  # noqa: PLC0415 (lazy: 0.2 s import)

    try:
        h = ConvexHull(polygon)
    except QhullError:
        return polygon
    return polygon[h.vertices]  # counter-clockwise in 2-D


def _analyzer():
    return importlib.import_module("stable_transport.labels")  # lazy: the heavy module


def _margins(analyzer, assembly, twists) -> np.ndarray:
    """Margins only (the facet test; no LP is needed to tell P from not P)."""
    if isinstance(analyzer, (_Restricted, _FromMargins)):
        return analyzer.margins(assembly, twists)
    if isinstance(analyzer, types.ModuleType):  # stable_transport.labels
        m = analyzer.margin(assembly, twists)
    else:  # a stand-in with the analyze() interface (tests)
        m = analyzer.analyze(assembly, twists).margin
    m = np.asarray(m, dtype=float)
    return np.where(np.isnan(m), -np.inf, m)


class _Restricted:
    """An analyzer whose margins are -inf where ``admissible`` rejects a twist."""

    def __init__(self, analyzer, admissible):
        self.analyzer, self.admissible = analyzer, admissible

    def stable_translations(self, assembly):
        return self.analyzer.stable_translations(assembly)

    def margins(self, assembly, twists) -> np.ndarray:
        t = np.atleast_2d(np.asarray(twists, dtype=float))
        m = _margins(self.analyzer, assembly, t)
        ok = np.asarray(self.admissible(t), dtype=bool).reshape(len(t))
        return np.where(ok, m, -np.inf)


_MEMO: OrderedDict = OrderedDict()
_MEMO_SIZE = 16


def build_control_set(assembly: Assembly, *, speed_linear: float, speed_angular: float,
                      length_scale: float | None = None, n_rays: int = DEFAULT_RAYS,
                      radial_samples: int = DEFAULT_RADIAL_SAMPLES,
                      min_margin: float = DEFAULT_MIN_MARGIN, analyzer=None,
                      admissible=None, memo: bool = True) -> ControlSet:
    """Build and certify the control set of ``assembly`` (module docstring), scaled to speeds.

    ``analyzer`` (default :mod:`stable_transport.labels`) provides ``analyze`` and
    ``stable_translations``. ``admissible(twists (N, 3)) -> bool (N,)`` further restricts the
    certified samples: a twist it rejects counts as not P in every stage (translations, rays,
    certification, reverse, coverage), so every sample of the cone passed both tests (e.g. a
    "unique contact mode" predicate for ``planning.require_unique``). Raises
    :class:`NoStableMotion` when no twist is P. Memoized in memory per assembly content and
    settings (:func:`assembly_key`; the ``admissible`` object itself is part of the key);
    ``memo=False`` builds without reading or changing the memo.
    The classifier is called in a few large batches (one per stage: about 5 calls).
    """
    _check_speeds(speed_linear, speed_angular)
    ell = _default_length_scale(assembly) if length_scale is None else float(length_scale)
    if not (ell > 0):
        raise ValueError(f"length_scale must be positive, got {length_scale}")
    an = _analyzer() if analyzer is None else analyzer
    # the analyzer itself is in the key (not its id(), which a new object may reuse once
    # the old one is gone): the memo keeps it alive for as long as the entry lives
    key = (assembly_key(assembly), ell, n_rays, radial_samples, min_margin, an, admissible)
    if memo and key in _MEMO:
        _MEMO.move_to_end(key)
        base = _MEMO[key]
    else:
        base = _build(assembly, ell, n_rays, radial_samples, min_margin,
                      an if admissible is None else _Restricted(an, admissible))
        if not memo:
            return base.with_speeds(speed_linear, speed_angular)
        _MEMO[key] = base
        if len(_MEMO) > _MEMO_SIZE:
            _MEMO.popitem(last=False)
    return base.with_speeds(speed_linear, speed_angular)


def _build(assembly, ell, n_rays, radial_samples, min_margin, an) -> ControlSet:
    ts = an.stable_translations(assembly)
    if ts.kind == "empty":
        raise NoStableMotion("no translation of this assembly is labelled P, so no pushing "
                             "motion is P at all (Section V-C, case 1): nothing to plan with")
    angles = np.arange(720) * (np.pi / 360)
    if ts.kind == "antipodal":
        return _line(assembly, ts, ell, min_margin, an)
    cand = angles[ts.contains(angles)]
    if len(cand) == 0:  # a very narrow arc: use the interval midpoints
        cand = np.array([0.5 * (a + b) for a, b in ts.intervals])
    m = _margins(an, assembly, translation_twist(cand))
    if not np.any(m >= min_margin):
        raise NoStableMotion(f"no P translation has a margin of at least {min_margin:g}; the "
                             f"P translations ({ts.kind}) are too marginal to plan with")
    theta0 = float(cand[int(np.argmax(np.where(np.isinf(m), np.finfo(float).max, m)))])
    if all(b - a <= 1e-9 for a, b in ts.intervals):  # isolated P directions: straight pushes
        return _line(assembly, ts, ell, min_margin, an, theta0)
    c = np.array([math.cos(theta0), math.sin(theta0), 0.0])
    e1 = np.array([-math.sin(theta0), math.cos(theta0), 0.0])
    e2 = np.array([0.0, 0.0, 1.0])
    basis = np.array([c, e1, e2])

    # 2. shoot rays in the chart (one batched call)
    phi = 2 * np.pi * np.arange(n_rays) / n_rays
    dirs = np.column_stack([np.cos(phi), np.sin(phi)])
    r = np.tan(np.linspace(0, MAX_CHART_ANGLE, radial_samples + 1)[1:])
    ab = (r[None, :, None] * dirs[:, None, :]).reshape(-1, 2)
    ok = (_margins(an, assembly, _chart_to_twist(ab, basis, ell)) >= min_margin)
    ok = ok.reshape(n_rays, radial_samples)
    first_bad = np.where(ok.all(axis=1), radial_samples, np.argmin(ok, axis=1))
    reach = np.where(first_bad > 0, r[np.maximum(first_bad - 1, 0)], 0.25 * r[0])
    poly = _hull(reach[:, None] * dirs)

    if not ok[:, 0].any():  # no P twist off c at all: only the straight push along c
        return _line(assembly, ts, ell, min_margin, an, theta0)

    # 3. certify, shrinking the failing fan triangles
    for _ in range(MAX_SHRINK_ROUNDS):
        pts, tri = _fan_samples(poly, per_edge=12, rings=6)
        m = _margins(an, assembly, _chart_to_twist(pts, basis, ell))
        bad = m < min_margin
        if not bad.any():
            break
        k = len(poly)
        hit = np.zeros(k, bool)
        hit[tri[bad]] = True
        hit[(tri[bad] + 1) % k] = True
        poly = _hull(np.where(hit[:, None], SHRINK * poly, poly))
    else:
        raise NoStableMotion("could not certify a control cone inside the P set after "
                             f"{MAX_SHRINK_ROUNDS} shrinking rounds")
    n_cert = len(pts)
    cert_margin = float(m.min())

    # 4. report
    rev_m = _margins(an, assembly, -_chart_to_twist(pts, basis, ell))
    reverse = bool(np.all(rev_m >= min_margin))
    if reverse:
        cert_margin = min(cert_margin, float(rev_m.min()))
        n_cert *= 2
    gens = _chart_to_twist(poly, basis, ell)
    bnd, _ = _fan_samples(poly, per_edge=64, rings=1)
    bt = _chart_to_twist(bnd, basis, ell)
    radius = np.linalg.norm(bt[:, :2], axis=1) / np.maximum(np.abs(bt[:, 2]), 1e-300)
    turning = tuple(float(radius[bt[:, 2] * s > 1e-12].min(initial=np.inf)) for s in (-1, 1))
    cs = ControlSet(kind="cone", generators=_ro(gens), center=_ro(c), polygon=_ro(poly),
                    basis=_ro(basis), length_scale=ell, reverse=reverse,
                    min_turning_radius=turning, coverage=float("nan"),
                    certified_margin=cert_margin, n_certified=int(n_cert),
                    translation_kind=ts.kind)
    return dataclasses.replace(cs, coverage=_coverage(cs, assembly, an, min_margin))


def _coverage(cs: ControlSet, assembly, an, min_margin) -> float:
    s = _fibonacci_sphere(COVERAGE_SAMPLES)
    t = np.column_stack([s[:, 0], s[:, 1], s[:, 2] / cs.length_scale])
    p = _margins(an, assembly, t) > 0
    if not p.any():
        return 0.0
    return float(np.count_nonzero(p & cs.contains(t)) / np.count_nonzero(p))


def _line(assembly, ts, ell, min_margin, an, theta0=None) -> ControlSet:
    """Straight pushes only: along ``d`` and, when also P, along ``-d`` (``reverse``)."""
    a = float(ts.intervals[0][0]) if theta0 is None else float(theta0)
    d = translation_twist([a, a + np.pi])
    m = _margins(an, assembly, d)
    if not m[0] >= min_margin:
        raise NoStableMotion("the P translation has too small a margin "
                             f"(< {min_margin:g}) to plan with")
    reverse = bool(m[1] >= min_margin)
    c, e1 = d[0], np.array([-d[0, 1], d[0, 0], 0.0])
    basis = np.array([c, e1, [0.0, 0.0, 1.0]])
    return ControlSet(kind="line", generators=_ro(d if reverse else d[:1]), center=_ro(c),
                      polygon=_ro(np.zeros((1, 2))), basis=_ro(basis), length_scale=ell,
                      reverse=reverse, min_turning_radius=(math.inf, math.inf), coverage=1.0,
                      certified_margin=float(m[: 2 if reverse else 1].min()),
                      n_certified=2 if reverse else 1, translation_kind=ts.kind)


def _ro(a) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


def nearest_certified_twist(control_set: ControlSet, twist, *, solver: str = "proxqp"
                            ) -> np.ndarray:
    """The twist of the control set nearest to ``twist`` (3,), with the same speed scaling.

    A QP in the generator weights ``lam >= 0``: minimize ``|S (G^T lam) - S t|^2`` with ``S``
    the velocity-sphere scaling ``diag(1, 1, l)``, solved through qpsolvers with proxsuite's
    ProxQP (``solver="proxqp"``) by default. With reverse allowed the negated cone is tried
    too and the nearer result kept. The result is scaled to the speed limits like
    :meth:`ControlSet.control`.
    """
    from qpsolvers import solve_qp  # noqa: PLC0415

    t = np.asarray(twist, dtype=float).reshape(3)
    ell = control_set.length_scale
    G = _scaled(control_set.generators, ell).T  # (3, k)
    target = _scaled(t, ell)[0]
    if control_set.kind == "line":
        G = G[:, :1]
    best, best_d = None, np.inf
    for sign in ((1.0, -1.0) if control_set.reverse else (1.0,)):
        Gs = sign * G
        P = Gs.T @ Gs + 1e-12 * np.eye(Gs.shape[1])
        q = -Gs.T @ target
        k = Gs.shape[1]
        lam = solve_qp(P, q, G=-np.eye(k), h=np.zeros(k), solver=solver)
        if lam is None:
            continue
        s = Gs @ np.maximum(lam, 0.0)
        d = float(np.linalg.norm(s - target))
        if d < best_d:
            best, best_d = s, d
    if best is None or np.linalg.norm(best) < 1e-12:
        best = _scaled(control_set.generators[:1], ell)[0]  # the whole cone is "behind" t
    out = np.array([best[0], best[1], best[2] / ell])
    return scale_to_speed(out, control_set.speed_linear, control_set.speed_angular)[0]


def turning_radii(cs: ControlSet) -> tuple[float, float]:
    """(clockwise, counter-clockwise) least turning radius of the cone's boundary, from its
    polygon alone (as :func:`build_control_set` computes it); (inf, inf) for a line."""
    if cs.kind == "line":
        return (math.inf, math.inf)
    bnd, _ = _fan_samples(np.asarray(cs.polygon), per_edge=64, rings=1)
    bt = _chart_to_twist(bnd, np.asarray(cs.basis), cs.length_scale)
    radius = np.linalg.norm(bt[:, :2], axis=1) / np.maximum(np.abs(bt[:, 2]), 1e-300)
    return tuple(float(radius[bt[:, 2] * s > 1e-12].min(initial=np.inf)) for s in (-1, 1))


def recertify_problem(cs: ControlSet, assembly: Assembly, min_margin: float, margins,
                      *, coverage: bool = True) -> str | None:
    """Why a control set read from a cache does not hold what it claims, or None (issue 20,
    High-2: re-certify what is loaded, trust nothing but the assembly). ``margins(twists)``
    labels twists now. Re-derived and compared: the certification samples of the cone (the
    fan of :func:`build_control_set`, and their negations with ``reverse``) keep
    ``min_margin``, ``certified_margin`` is not above their least margin, ``n_certified``
    counts them, the turning radii are those of the polygon, and (``coverage``: built with
    the plain labels) the coverage is recomputed."""
    if cs.kind == "cone":
        pts, _ = _fan_samples(np.asarray(cs.polygon), per_edge=12, rings=6)
        t = _chart_to_twist(pts, np.asarray(cs.basis), cs.length_scale)
        t = np.vstack([t, -t]) if cs.reverse else t
        n_cert = len(t)
    else:
        t = np.asarray(cs.generators)
        n_cert = 2 if cs.reverse else 1
    m = np.asarray(margins(t), dtype=float)
    if not np.all(m >= min_margin * (1 - 1e-9)):
        return "a certified sample of the cone is not P with the required margin (re-labelled)"
    if cs.certified_margin > float(m.min()) * (1 + 1e-9) + 1e-12:
        return "the certified margin is larger than the re-labelled samples' least margin"
    if cs.n_certified != n_cert:
        return f"n_certified is {cs.n_certified}, the cone has {n_cert} certification samples"
    want = turning_radii(cs)
    if not all((a == b) or math.isclose(a, b, rel_tol=1e-9) for a, b in
               zip(cs.min_turning_radius, want, strict=True)):
        return (f"min_turning_radius {cs.min_turning_radius} is not the polygon's "
                f"({want[0]:.6g}, {want[1]:.6g})")
    if coverage:
        cover = 1.0 if cs.kind == "line" else _coverage(cs, assembly, _FromMargins(margins),
                                                        min_margin)
        if not math.isclose(cs.coverage, cover, abs_tol=1e-12):
            return f"coverage {cs.coverage:.6g} is not the re-measured {cover:.6g}"
    return None


class _FromMargins:
    """An analyzer from a margins function (for :func:`_coverage` on re-certification)."""

    def __init__(self, margins):
        self._m = margins

    def margins(self, assembly, twists) -> np.ndarray:
        return np.asarray(self._m(twists), dtype=float)
