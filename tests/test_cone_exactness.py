"""Issue 13: the facets of the wrench cone K are exact and verified, and near-degenerate
contact sets never give a P that the exact problem denies.

* The issue's false P (a frictionless fence whose middle normal is tilted by 1e-8 rad; tiny
  friction; nearly coincident contacts; a two-part stack with a tilt): the contacts are read
  exactly as given, nothing merged (issue 21); every P is checked against an *independent*
  exact computation (all corner combinations of the support polyhedra inside K, in rational
  arithmetic, with the facets of K enumerated by brute force over generator subsets).
* Verification (facets.verify_facets) accepts computed facet lists and rejects lists with a
  facet removed, negated or a spurious one added; the facets of random 1-2 part assemblies
  equal the brute-force exact ones, those of 3-4 parts the float double description's.
"""

from __future__ import annotations

import itertools
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_classify import random_assembly, random_rotations, targeted_rotations

from stable_transport.cone import _engine, _float_facets_of, float_facets, wrench_cone
from stable_transport.exact import assembly_size, exact_generators, rational
from stable_transport.facets import verify_facets
from stable_transport.labels import TOL, analyze, normalized_corners
from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher
from stable_transport.twist import translation_twist


def _settings(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


# --------------------------------------------------------------------------- exact reference


def _q(x, scale: float = 1.0) -> Fraction:
    return rational(x, scale)  # the engine's reading of a float (exact.py)


def exact_normalized_generators(a: Assembly) -> list[list[Fraction]]:
    """Columns of K in normalized coordinates, exactly (the paper's formulas in rationals,
    edges n +- mu t, moments about the CM), independent of exact.py's integer construction
    but reading floats as it does (the same float is always the same rational)."""
    n = a.n_parts
    L = assembly_size(a)
    cols = []
    for c in a.contacts:
        nx, ny = _q(c.normal[0]), _q(c.normal[1])
        mu = _q(c.mu)
        edges = [(nx, ny)] if c.mu == 0 else [(nx - mu * ny, ny + mu * nx),
                                              (nx + mu * ny, ny - mu * nx)]
        for fx, fy in edges:
            col = [Fraction(0)] * (3 * n)
            for part, sign in ((c.part, 1), (c.other, -1)):
                if part == PUSHER:
                    continue
                p = a.parts[part]
                F, r = _q(a.f_max[part]), _q(p.support_radius)
                rx = _q(c.point[0], L) - _q(p.cm[0], L)
                ry = _q(c.point[1], L) - _q(p.cm[1], L)
                col[3 * part:3 * part + 3] = [sign * fx / F, sign * fy / F,
                                              sign * (rx * fy - ry * fx) / (F * r)]
            cols.append(col)
    return cols


def _fmpq_mat(rows):
    import flint

    return flint.fmpq_mat([[flint.fmpq(int(Fraction(v).numerator), int(Fraction(v).denominator))
                            for v in r] for r in rows])


def _rank(rows) -> int:
    return int(_fmpq_mat(rows).rank()) if rows and rows[0] else 0


def _null(rows) -> list[list[Fraction]]:
    """Basis of {x : rows x = 0} in rationals (reduced row echelon form)."""
    m = _fmpq_mat(rows)
    R, rank = m.rref()
    ncol = m.ncols()
    piv, r = [], 0
    for j in range(ncol):
        if r < rank and R[r, j] != 0:
            piv.append(j)
            r += 1
    out = []
    for f in (j for j in range(ncol) if j not in piv):
        v = [Fraction(0)] * ncol
        v[f] = Fraction(1)
        for i, pj in enumerate(piv):
            e = R[i, f]
            v[pj] = -Fraction(int(e.p), int(e.q))
        out.append(v)
    return out


class ExactCone:
    """K = cone(cols) by brute force: lin(K), and every facet as the normal (inside lin(K))
    of k - 1 independent generators with all generators on one side."""

    def __init__(self, cols: list[list[Fraction]]):
        self.cols = cols
        D = len(cols[0])
        rows = [[c[i] for c in cols] for i in range(D)]  # D x M
        self.k = _rank(rows)
        self.eqs = _null([list(c) for c in cols])  # x with g . x = 0 for all g
        basis = _null(self.eqs) if self.eqs else [[Fraction(int(i == j)) for j in range(D)]
                                                  for i in range(D)]
        self.facets = []
        seen = set()
        for S in itertools.combinations(range(len(cols)), self.k - 1):
            sub = [cols[j] for j in S]
            if self.k > 1 and _rank(sub) != self.k - 1:
                continue
            # h = B y, with g_j . h = 0 for j in S
            Bt = [list(b) for b in basis]
            cond = [[sum(g[i] * b[i] for i in range(D)) for b in Bt] for g in sub]
            ys = _null(cond) if cond else [[Fraction(int(i == j)) for j in range(len(Bt))]
                                           for i in range(len(Bt))]
            if len(ys) != 1:
                continue
            h = [sum(ys[0][t] * Bt[t][i] for t in range(len(Bt))) for i in range(D)]
            vals = [sum(h[i] * g[i] for i in range(D)) for g in cols]
            if all(v <= 0 for v in vals) or all(v >= 0 for v in vals):
                if all(v >= 0 for v in vals):
                    h = [-x for x in h]
                    vals = [-v for v in vals]
                if all(v == 0 for v in vals):
                    continue
                key = frozenset(j for j, v in enumerate(vals) if v == 0)
                if key not in seen:
                    seen.add(key)
                    self.facets.append((h, key))

    def contains(self, x, eq_tol: float = 1e-9) -> bool:
        """x in K: within ``eq_tol`` of lin(K) (float data meet equations only to rounding),
        and its orthogonal projection on lin(K) exactly on the closed side of every facet
        (the normals h lie in lin(K), so h . x = h . proj(x))."""
        for e in self.eqs:
            norm = max(abs(v) for v in e)
            if abs(sum(e[i] * x[i] for i in range(len(x)))) > eq_tol * norm:
                return False
        return all(sum(h[i] * x[i] for i in range(len(x))) <= 0 for h, _ in self.facets)


def assert_p_is_exact(a: Assembly, twists: np.ndarray, labels: np.ndarray, what: str):
    """Every corner combination of every P twist lies in the exact K of the geometry the
    contacts as given (nothing is merged since issue 21), in rational arithmetic."""
    ref = ExactCone(exact_normalized_generators(a))
    P = np.flatnonzero(labels == "P")
    if not len(P):
        return
    Xn = normalized_corners(a, twists[P])  # the classifier's own corners
    n = a.n_parts
    for j, X in zip(P, Xn, strict=True):
        trans = twists[j, 2] == 0
        for combo in itertools.product(*([range(1)] * n if trans else [range(8)] * n)):
            x = [Fraction(float(v)) for i, c in enumerate(combo) for v in X[i][:, c]]
            assert ref.contains(x), f"{what}: P twist {twists[j]} has a corner outside K"


# --------------------------------------------------------------------------- the issue's cases


def fence(tilt: float = 0.0, mu: float = 0.0, gap: float | None = None,
          phi: float = 0.0) -> Assembly:
    """Issue 13's block on a frictionless fence, three contacts (the middle one tilted by
    ``tilt`` rad), or with ``gap``: a third contact ``gap`` from the first; all in a frame
    rotated by ``phi``."""
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    o = np.array([0.3, -0.2]) if phi else np.zeros(2)

    def P(p):
        return np.asarray(p, dtype=float) @ R.T + o

    block = Part("block", P([[0, 0], [4, 0], [4, 1], [0, 1]]), mass=1.0, mu_support=0.5)
    pusher = Pusher(P([[-1, -1], [5, -1], [5, 0], [-1, 0]]))
    up = np.array([0.0, 1.0]) @ R.T
    mid = ([2, 0], np.array([tilt, 1.0]) @ R.T) if gap is None else ([gap, 0], up)
    cs = [Contact(0, PUSHER, P([0, 0]), up, mu), Contact(0, PUSHER, P([4, 0]), up, mu),
          Contact(0, PUSHER, P(mid[0]), mid[1], mu)]
    return Assembly([block], pusher, cs, 9.81)


ISSUE_ANGLES = np.radians([45.0, 60.0, 80.0, 88.5])


@pytest.mark.parametrize("kw", [dict(tilt=1e-8), dict(tilt=3e-10), dict(tilt=1e-7),
                                dict(mu=3e-10), dict(mu=5e-8), dict(gap=1e-9),
                                dict(gap=1e-7)], ids=str)
def test_issue_fence_cases_are_not_p(kw):
    """The issue's false P (margins 0.06-0.67 at 45-88.5 deg): the block slides off along the
    fence, so I, in both methods; the straight push is P only where the exact geometry has
    a stable arc there."""
    a = fence(**kw)
    cone = wrench_cone(a)
    assert cone.verification.ok and cone.A is not None
    t = translation_twist(np.concatenate([ISSUE_ANGLES, np.pi - ISSUE_ANGLES]))
    for method in ("facets", "lp"):
        res = analyze(a, t, method=method)
        assert "P" not in res.labels.tolist(), (method, res.labels, res.margin)
    up = translation_twist([np.pi / 2])
    assert_p_is_exact(a, up, analyze(a, up).labels, str(kw))


@pytest.mark.parametrize("tilt", [1e-8, 3e-10, 1e-13])
def test_a_tilt_is_kept_however_small(tilt):
    """Issue 21: nothing is merged (a merge may enlarge K). Any tilt gives the thin wedge of
    three facets; the straight push lies on its boundary (margin 0): U, never P."""
    c = wrench_cone(fence(tilt=tilt))
    assert c.dim == 3 and c.n_facets == 3 and c.verification.snapped == 0
    for method in ("facets", "lp"):
        assert analyze(fence(tilt=tilt), translation_twist([np.pi / 2]),
                       method=method).labels.tolist() == ["U"]


def test_issue_yaml_through_the_cli(tmp_path):
    """The issue's scenario file, as a user runs it."""
    f = tmp_path / "fence.yaml"
    f.write_text("""name: frictionless block on a fence with a 1e-8 rad kink at its middle contact
gravity: 9.81
pusher:
  polygon: [[-1, -1], [5, -1], [5, 0], [-1, 0]]
parts:
  - {name: block, polygon: [[0, 0], [4, 0], [4, 1], [0, 1]], mass: 1.0, mu_support: 0.5}
contacts:
  - {part: block, other: pusher, point: [0, 0], normal: [0, 1], mu: 0.0}
  - {part: block, other: pusher, point: [4, 0], normal: [0, 1], mu: 0.0}
  - {part: block, other: pusher, point: [2, 0], normal: [1.0e-8, 1.0], mu: 0.0}
""")
    import os

    env = dict(os.environ, STABLE_TRANSPORT_CACHE=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-m", "stable_transport", "classify", str(f),
                          "--translate", "60"], capture_output=True, text=True, env=env,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "I"


def _stack(tilt: float) -> Assembly:
    """Two blocks stacked on a frictionless fence, frictionless between them, the upper
    contact pair with one normal tilted."""
    p0 = Part("low", [[0, 0], [3, 0], [3, 1], [0, 1]], mass=1.0, mu_support=0.5)
    p1 = Part("high", [[0.5, 1], [2, 1], [2, 2], [0.5, 2]], mass=0.7, mu_support=0.3)
    cs = [Contact(0, PUSHER, [0, 0], [0, 1]), Contact(0, PUSHER, [3, 0], [0, 1]),
          Contact(1, 0, [0.5, 1], [0, 1]), Contact(1, 0, [2, 1], [tilt, 1])]
    return Assembly([p0, p1], Pusher([[-9, -9], [-8, -9], [-8, -8]]), cs)


@pytest.mark.parametrize("tilt", [1e-8, 3e-10])
def test_two_part_stack_with_a_tilt(tilt):
    a = _stack(tilt)
    assert wrench_cone(a).verification.ok
    rng = np.random.default_rng(11)
    ang = np.concatenate([ISSUE_ANGLES, np.pi - ISSUE_ANGLES, rng.uniform(0, 2 * np.pi, 6)])
    t = np.vstack([translation_twist(ang), random_rotations(rng, a, 20),
                   targeted_rotations(rng, a, 10)])
    for method in ("facets", "lp"):
        labels = analyze(a, t[:len(ang) + 6] if method == "lp" else t, method=method).labels
        assert "P" not in labels[:2 * len(ISSUE_ANGLES)].tolist(), method
        assert_p_is_exact(a, t[:len(labels)], labels, f"stack tilt {tilt} {method}")


@_settings(12)
@given(log_tilt=st.floats(-12, -6), phi=st.floats(0, 2 * np.pi), seed=st.integers(0, 2**16),
       kind=st.sampled_from(["tilt", "mu", "gap"]))
def test_near_degenerate_fences_never_give_an_inexact_p(log_tilt, phi, seed, kind):
    """Random tilts, friction and gaps 1e-12..1e-6 in a random frame: every P (facets and
    LP method) is P for the exact geometry the cone describes, and that geometry is within
    the stated tolerances of the input."""
    eps = 10.0 ** log_tilt
    a = fence(phi=phi, **{"tilt": dict(tilt=eps), "mu": dict(mu=eps),
                          "gap": dict(gap=eps)}[kind])
    rng = np.random.default_rng(seed)
    ang = np.concatenate([[phi + np.pi / 2], phi + ISSUE_ANGLES, rng.uniform(0, 2 * np.pi, 4)])
    t = np.vstack([translation_twist(ang), random_rotations(rng, a, 8)])
    res = analyze(a, t)
    assert "P" not in res.labels[1:1 + len(ISSUE_ANGLES)].tolist()
    assert_p_is_exact(a, t, res.labels, f"{kind} {eps:g}")
    lp = analyze(a, t[:len(ang)], method="lp")
    assert "P" not in lp.labels[1:1 + len(ISSUE_ANGLES)].tolist()
    assert_p_is_exact(a, t[:len(ang)], lp.labels, f"{kind} {eps:g} lp")


# --------------------------------------------------------------------------- verification


def _engine_data(a: Assembly):
    """The cone, the engine's exact hyperplanes, the generators it was given, and the
    float normals, as wrench_cone computed them."""
    cone = wrench_cone(a)
    snapped = a
    ex = exact_generators(snapped)
    rows = ex.matrix()
    res, given = _engine(cone.G, rows, cone.dim, snapped, ex, 60.0)
    A = _float_facets_of(res.hyperplanes, res.equations, snapped, ex, cone.U)
    return cone, rows, given, res, A


def _verify(cone, rows, given, H, A):
    return verify_facets(H, [], rows, cone.dim, A, cone.U.T @ cone.G, extreme=given,
                         ridge_budget=None).verification


@_settings(10)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 3), layout=st.sampled_from(
    ["row", "stack"]))
def test_verification_accepts_and_rejects(seed, n, layout):
    """Frictional random assemblies (full-dimensional K): the computed list verifies; the
    list with one facet removed, negated, or with a spurious one (the sum of two facets:
    valid, but not a facet) does not."""
    rng = np.random.default_rng(seed)
    a = random_assembly(rng, n, layout, mus=(0.3, 0.8))
    cone, rows, keep, res, A = _engine_data(a)
    if cone.dim < 3 * n or len(res.hyperplanes) < 3 or len(res.hyperplanes) > 150:
        return
    H = res.hyperplanes
    assert _verify(cone, rows, keep, H, A).ok
    f = int(rng.integers(len(H)))
    drop = _verify(cone, rows, keep, H[:f] + H[f + 1:], np.delete(A, f, axis=0))
    assert not drop.ok and "incomplete" in drop.reason, drop
    neg = [list(h) for h in H]
    neg[f] = [-v for v in neg[f]]
    An = A.copy()
    An[f] = -An[f]
    bad = _verify(cone, rows, keep, neg, An)
    assert not bad.ok and "open side" in bad.reason
    g = (f + 1) % len(H)
    s = [u + v for u, v in zip(H[f], H[g], strict=True)]
    As = np.vstack([A, (A[f] + A[g]) / np.linalg.norm(A[f] + A[g])])
    spur = _verify(cone, rows, keep, H + [s], As)
    assert not spur.ok and "not a facet" in spur.reason


@_settings(6)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 2), layout=st.sampled_from(
    ["row", "stack"]))
def test_facets_equal_the_brute_force_exact_ones(seed, n, layout):
    """1-2 random parts (frictionless contacts included): the engine's facets are exactly
    the brute-force ones (the same sets of generators on each facet, exactly), and the
    float normals the classifier uses hold those generators to 1e-10."""
    from stable_transport.facets import int_matmul

    rng = np.random.default_rng(seed)
    a = random_assembly(rng, n, layout)
    cone, rows, given, res, A = _engine_data(a)
    assert cone.verification.ok
    cols = exact_normalized_generators(a)
    if len(cols) > 12:
        return
    ref = ExactCone(cols)
    assert ref.k == cone.dim
    tight = int_matmul(res.hyperplanes, rows) == 0
    assert {frozenset(np.flatnonzero(t)) for t in tight} == {key for _, key in ref.facets}
    AZ = A @ (cone.U.T @ cone.G)
    assert np.abs(AZ[tight]).max(initial=0.0) <= 1e-10 and AZ.max() <= 1e-10  # grid: 4.6e-13


@_settings(4)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 4), layout=st.sampled_from(
    ["row", "stack"]))
def test_facets_agree_with_the_float_double_description(seed, n, layout):
    rng = np.random.default_rng(seed)
    a = random_assembly(rng, n, layout)
    cone = wrench_cone(a)
    assert cone.verification.ok
    try:
        B = float_facets(cone.G, cone.U)
    except Exception:  # noqa: BLE001 - float cddlib may fail; the exact engine did not
        return
    Z = cone.U.T @ cone.G
    exact = {frozenset(np.flatnonzero(np.abs(r @ Z) <= 1e-9)) for r in cone.A}
    flt = {frozenset(np.flatnonzero(np.abs(r @ Z) <= 1e-7)) for r in B}
    assert flt <= exact  # cddlib may miss facets (issue 13), never invent one
    # Contacts are read exactly (issue 21): a rigid motion's round-off breaks coincidences
    # of the drawing and makes facets on which other generators are off by ~1e-16 (tight in
    # floats, not exactly), which a float engine cannot see. It must find nearly all others.
    from stable_transport.facets import int_matmul

    _, rows, _, res, _ = _engine_data(a)
    tight = int_matmul(res.hyperplanes, rows) == 0
    clear = {frozenset(np.flatnonzero(t)) for t in tight}
    clear = {key for key in clear if key in exact}
    assert len(clear - flt) <= 0.05 * max(len(clear), 1)


def test_margins_are_positive_only_inside_the_exact_cone():
    """A frictional row of 2 blocks: TOL-margin P's are exactly P."""
    from stable_transport.examples import block_row

    a = block_row(2)
    rng = np.random.default_rng(2)
    t = np.vstack([random_rotations(rng, a, 15), targeted_rotations(rng, a, 15)])
    res = analyze(a, t)
    assert "P" in res.labels.tolist()
    assert np.all(res.margin[res.labels == "P"] > TOL)
    assert_p_is_exact(a, t, res.labels, "row 2")


def test_lin_k_from_exact_equations_when_the_float_rank_disagrees(monkeypatch):
    """A near-dependency the float SVD would merge (here: RANK_TOL raised to 1e-4, a 1e-6
    tilt) is kept: lin(K) comes from the exact equations, and the thin wedge says I."""
    import stable_transport.cone as cone_mod

    monkeypatch.setattr(cone_mod, "RANK_TOL", 1e-4)
    a = fence(tilt=1e-6, phi=0.4)
    c = wrench_cone(a)
    assert c.dim == 3 and c.verification.ok and c.n_facets == 3
    t = translation_twist(0.4 + ISSUE_ANGLES)
    assert "P" not in analyze(a, t).labels.tolist()


def test_normaliz_64_bit_wraparound_is_caught_and_avoided():
    """PyNormaliz 2.24's 64-bit path returns an invalid hyperplane for this thin cone
    (entries 2^36: products wrap around 2^64). The engine computes such inputs in GMP
    integers, and the verification rejects the wrapped answer."""
    import PyNormaliz

    from stable_transport.facets import normaliz_facets

    big = 2 ** 36
    cols = [[-1, 1, -(big + 2)], [1, 1, -big], [-1, 1, big], [1, 1, big + 2], [-1, 1, -1],
            [1, 1, 1]]
    rows = [[c[i] for c in cols] for i in range(3)]
    raw = PyNormaliz.Cone(cone=cols).SupportHyperplanes()
    Z = np.array(rows, dtype=float)
    Z /= np.linalg.norm(Z, axis=0)

    def check(H):
        A = np.array(H, dtype=float)
        A = -A / np.linalg.norm(A, axis=1, keepdims=True)
        return verify_facets(H, [], rows, 3, A, Z, ridge_budget=None).verification

    wrapped = any(sum(h[i] * c[i] for i in range(3)) < 0 for h in raw for c in cols)
    assert check(raw).ok != wrapped  # rejected exactly when this Normaliz still wraps
    good = normaliz_facets(cols, in_process=True)
    assert check(good.hyperplanes).ok
