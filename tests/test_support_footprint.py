"""The footprint support model is sound (docs/derivations.md, Section 4).

* Its direct support-function bounds and its 24-corner polytope contain the exact support
  wrench set: every value is at least the dense LP's (the concave envelope over many points
  of the support area, CM fixed), and true pressure wrenches (random tripods holding the CM,
  k-point LP supports) lie in the corner hull and under every direct bound. Random convex
  and star-shaped polygons, CORs near, far and inside the area, both senses.
* No false P: on random assemblies (and the near-degenerate variants of the exactness tests)
  with every part on the footprint model, for every twist labelled P, the wrench of the
  worst pressure distribution per part (dense LP in the binding facet's direction) and of
  random tripods lies in K.
* ``support_area: disk`` is never looser than needed and the polygon is inside the disk's
  set: support values over the polygon do not exceed the disk's dense-LP values by more
  than the certified error.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely
from exactness_cases import DEGENERACIES, base_assembly, degenerate, random_twists
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog
from test_support_conservative import (
    _hull_violation,
    _lp_supports,
    _normalize,
    _points_in,
    _random_assembly,
    _random_twists,
    _triple_supports,
    _true_wrenches,
)

from stable_transport.cone import wrench_cone
from stable_transport.labels import EQ_TOL, analyze
from stable_transport.model import Assembly, Part, Pusher
from stable_transport.support import normalized_support_corners, support_values
from stable_transport.support.footprint import footprint_corners, footprint_support_values

SEEDS = st.integers(0, 2**32 - 1)
TOL = 1e-9


def _settings(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


def footprint(a: Assembly, area=None) -> Assembly:
    parts = [dataclasses.replace(p, support_model="footprint", support_area=area)
             for p in a.parts]
    return Assembly(parts, a.pusher, a.contacts, a.gravity)


def dense_points(region, rng, k=500):
    """Many points of a support area: a grid plus random points (the polygon's vertices
    too, so the LP reaches the area's extremes)."""
    poly = np.asarray(region)
    shape = shapely.Polygon(poly)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 25), np.linspace(lo[1], hi[1], 25)),
                 -1).reshape(-1, 2)
    g = g[shapely.contains_xy(shape.buffer(1e-12), g[:, 0], g[:, 1])]
    return np.concatenate([g, poly, _points_in(poly, rng, k)])


def unit_wrenches(x, twist, cm, r):
    """Normalized wrench of unit pressure at points x (K, 2) for one twist."""
    V = np.column_stack([twist[0] - twist[2] * x[:, 1], twist[1] + twist[2] * x[:, 0]])
    nv = np.linalg.norm(V, axis=1, keepdims=True)
    u = np.where(nv > 0, V / np.where(nv > 0, nv, 1.0), 0.0)
    xi = x - cm
    return np.column_stack([u, (xi[:, 0] * u[:, 1] - xi[:, 1] * u[:, 0]) / r])


def dense_lp(x, W, cm, a):
    """max over distributions on points x with centre at cm of a . E w: (value, weights)."""
    A_eq = np.vstack([np.ones(len(x)), (x - cm).T])
    res = linprog(-(W @ a), A_eq=A_eq, b_eq=[1.0, 0.0, 0.0], bounds=(0, None), method="highs")
    assert res.status == 0
    return -res.fun, res.x


@_settings(12)
@given(seed=SEEDS, convex=st.booleans())
def test_footprint_bounds_contain_dense_lp_and_true_wrenches(seed, convex):
    rng = np.random.default_rng(seed)
    a = footprint(_random_assembly(rng, convex, n=1))
    p = a.parts[0]
    t = _random_twists(rng, a.cms, a.support_radii, n_out=10, n_in=4)
    U = rng.normal(size=(8, 3))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    direct = footprint_support_values(a, 0, t, U)  # (N, 8)
    X = footprint_corners(a, 0, t)  # (N, 3, 24)
    poly_vals = np.einsum("kj,njc->nkc", U, X).max(axis=2)
    x = dense_points(p.polygon, rng)
    worst = 0.0
    for j, tw in enumerate(t):
        W = unit_wrenches(x, tw, p.cm, p.support_radius)
        for k, u in enumerate(U):
            v, _ = dense_lp(x, W, p.cm, u)
            worst = min(worst, direct[j, k] - v, poly_vals[j, k] - v)
    assert worst >= -TOL, f"a bound below the dense LP by {-worst:.3g}"
    # true pressure distributions: tripods holding the CM and k-point LP supports
    f = float(a.f_max[0])
    for pts, wts in (_triple_supports(p.polygon, p.cm, rng, 40),
                     _lp_supports(p.polygon, p.cm, rng, 10, 8)):
        w = _normalize(_true_wrenches(t, pts, wts, f), p.cm, f, p.support_radius)  # (N, D, 3)
        assert (np.einsum("kj,ndj->ndk", U, w) <= direct[:, None, :] + TOL).all()
        viol = max(float(_hull_violation(X[j].T, w[j]).max()) for j in range(len(t)))
        assert viol <= 1e-7, f"a true wrench outside the 24-corner hull by {viol:.3g}"


@_settings(6)
@given(seed=SEEDS)
def test_disk_area_contains_the_polygons_dense_values(seed):
    """The disk of radius r holds the polygon, so its exact set holds the polygon's: the
    disk model's bounds are at least the polygon's dense-LP values."""
    rng = np.random.default_rng(seed)
    a = _random_assembly(rng, True, n=1)
    disk = footprint(a, "disk")
    p = a.parts[0]
    t = _random_twists(rng, a.cms, a.support_radii, n_out=8, n_in=2)
    U = rng.normal(size=(6, 3))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    direct = footprint_support_values(disk, 0, t, U)
    x = dense_points(p.polygon, rng, 200)
    for j, tw in enumerate(t):
        W = unit_wrenches(x, tw, p.cm, p.support_radius)
        for k, u in enumerate(U):
            assert direct[j, k] >= dense_lp(x, W, p.cm, u)[0] - TOL


def _in_cone(cone, z) -> bool:
    """Stacked normalized wrench z inside K (facets, equality rows), to float tolerance."""
    if cone.N.shape[1] and np.abs(z @ cone.N).max() > 1e-7:
        return False
    return cone.A is None or not len(cone.A) or float((cone.facet_plan.W @ z).max()) <= 1e-7


def _check_no_false_p(a: Assembly, t: np.ndarray, rng) -> int:
    res = analyze(a, t)
    cone = wrench_cone(a)
    P = np.flatnonzero(res.labels == "P")
    pts = [dense_points(p.polygon, rng, 150) for p in a.parts]
    Wf = cone.facet_plan.W if cone.A is not None and len(cone.A) else np.zeros((0, 3 * a.n_parts))
    for j in P[:12]:
        tw = t[j]
        Ws = [unit_wrenches(pts[i], tw, p.cm, p.support_radius) for i, p in enumerate(a.parts)]
        # the worst distribution per part for the facets nearest to binding
        z0 = np.concatenate([W.mean(axis=0) for W in Ws])
        rows = np.argsort(-(Wf @ z0))[:3] if len(Wf) else []
        cases = []
        for f in rows:
            parts = []
            for i, p in enumerate(a.parts):
                ai = Wf[f, 3 * i:3 * i + 3]
                if not np.any(ai):
                    parts.append(Ws[i].mean(axis=0))
                    continue
                _, wts = dense_lp(pts[i], Ws[i], p.cm, ai)
                parts.append(wts @ Ws[i])
            cases.append(np.concatenate(parts))
        for _ in range(6):  # random tripods
            parts = []
            for p in a.parts:
                tp, tw3 = _triple_supports(p.polygon, p.cm, rng, 1)
                parts.append(tw3[0] @ unit_wrenches(tp[0], tw, p.cm, p.support_radius))
            cases.append(np.concatenate(parts))
        for z in cases:
            assert _in_cone(cone, z), f"false P at twist {tw}: a support wrench outside K"
    return len(P)


@_settings(10)
@given(seed=SEEDS, n=st.integers(1, 3))
def test_no_false_p_on_random_assemblies(seed, n):
    rng = np.random.default_rng(seed)
    a = footprint(base_assembly(rng, n))
    t = random_twists(rng, a, 40, 4)
    _check_no_false_p(a, t, rng)


@_settings(10)
@given(seed=SEEDS, kind=st.sampled_from(DEGENERACIES))
def test_no_false_p_on_near_degenerate_cases(seed, kind):
    rng = np.random.default_rng(seed)
    a = footprint(degenerate(base_assembly(rng, int(rng.integers(1, 4))), rng, kind))
    t = random_twists(rng, a, 30, 4)
    _check_no_false_p(a, t, rng)


def test_fence_block_footprint_gains_p_without_losing_soundness():
    """A 4 x 1 block on a frictional fence: every twist P under the paper's model is P or U
    under the footprint (never I: the footprint's set lies inside the disk's), and the
    footprint finds at least as many P."""
    block = Part("block", [[0, 0], [4, 0], [4, 1], [0, 1]], mass=1.0, mu_support=0.5)
    fence = Pusher([[-1, -1], [5, -1], [5, 0], [-1, 0]])
    from stable_transport.model import Contact
    a = Assembly([block], fence, [Contact(0, -1, [0, 0], [0, 1], 0.5),
                                  Contact(0, -1, [4, 0], [0, 1], 0.5)])
    rng = np.random.default_rng(3)
    cor = rng.uniform(-30, 30, (400, 2))
    s = rng.choice([-1.0, 1.0], 400)
    t = np.column_stack([s * cor[:, 1], -s * cor[:, 0], s])
    lp, lf = analyze(a, t).labels, analyze(footprint(a), t).labels
    assert (lf == "P").sum() >= (lp == "P").sum()
    assert not np.any((lp == "P") & (lf == "I"))
    assert not np.any((lp == "I") & (lf == "P"))


def test_translations_are_exact_and_models_share_corners_shape():
    rng = np.random.default_rng(0)
    a = footprint(base_assembly(rng, 2))
    t = np.array([[1.0, 0.2, 0.0], [0.0, -1.0, 0.0], [3.0, 1.0, 0.5]])
    X = normalized_support_corners(a, t)
    assert X.shape == (3, 2, 3, 24)
    d = t[:2, :2] / np.linalg.norm(t[:2, :2], axis=1, keepdims=True)
    np.testing.assert_allclose(X[:2, :, :2, :], np.broadcast_to(d[:, None, :, None],
                                                                (2, 2, 2, 24)))
    np.testing.assert_allclose(X[:2, :, 2, :], 0.0)
    sv = support_values(a, t)
    assert sv is not None and sv.parts == (0, 1)
    assert support_values(base_assembly(rng, 2), t) is None


@pytest.mark.parametrize("area", [None, "disk"])
def test_footprint_is_odd_in_the_twist_and_scale_free(area):
    rng = np.random.default_rng(1)
    a = footprint(_random_assembly(rng, False, n=1), area)
    t = _random_twists(rng, a.cms, a.support_radii, n_out=6, n_in=2)
    U = rng.normal(size=(5, 3))
    h = footprint_support_values(a, 0, t, U)
    np.testing.assert_allclose(footprint_support_values(a, 0, 7.0 * t, U), h, atol=1e-9)
    # ccw about the same COR: the support set is negated, so h(a) becomes h(-a)
    np.testing.assert_allclose(footprint_support_values(a, 0, -t, -U), h, atol=1e-9)
    assert EQ_TOL > 0


def test_mixed_models_sum_both_kinds_of_parts():
    """A part on the paper model beside footprint parts: every facet row's sum takes the
    paper part's corner maximum and the footprint parts' direct bounds (each part once)."""
    from stable_transport.labels import _sum_max_min

    rng = np.random.default_rng(11)
    a = base_assembly(rng, 3)
    parts = list(a.parts)
    parts[1] = dataclasses.replace(parts[1], support_model="footprint")
    mixed = Assembly(parts, a.pusher, a.contacts, a.gravity)
    t = random_twists(rng, mixed, 20, 2)
    cone = wrench_cone(mixed)
    plan = cone.facet_plan
    Xn = normalized_support_corners(mixed, t)
    hmax, hmin = _sum_max_min(plan, Xn, support_values(mixed, t))
    want_max = np.zeros_like(hmax)
    want_min = np.zeros_like(hmin)
    for i in range(3):
        u = plan.dirs[i]
        if i == 1:
            hi = footprint_support_values(mixed, 1, t, u)[:, plan.index[i]]
            lo = -footprint_support_values(mixed, 1, t, -u)[:, plan.index[i]]
        else:
            v = np.einsum("kj,njc->nkc", u, Xn[:, i])
            hi, lo = v.max(axis=2)[:, plan.index[i]], v.min(axis=2)[:, plan.index[i]]
        want_max += hi * plan.scale[i]
        want_min += lo * plan.scale[i]
    np.testing.assert_allclose(hmax, want_max, atol=1e-12)
    np.testing.assert_allclose(hmin, want_min, atol=1e-12)
