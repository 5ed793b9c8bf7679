"""Section IV is conservative: true support wrenches lie in the 8-corner polyhedron.

Independent checks of ``stable_transport.support``:

* the printed formulas of Section IV (alpha_min, bounds (1) and (2)) against a brute-force
  sweep of the dipod angle beta (docs/derivations.md, Section 3);
* random simple polygons (convex and star-shaped non-convex), CM at the centroid, random CORs
  (both senses, every direction, distances r*1.0001 .. 50 r and inside r); support pressure
  distributions over the *actual polygon* with their centre of pressure at the CM (random point
  triples whose triangle holds the CM, barycentric weights; random k-point supports whose
  weights an LP finds). Each support force is ``mu_s m g w_k`` along the point's velocity;
  torque about the assembly origin. Every such wrench must lie in the convex hull of the 8
  corners returned by ``support_corners`` (hull membership, not the separate bounds (1)-(3));
* translations give the single wrench ``f_max [d_x, d_y, c x d]``.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog, minimize_scalar
from scipy.spatial import ConvexHull, QhullError

from stable_transport.model import Assembly, Part, Pusher
from stable_transport.support import support_corners

HULL_TOL = 1e-7
"""Membership tolerance in normalized wrench units (force / f_max, moment / (f_max r))."""

# --------------------------------------------------------------------------- Section IV sweep


def _dipod(beta, r, d):
    """Dipod of Section IV-C, f_max = 1: feet at +-r(cos b, sin b), COR (d, 0), clockwise.

    Returns the total force (..., 2), the moment about the CM (...) and phi(beta)."""
    p1 = np.stack([r * np.cos(beta), r * np.sin(beta)], -1)
    f1 = np.stack([r * np.sin(beta), d - r * np.cos(beta)], -1)  # velocity of foot 1
    f2 = np.stack([-r * np.sin(beta), d + r * np.cos(beta)], -1)  # velocity of foot 2
    u1 = f1 / np.linalg.norm(f1, axis=-1, keepdims=True)
    u2 = f2 / np.linalg.norm(f2, axis=-1, keepdims=True)
    force = 0.5 * (u1 + u2)
    tau = 0.5 * ((p1[..., 0] * u1[..., 1] - p1[..., 1] * u1[..., 0])
                 - (p1[..., 0] * u2[..., 1] - p1[..., 1] * u2[..., 0]))
    phi = 0.5 * (np.arctan2(f1[..., 1], f1[..., 0]) + np.arctan2(f2[..., 1], f2[..., 0]))
    return force, tau, phi


def _alpha_min_printed(r, d):
    """The paper's printed alpha_min (Section IV-C), typed in independently."""
    c = np.sqrt(r * r + d * d) / (d * np.sqrt(2.0))
    s = np.sqrt(1.0 - (r * r + d * d) / (2.0 * d * d))
    return 0.5 * np.arctan2(d + r * c, -r * s) + 0.5 * np.arctan2(d - r * c, r * s)


@pytest.mark.parametrize("d_over_r", [1.0001, 1.001, 1.01, 1.1, 1.5, 2.0, 3.0, 10.0, 50.0, 1e3])
def test_section_iv_formulas_match_dipod_sweep(d_over_r):
    r = 0.7
    d = d_over_r * r
    beta = np.linspace(-np.pi, np.pi, 400_001)
    force, tau, phi = _dipod(beta, r, d)
    mag = np.linalg.norm(force, axis=-1)
    angle = np.arctan2(force[:, 1], force[:, 0])
    ratio = tau / mag
    # phi(beta) is the angle of the total force (equal foot forces, both in the upper half)
    np.testing.assert_allclose(phi, angle, atol=1e-12)
    a = _alpha_min_printed(r, d)
    # the grid never goes below the formula, and a local refinement reaches it
    assert phi.min() >= a - 1e-12 and phi.max() <= np.pi - a + 1e-12
    h = beta[1] - beta[0]
    k = int(np.argmin(phi))
    fine = minimize_scalar(lambda b: float(_dipod(np.array(b), r, d)[2]),
                           bounds=(beta[k] - h, beta[k] + h), method="bounded",
                           options={"xatol": 1e-13})
    assert abs(fine.fun - a) < 1e-10
    assert abs(phi.max() - (np.pi - a)) < 1e-8
    # the minimizer is beta* = acos(+sqrt(r^2+d^2)/(d sqrt 2)) (or beta* - pi, the same dipod)
    b_star = np.arccos(np.sqrt(r * r + d * d) / (d * np.sqrt(2.0)))
    assert abs(_dipod(np.array(b_star), r, d)[2] - a) < 1e-12
    # bound (1): min |f| = f_max / sqrt(1 + (r/d)^2), max = f_max
    assert abs(mag.min() - 1.0 / np.sqrt(1.0 + (r / d) ** 2)) < 1e-9
    assert abs(mag.max() - 1.0) < 1e-12
    # bound (2): -r^2/d <= s_z / |f| <= 0
    assert abs(ratio.min() + r * r / d) < 1e-9
    assert -1e-12 < ratio.max() < 1e-9


def test_lead_alpha_min_matches_printed_formula():
    from stable_transport.support import alpha_min

    r = np.array([1.0, 1.0, 2.0, 0.3])
    d = np.array([1.0001, 2.0, 7.0, 100.0])
    np.testing.assert_allclose(alpha_min(r, d), _alpha_min_printed(r, d), atol=1e-13)


# --------------------------------------------------------------------------- random parts


def _random_polygon(rng: np.random.Generator, convex: bool) -> np.ndarray:
    """A random simple polygon: convex hull of random points, or star-shaped non-convex."""
    if convex:
        while True:
            pts = rng.uniform(-1.0, 1.0, (int(rng.integers(4, 12)), 2)) * rng.uniform(0.3, 2, 2)
            hull = shapely.convex_hull(shapely.MultiPoint(pts))
            if hull.geom_type == "Polygon" and hull.area > 0.05:
                return np.array(hull.exterior.coords)[:-1]
    k = int(rng.integers(5, 13))
    ang = (np.arange(k) + rng.uniform(0.05, 0.95, k)) * (2 * np.pi / k)  # increasing
    rad = rng.uniform(0.25, 1.0, k)
    poly = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]) * rng.uniform(0.5, 2.0)
    assert shapely.Polygon(poly).is_valid
    return poly


def _random_assembly(rng: np.random.Generator, convex: bool, n: int = 2) -> Assembly:
    parts = []
    for i in range(n):
        poly = _random_polygon(rng, convex) + rng.uniform(-3, 3, 2)
        parts.append(Part(f"p{i}", poly, mass=float(rng.uniform(0.1, 5)),
                          mu_support=float(rng.uniform(0.1, 1.0))))
    pusher = Pusher([[-10, -10], [-9, -10], [-9, -9]])
    return Assembly(parts, pusher, (), gravity=float(rng.uniform(1, 10)))


def _points_in(poly: np.ndarray, rng: np.random.Generator, k: int) -> np.ndarray:
    """k uniform random points in a polygon (rejection sampling)."""
    shape = shapely.Polygon(poly)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    out = []
    while sum(len(o) for o in out) < k:
        p = rng.uniform(lo, hi, (4 * k, 2))
        out.append(p[shapely.contains_xy(shape, p[:, 0], p[:, 1])])
    return np.concatenate(out)[:k]


def _triple_supports(poly, cm, rng, count):
    """Random point triples in the polygon whose triangle holds the CM; barycentric weights."""
    pts, wts = [], []
    while len(pts) < count:
        p = _points_in(poly, rng, 3 * 4 * count).reshape(-1, 3, 2)
        A = np.concatenate([np.swapaxes(p, 1, 2), np.ones((len(p), 1, 3))], axis=1)
        ok = np.abs(np.linalg.det(A)) > 1e-9
        lam = np.linalg.solve(A[ok], np.broadcast_to(np.r_[cm, 1.0], (ok.sum(), 3))[..., None])
        lam = lam[..., 0]
        good = np.all(lam >= 0, axis=1)
        pts += list(p[ok][good])
        wts += list(lam[good])
    return np.array(pts[:count]), np.array(wts[:count])


def _lp_supports(poly, cm, rng, count, k):
    """Random k-point supports: an LP finds weights w >= 0, sum 1, sum w p = CM, maximizing
    the smallest weight (plus a random tilt) so the pressure spreads over all k points."""
    pts, wts = [], []
    while len(pts) < count:
        p = _points_in(poly, rng, k)
        # variables (w_1..w_k, z): min -z + eps c.w ; z - w_i <= 0
        c = np.r_[1e-3 * rng.uniform(-1, 1, k), -1.0]
        A_ub = np.hstack([-np.eye(k), np.ones((k, 1))])
        A_eq = np.vstack([np.r_[np.ones(k), 0.0], np.hstack([p.T, np.zeros((2, 1))])])
        res = linprog(c, A_ub=A_ub, b_ub=np.zeros(k), A_eq=A_eq, b_eq=np.r_[1.0, cm],
                      bounds=[(0, None)] * k + [(None, None)], method="highs")
        if res.status == 0:
            w = np.clip(res.x[:k], 0, None)
            pts.append(p)
            wts.append(w / w.sum())
    return np.array(pts), np.array(wts)


def _true_wrenches(twists, pts, wts, f_max):
    """Support wrenches (part on plane) of supports (D, K, 2) with weights (D, K) for twists
    (N, 3): sum_k f_max w_k v(p_k)/|v(p_k)|, torque about the assembly origin. (N, D, 3)."""
    vx, vy, w = (twists[:, j][:, None, None] for j in range(3))
    px, py = pts[None, ..., 0], pts[None, ..., 1]
    ux, uy = vx - w * py, vy + w * px
    speed = np.hypot(ux, uy)
    ok = speed > 1e-12 * np.max(speed)
    safe = np.where(ok, speed, 1.0)
    ux, uy = np.where(ok, ux / safe, 0.0), np.where(ok, uy / safe, 0.0)
    fx, fy = f_max * wts[None] * ux, f_max * wts[None] * uy
    tau = px * fy - py * fx
    return np.stack([fx.sum(-1), fy.sum(-1), tau.sum(-1)], axis=-1)


def _normalize(w, cm, f_max, r):
    """(..., 3) assembly-frame wrenches -> (f/f_max, tau_cm/(f_max r)): an affine map, so hull
    membership is unchanged and tolerances become unit-free."""
    tau_cm = w[..., 2] - (cm[0] * w[..., 1] - cm[1] * w[..., 0])
    return np.stack([w[..., 0] / f_max, w[..., 1] / f_max, tau_cm / (f_max * r)], axis=-1)


def _hull_violation(corners: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Largest facet violation of points x (D, 3) for the hull of corners (8, 3)."""
    try:
        hull = ConvexHull(corners)
    except QhullError:  # degenerate corners: LP distance instead
        return np.array([_lp_distance(corners, xi) for xi in x])
    E = hull.equations
    return (x @ E[:, :3].T + E[:, 3]).max(axis=1)


def _lp_distance(corners, x):
    """min t : |sum_k a_k s^k - x|_inf <= t, a in the simplex."""
    K = len(corners)
    A = np.vstack([np.hstack([corners.T, -np.ones((3, 1))]),
                   np.hstack([-corners.T, -np.ones((3, 1))])])
    res = linprog(np.r_[np.zeros(K), 1.0], A_ub=A, b_ub=np.r_[x, -x],
                  A_eq=np.r_[np.ones(K), 0.0][None], b_eq=[1.0], bounds=[(0, None)] * (K + 1),
                  method="highs")
    assert res.status == 0
    return res.fun


def _random_twists(rng, cms, radii, n_out=24, n_in=6):
    """Twists about random CORs around each part: distances r(1.0001 .. 50) and inside r,
    every direction, both senses, random positive speed scale."""
    twists = []
    for c, r in zip(cms, radii, strict=True):
        rho = np.r_[1.0001, 1.001, 1.01, np.exp(rng.uniform(np.log(1.0001), np.log(50), n_out - 3)),
                    rng.uniform(0.0, 1.0, n_in)]
        psi = rng.uniform(0, 2 * np.pi, len(rho))
        cor = c + (rho * r)[:, None] * np.column_stack([np.cos(psi), np.sin(psi)])
        w = rng.choice([-1.0, 1.0], len(rho)) * np.exp(rng.uniform(-2, 2, len(rho)))
        twists.append(np.column_stack([w * cor[:, 1], -w * cor[:, 0], w]))
    return np.concatenate(twists)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), convex=st.booleans())
def test_true_support_wrenches_inside_corner_hull(seed, convex):
    rng = np.random.default_rng(seed)
    asm = _random_assembly(rng, convex)
    twists = _random_twists(rng, asm.cms, asm.support_radii)
    corners = support_corners(asm, twists)
    assert corners.shape == (len(twists), asm.n_parts, 3, 8)
    for i, part in enumerate(asm.parts):
        pt, wt = _triple_supports(part.polygon, part.cm, rng, 150)
        pl, wl = _lp_supports(part.polygon, part.cm, rng, 4, int(rng.integers(6, 14)))
        f, c, r = asm.f_max[i], part.cm, part.support_radius
        true = np.concatenate([_true_wrenches(twists, pt, wt, f),
                               _true_wrenches(twists, pl, wl, f)], axis=1)  # (N, D, 3)
        true_n = _normalize(true, c, f, r)
        corn_n = _normalize(np.swapaxes(corners[:, i], 1, 2), c, f, r)  # (N, 8, 3)
        for j in range(len(twists)):
            viol = _hull_violation(corn_n[j], true_n[j])
            assert viol.max() <= HULL_TOL, (
                f"part {i}, twist {twists[j]}: support wrench outside the corner hull by "
                f"{viol.max():.3g} (normalized); COR distance / r = "
                f"{np.linalg.norm(np.array([-twists[j, 1], twists[j, 0]]) / twists[j, 2] - c) / r}")


@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1))
def test_corners_scale_free_and_odd_in_the_twist(seed):
    """Corners depend on the COR and sense only: positive speed scaling changes nothing,
    reversing the twist negates every corner (Section IV: ccw is the negative of cw)."""
    rng = np.random.default_rng(seed)
    asm = _random_assembly(rng, bool(rng.integers(2)))
    t = _random_twists(rng, asm.cms, asm.support_radii, 8, 2)
    t = np.concatenate([t, np.column_stack([rng.normal(size=(4, 2)), np.zeros(4)])])
    c = support_corners(asm, t)
    np.testing.assert_allclose(support_corners(asm, 3.7 * t), c, rtol=1e-9, atol=1e-9)
    # as sets of corners (the order of the 8 may change, e.g. for the symmetric box inside r)
    np.testing.assert_allclose(_sorted_corners(support_corners(asm, -t)), _sorted_corners(-c),
                               rtol=1e-9, atol=1e-9)


def _sorted_corners(c: np.ndarray) -> np.ndarray:
    """(N, n, 3, 8) corners with the 8 columns in a canonical order."""
    key = np.einsum("j,Nnjk->Nnk", np.array([1.0, np.pi, np.e]), np.round(c, 9))
    order = np.argsort(key, axis=-1)
    return np.take_along_axis(c, order[:, :, None, :], axis=-1)


@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), convex=st.booleans())
def test_translation_support_wrench_is_unique(seed, convex):
    rng = np.random.default_rng(seed)
    asm = _random_assembly(rng, convex)
    ang = rng.uniform(0, 2 * np.pi, 16)
    speed = np.exp(rng.uniform(-3, 3, 16))
    t = np.column_stack([speed * np.cos(ang), speed * np.sin(ang), np.zeros(16)])
    corners = support_corners(asm, t)
    d = np.column_stack([np.cos(ang), np.sin(ang)])
    for i, part in enumerate(asm.parts):
        cx, cy = part.cm
        want = asm.f_max[i] * np.column_stack([d, cx * d[:, 1] - cy * d[:, 0]])  # (N, 3)
        np.testing.assert_allclose(corners[:, i], np.repeat(want[:, :, None], 8, axis=2),
                                   rtol=1e-12, atol=1e-12 * asm.f_max[i] * (1 + abs(cx) + abs(cy)))
        # and every true support distribution gives exactly that wrench
        pt, wt = _triple_supports(part.polygon, part.cm, rng, 20)
        true = _true_wrenches(t, pt, wt, asm.f_max[i])
        np.testing.assert_allclose(true, np.repeat(want[:, None], 20, axis=1),
                                   atol=1e-9 * asm.f_max[i] * (1 + abs(cx) + abs(cy)))
