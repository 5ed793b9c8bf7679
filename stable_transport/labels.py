"""Labels P, I, U of pushing motions (Section V), their margin, stable translations.

Two methods give the same labels (tests/test_classify.py cross-checks them):

* ``"facets"`` (default): with the facets of the generatable wrench cone K (cone.py), every
  corner combination lies in K iff for every facet a, ``sum_i max_k a . s^{i,k} <= 0``
  (Section V-B without 8^n LPs); a facet with ``sum_i min_k a . s^{i,k} > 0`` proves I.
  Twists that are neither get the slack LP of Section V-A.
* ``"lp"``: the paper's reference: 8^n feasibility LPs for P, one LP for I.

Tolerances (normalized wrench units, see cone.py; support wrenches there are of size ~1):

* The margin of a twist is the largest t such that every corner combination, grown by a
  Euclidean ball of radius t inside lin(K), stays in K: ``min_a -sum_i max_k a.z^{ik}`` over
  the unit facet normals a (``+inf`` under force closure). It is negative when some support
  wrench is outside K, and invariant under rigid motions of the assembly frame.
* P needs ``margin > TOL`` (the ``lp`` method checks the L1 ball of radius ``TOL sqrt(k)``,
  which holds that Euclidean ball); I needs the L-infinity distance from the support
  polyhedra to K (the slack LP, or a facet certificate that bounds it) to exceed ``TOL``.
  A rotation on a boundary within TOL therefore comes out U, a translation on the edge of
  its arc comes out I. Equality constraints of K (frictionless contacts) hold to ``EQ_TOL``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .cone import WrenchCone, wrench_cone
from .errors import StableTransportError
from .lp import ConeMembership, support_gaps, translation_extreme
from .model import Assembly
from .support import support_corners
from .twist import as_twists, is_translation

TOL = 1e-6
EQ_TOL = 1e-9
MAX_LP_COMBINATIONS = 200_000
"""method='lp' refuses assemblies with more than this many corner combinations (8^n)."""
FALLBACK_LPS = 50_000
"""When facets are unavailable, the P test enumerates combinations only if it needs at most
this many LPs per twist (8^n x 2k); beyond, rotations are labelled I or U, never P."""
_CHUNK = 4_000_000  # floats per facet-evaluation chunk


class Label(str, Enum):
    """P: a stable push is possible; I: impossible; U: undecided (Section II)."""

    P = "P"
    I = "I"  # noqa: E741
    U = "U"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Classification:
    """Labels ('P', 'I', 'U'), margins and the method used, for N twists."""

    twists: np.ndarray
    labels: np.ndarray
    margin: np.ndarray
    method: str
    lp_solves: int = 0
    note: str = ""
    """Why a faster or exact path was not available (empty when all went as asked)."""


@dataclass(frozen=True)
class FacetValues:
    """Per twist: the P margin; ``certificate``, a lower bound of the L-infinity distance from
    the support polyhedra to K (> TOL proves I); ``feasible``, True where a point of the
    support polyhedra (the corners' centroid) lies in K, which proves not I."""

    margin: np.ndarray
    certificate: np.ndarray
    feasible: np.ndarray


def _normalized(cone: WrenchCone, corners: np.ndarray) -> np.ndarray:
    """(N, n, 3, 8) assembly-frame corners -> normalized per-part corners (N, n, 3, 8)."""
    n = cone.n_parts
    blocks = np.stack([cone.T[3 * i:3 * i + 3, 3 * i:3 * i + 3] for i in range(n)])
    return np.einsum("nij,Nnjk->Nnik", blocks, corners)


def _sum_max_min(plan, Xn: np.ndarray):
    """For the rows w of a ``RowPlan`` (R, 3n): sum_i max_k and sum_i min_k of
    w_i . x^{ik}, each (N, R). Per part, one matrix product against its distinct unit
    directions, reductions over the 8 corners, then a gather scaled per row."""
    N = Xn.shape[0]
    R = plan.W.shape[0]
    smax = np.zeros((N, R))
    smin = np.zeros((N, R))
    width = max(len(d) for d in plan.dirs) + R
    step = max(1, _CHUNK // max(1, 8 * width))
    for s in range(0, N, step):
        x = Xn[s:s + step]  # (c, n, 3, 8)
        c = len(x)
        for i, u in enumerate(plan.dirs):
            v = (np.ascontiguousarray(x[:, i].transpose(2, 0, 1)).reshape(8 * c, 3) @ u.T)
            v = v.reshape(8, c, len(u))
            sc = plan.scale[i]
            idx = plan.index[i]
            smax[s:s + c] += v.max(axis=0)[:, idx] * sc
            smin[s:s + c] += v.min(axis=0)[:, idx] * sc
    return smax, smin


def facet_values(cone: WrenchCone, corners: np.ndarray, Xn: np.ndarray | None = None
                 ) -> FacetValues:
    """Margin and I certificate of every twist from the cone's facets, batched (``Xn``: the
    normalized corners, when the caller has them)."""
    n = cone.n_parts
    Xn = _normalized(cone, corners) if Xn is None else Xn
    N = Xn.shape[0]
    margin = np.full(N, np.inf)
    cert = np.full(N, -np.inf)
    centroid = Xn.mean(axis=3).reshape(N, 3 * n)
    feasible = np.ones(N, dtype=bool)
    if cone.N.shape[1]:  # equality constraints N^T x = 0
        vmax, vmin = _sum_max_min(cone.span_plan, Xn)
        l1 = np.abs(cone.N).sum(axis=0)
        cert = np.maximum(cert, (np.maximum(vmin, -vmax) / l1).max(axis=1))
        # Distance of the corner combinations from lin(K), bounded above without choosing a
        # basis of its complement (so it moves with the frame): |N^T x_c| <= |N^T xbar| +
        # sum_i max_k |N_i^T (x^{ik} - xbar^i)| for every combination c.
        off = np.linalg.norm(centroid @ cone.N, axis=1)
        dev = Xn - Xn.mean(axis=3, keepdims=True)  # (N, n, 3, 8)
        Nb = cone.N.reshape(n, 3, -1)
        spread = np.linalg.norm(np.einsum("nja,Nnjk->Nnak", Nb, dev), axis=2).max(axis=2)
        resid = off + spread.sum(axis=1)
        margin = np.where(resid > EQ_TOL, -resid, margin)
        feasible &= off <= EQ_TOL
    if cone.A is not None and len(cone.A):
        W = cone.facet_plan.W  # facet normals in the full space (F, 3n)
        hmax, hmin = _sum_max_min(cone.facet_plan, Xn)
        l1 = np.abs(W).sum(axis=1)
        margin = np.minimum(margin, (-hmax).min(axis=1))
        cert = np.maximum(cert, (hmin / l1).max(axis=1))
        feasible &= (centroid @ W.T).max(axis=1) <= 0.0
    return FacetValues(margin=margin, certificate=cert, feasible=feasible)


def _robust_directions(cone: WrenchCone) -> np.ndarray:
    """The vertices +-rho U_j of the L1 ball inside lin(K) that holds the Euclidean ball of
    radius TOL (rho = TOL sqrt(k)), (3n, 2k)."""
    return TOL * np.sqrt(max(cone.dim, 1)) * np.hstack([cone.U, -cone.U])


def _lp_p_test(cone: WrenchCone, member: ConeMembership, Xn_one: np.ndarray,
               translation: bool) -> tuple[bool, int]:
    """Every corner combination (8^n; one for a translation), grown by the L1 ball of
    radius TOL inside lin(K), is generatable. Returns (P, LPs solved)."""
    n = cone.n_parts
    E = _robust_directions(cone)
    choices = [range(1)] * n if translation else [range(8)] * n
    solves = 0
    for combo in itertools.product(*choices):
        x = np.concatenate([Xn_one[i][:, k] for i, k in enumerate(combo)])
        for e in E.T:
            solves += 1
            if not member.contains(x + e):
                return False, solves
    return True, solves


def analyze(assembly: Assembly, twists, *, method: str = "facets") -> Classification:
    """Label N twists (N, 3) P, I or U, with their margins (see the module docstring)."""
    if method not in ("facets", "lp"):
        raise ValueError(f"method must be 'facets' or 'lp', got {method!r}")
    t = as_twists(twists)
    trans = is_translation(t)
    cone = wrench_cone(assembly, facets=(method == "facets"))
    corners = support_corners(assembly, t)
    Xn = _normalized(cone, corners)
    labels = np.full(len(t), "U", dtype="<U1")
    margin = np.full(len(t), np.nan)
    solves = 0
    note = ""
    use_facets = method == "facets" and cone.A is not None
    n = assembly.n_parts
    if method == "facets" and cone.A is None:
        note = ("the wrench cone's facets could not be computed (double description timed out "
                "or failed numerically); fell back to linear programs")
    if use_facets:
        fv = facet_values(cone, corners, Xn)
        margin = fv.margin
        p = margin > TOL
        labels[p] = "P"
        labels[trans & ~p] = "I"
        certain_i = ~p & ~trans & (fv.certificate > TOL)
        labels[certain_i] = "I"
        # U where a support wrench combination is generatable (not I) and not P: no LP needed
        todo = np.flatnonzero(~p & ~trans & ~certain_i & ~fv.feasible)
    else:
        enumerate_p = (8 ** n <= MAX_LP_COMBINATIONS if method == "lp"
                       else 8 ** n * 2 * max(cone.dim, 1) <= FALLBACK_LPS)
        if not enumerate_p and method == "lp":
            raise StableTransportError(
                f"method='lp' enumerates 8^{n} = {8 ** n} corner combinations per twist; "
                "use method='facets'")
        if not enumerate_p:
            note += (f"; the P test would need 8^{n} = {8 ** n} LP blocks per twist, so rotations "
                     "are labelled I or U only (never P)")
        member = ConeMembership(cone.G)
        todo = []
        for j in range(len(t)):
            if not (enumerate_p or trans[j]):
                todo.append(j)
                continue
            ok, k = _lp_p_test(cone, member, Xn[j], bool(trans[j]))
            solves += k
            if ok:
                labels[j] = "P"
            elif trans[j]:
                labels[j] = "I"
            else:
                todo.append(j)
        todo = np.asarray(todo, dtype=int)
        if method == "lp":  # margins come from the facets, when they can be had
            fcone = wrench_cone(assembly)
            if fcone.A is not None:
                margin = facet_values(fcone, corners).margin
    if len(todo):
        gaps = support_gaps(Xn[todo], cone.G)
        solves += len(todo)
        labels[todo] = np.where(gaps > TOL, "I", "U")
    return Classification(twists=t, labels=labels, margin=margin, method=method,
                          lp_solves=solves, note=note)


def classify(assembly: Assembly, twists, *, method: str = "facets") -> np.ndarray:
    """Labels 'P', 'I' or 'U' of N twists (N, 3) ``(vx, vy, w)``.

    >>> from stable_transport.model import Assembly, Part, Pusher, Contact
    >>> block = Part("block", [[0, 0], [4, 0], [4, 1], [0, 1]], mass=1, mu_support=0.5)
    >>> fence = Pusher([[-1, -1], [5, -1], [5, 0], [-1, 0]])
    >>> a = Assembly([block], fence, [Contact(0, -1, [0, 0], [0, 1], 0.5),
    ...                               Contact(0, -1, [4, 0], [0, 1], 0.5)])
    >>> classify(a, [[0, 1, 0], [0, -1, 0]]).tolist()
    ['P', 'I']
    """
    return analyze(assembly, twists, method=method).labels


def margin(assembly: Assembly, twists) -> np.ndarray:
    """Signed, scale-free robustness margin of N twists (Section VIII), from the facets."""
    t = as_twists(twists)
    cone = wrench_cone(assembly)
    if cone.A is None:
        raise StableTransportError("the wrench cone has too many facets to compute margins")
    return facet_values(cone, support_corners(assembly, t)).margin


# --------------------------------------------------------------------------- translations


@dataclass(frozen=True)
class TranslationSet:
    """P translation directions (Section V-C): 'empty', 'antipodal' (two opposite
    directions), 'arc' (one connected arc, possibly a single direction) or 'full'.

    ``intervals``: (start, end) angles in radians, counter-clockwise, ``start`` in [0, 2pi),
    ``start <= end``; degenerate ``(a, a)`` for single directions.
    """

    kind: str
    intervals: tuple[tuple[float, float], ...]

    def contains(self, angles, *, atol: float = 1e-9) -> np.ndarray:
        a = np.mod(np.atleast_1d(np.asarray(angles, dtype=float)), 2 * np.pi)
        if self.kind == "full":
            return np.ones(a.shape, dtype=bool)
        out = np.zeros(a.shape, dtype=bool)
        for lo, hi in self.intervals:
            rel = np.mod(a - lo + atol, 2 * np.pi) - atol
            out |= rel <= (hi - lo) + atol
        return out

    @property
    def width(self) -> float:
        if self.kind == "full":
            return 2 * np.pi
        return float(sum(hi - lo for lo, hi in self.intervals))


def _translation_matrix(n: int) -> np.ndarray:
    """Normalized support of a translation d: (d_x, d_y, 0) per part, so F (3n, 2)."""
    return np.tile(np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]), (n, 1))


def _arc_from_constraints(C: np.ndarray, tau: np.ndarray) -> TranslationSet:
    """Unit d with C_f . d >= tau_f for all f: intersection of arcs, each narrower than pi."""
    lo, width = 0.0, 2 * np.pi
    first = True
    for c, t in zip(C, tau, strict=True):
        r = float(np.hypot(*c))
        if r <= t:
            return TranslationSet("empty", ())
        half = float(np.arccos(np.clip(t / r, -1.0, 1.0)))
        l2, w2 = float(np.arctan2(c[1], c[0])) - half, 2 * half
        if first:
            lo, width, first = l2, w2, False
            continue
        s = np.mod(l2 - lo, 2 * np.pi)
        cand = [(max(0.0, s), min(width, s + w2)), (max(0.0, s - 2 * np.pi),
                                                     min(width, s - 2 * np.pi + w2))]
        cand = [(a, b) for a, b in cand if b >= a]
        if not cand:
            return TranslationSet("empty", ())
        a, b = max(cand, key=lambda ab: ab[1] - ab[0])
        lo, width = lo + a, b - a
    if first:
        return TranslationSet("full", ((0.0, 2 * np.pi),))
    lo = float(np.mod(lo, 2 * np.pi))
    return TranslationSet("arc", ((float(lo), float(lo + width)),))


def stable_translations(assembly: Assembly, *, method: str = "facets") -> TranslationSet:
    """The P translation directions (Section V-C), with the margin of ``TOL`` applied."""
    if method == "lp":
        return _stable_translations_lp(assembly)
    cone = wrench_cone(assembly)
    if cone.A is None:
        return _stable_translations_lp(assembly)
    F = _translation_matrix(assembly.n_parts)
    Cn = cone.N.T @ F  # must vanish: (3n-k, 2)
    s = np.linalg.svd(Cn, compute_uv=False) if Cn.size else np.zeros(0)
    rank = int(np.sum(s > EQ_TOL))
    B = -(cone.A @ cone.U.T @ F) if len(cone.A) else np.zeros((0, 2))
    tau = np.full(len(cone.A), TOL)
    if rank >= 2:
        return TranslationSet("empty", ())
    if rank == 1:
        _, _, vt = np.linalg.svd(Cn)
        d0 = vt[-1]
        ok = [bool(np.all(B @ (sg * d0) >= tau)) for sg in (1.0, -1.0)]
        angles = [float(np.mod(np.arctan2(sg * d0[1], sg * d0[0]), 2 * np.pi))
                  for sg in (1.0, -1.0)]
        found = [a for a, o in zip(angles, ok, strict=True) if o]
        if len(found) == 2:
            return TranslationSet("antipodal", tuple(sorted((a, a) for a in found)))
        if len(found) == 1:
            return TranslationSet("arc", ((found[0], found[0]),))
        return TranslationSet("empty", ())
    return _arc_from_constraints(B, tau)


def _stable_translations_lp(assembly: Assembly) -> TranslationSet:
    """The paper's eight LPs on the edges of the square |d_x|, |d_y| <= 1 (Section V-C),
    each made robust by the L1 ball of radius TOL sqrt(2k) inside lin(K) (|d| <= sqrt 2 on
    the square)."""
    cone = wrench_cone(assembly, facets=False)
    F = _translation_matrix(assembly.n_parts)
    E = np.sqrt(2.0) * _robust_directions(cone)
    pts = []
    for fixed in (0, 1):
        for value in (1.0, -1.0):
            for maximize in (False, True):
                v = translation_extreme(F, cone.G, fixed, value, maximize, E)
                if v is not None:
                    d = np.empty(2)
                    d[fixed], d[1 - fixed] = value, v
                    pts.append(float(np.mod(np.arctan2(d[1], d[0]), 2 * np.pi)))
    if not pts:
        return TranslationSet("empty", ())
    a = np.unique(np.round(np.sort(np.array(pts)), 12))
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * np.pi]]))
    big = int(np.argmax(gaps))
    if gaps[big] < np.pi - 1e-9:  # the P cone is the whole plane
        return TranslationSet("full", ((0.0, 2 * np.pi),))
    lo = float(a[(big + 1) % len(a)])
    width = float(2 * np.pi - gaps[big])
    if len(a) >= 2 and abs(width - np.pi) < 1e-7:
        # endpoints alone, antipodal: a line unless some direction lies in between
        mid_free = np.all((np.abs(np.mod(a - lo + 1e-7, 2 * np.pi) - 1e-7) < 1e-7)
                          | (np.abs(np.mod(a - lo - np.pi + 1e-7, 2 * np.pi) - 1e-7) < 1e-7))
        if mid_free:
            b = float(np.mod(lo + np.pi, 2 * np.pi))
            return TranslationSet("antipodal", tuple(sorted([(lo, lo), (b, b)])))
    return TranslationSet("arc", ((float(lo), float(lo + width)),))
