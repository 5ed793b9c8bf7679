"""Labels P, I, U of pushing motions (Section V), their margin, stable translations.

Two methods give the same labels (tests/test_classify.py cross-checks them):

* ``"facets"`` (default): with the facets of the generatable wrench cone K (cone.py), every
  corner combination lies in K iff for every facet a, ``sum_i max_k a . s^{i,k} <= 0``
  (Section V-B without 8^n LPs); a facet with ``sum_i min_k a . s^{i,k} > 0`` proves I.
  Twists that are neither get the slack LP of Section V-A.
* ``"lp"``: the paper's reference: 8^n feasibility LPs for P, one LP for I. The P LPs run in
  the coordinates of lin(K) (``U^T G b = U^T x`` after checking ``|N^T x| <= EQ_TOL``), so a
  degenerate cone (frictionless contacts: dim K < 3n) is not asked to match components that
  rounding alone puts off lin(K).

All wrenches are in normalized per-part coordinates (cone.py): moments about each part's CM
computed from moment arms ``x - c`` (contacts.py, support.py), never from a far origin.

Tolerances (normalized wrench units; support wrenches there are of size ~1):

* The margin of a twist is the largest t such that every corner combination, grown by a
  Euclidean ball of radius t inside lin(K), stays in K: ``min_a -sum_i max_k a.z^{ik}`` over
  the unit facet normals a (``+inf`` under force closure). It is negative when some support
  wrench is outside K, and invariant under rigid motions of the assembly frame.
* **P** needs ``margin > TOL`` (the ``lp`` method checks the L1 ball of radius ``TOL sqrt(k)``,
  which holds that Euclidean ball). **I** needs the L-infinity distance from the support
  polyhedra to K (the slack LP, or a facet certificate that bounds it) to exceed ``TOL``.
  Everything else is **U**. Equality constraints of K (frictionless contacts) hold to
  ``EQ_TOL``.
* **Closed arcs** (Section V-C): the P translations form a closed arc; at its ends the support
  wrench lies on the boundary of K (margin 0), so some support distribution works and the
  end is not I. A translation is therefore P (margin > TOL), U (margin <= TOL and distance
  to K <= TOL: only within the TOL band around the arc's ends, or along a degenerate cone's
  boundary) or I (distance > TOL) -- never I at an arc end. The single stable direction of a
  frictionless fence lies inside its (degenerate) cone: P. :func:`stable_translations` returns
  the P directions; the band around its ends is U.
* **Solver failures**: an LP that no HiGHS setting decides (lp.py) makes its twist U, with a
  ``note`` saying why; a solver status is never an exception or a P or I.

:func:`certify` re-labels a few twists (a planned path's segments) by LPs that do not use the
facet list, as an independent check of the facet labels.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .cone import WrenchCone, p_assembly, wrench_cone
from .errors import StableTransportError
from .lp import LP, ConeMembership, gap_lps, solve, translation_extreme
from .model import Assembly
from .support import normalized_support_corners, support_values
from .twist import as_twists, is_translation

TOL = 1e-6
EQ_TOL = 1e-9
MAX_LP_COMBINATIONS = 200_000
"""method='lp' refuses assemblies with more than this many corner combinations (8^n)."""
FALLBACK_LPS = 50_000
"""When facets are unavailable, the P test enumerates combinations only if it needs at most
this many LPs per twist (8^n x 2k); beyond, the decision-rule LP (:func:`_affine_p_test`,
sufficient for P) tests up to ``FALLBACK_RULE_TWISTS`` rotations per call, and further
rotations are labelled I or U, never P."""
FALLBACK_RULE_TWISTS = 256
CERTIFY_LPS = 50_000
""":func:`certify` runs the paper's 8^n-combination LPs when the rotations to check need at
most this many LPs in total; beyond, the affine-rule LP (one per twist)."""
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
    """Why a faster or exact path was not available, or why some twists are U because a
    linear program could not be decided (empty when all went as asked)."""
    fragile: str = ""
    """One line naming the contacts whose nearly opposite friction edges make the cone
    fragile (cone.p_assembly), or empty."""


@dataclass(frozen=True)
class FacetValues:
    """Per twist: the P margin; ``certificate``, a lower bound of the L-infinity distance from
    the support polyhedra to K (> TOL proves I); ``feasible``, True where a point of the
    support polyhedra (the corners' centroid) lies in K, which proves not I."""

    margin: np.ndarray
    certificate: np.ndarray
    feasible: np.ndarray


def normalized_corners(assembly: Assembly, twists) -> np.ndarray:
    """Support corners of N twists in the cone's normalized coordinates, (N, n, 3, K):
    K = 8 for the paper's model, 24 when a part uses the footprint model (support/)."""
    return normalized_support_corners(assembly, twists)


def _sum_max_min(plan, Xn: np.ndarray, values=None):
    """For the rows w of a ``RowPlan`` (R, 3n): sum_i max_k and sum_i min_k of
    w_i . x^{ik}, each (N, R). Per part, one matrix product against its distinct unit
    directions, reductions over the K corners, then a gather scaled per row. ``values``
    (support.support_values): parts whose model bounds its support function directly
    (footprint) use those bounds instead of their corners (tighter, still upper bounds)."""
    N, K = Xn.shape[0], Xn.shape[3]
    smax = np.zeros((N, plan.W.shape[0]))
    smin = np.zeros_like(smax)
    direct = set() if values is None else set(values.parts)
    for i in direct:
        u = plan.dirs[i]
        hi = values(i, np.vstack([u, -u]))
        smax += hi[:, :len(u)][:, plan.index[i]] * plan.scale[i]
        smin -= hi[:, len(u):][:, plan.index[i]] * plan.scale[i]
    if len(direct) == len(plan.dirs):
        return smax, smin
    R = plan.W.shape[0]
    width = max(len(d) for d in plan.dirs) + R
    step = max(1, _CHUNK // max(1, K * width))
    for s in range(0, N, step):
        x = Xn[s:s + step]  # (c, n, 3, K)
        c = len(x)
        for i, u in enumerate(plan.dirs):
            if i in direct:
                continue
            v = (np.ascontiguousarray(x[:, i].transpose(2, 0, 1)).reshape(K * c, 3) @ u.T)
            v = v.reshape(K, c, len(u))
            sc = plan.scale[i]
            idx = plan.index[i]
            smax[s:s + c] += v.max(axis=0)[:, idx] * sc
            smin[s:s + c] += v.min(axis=0)[:, idx] * sc
    return smax, smin


def _facet_values_direct(cone: WrenchCone, Xn: np.ndarray, values, tol: float) -> FacetValues:
    """:func:`facet_values` with the direct support bounds (``values``), computed only for
    the twists that the corners alone do not prove I (the direct bounds are tighter, so
    they keep every such I; the margins of the others are the corners' lower bounds)."""
    fv = facet_values(cone, Xn)
    if values is None:
        return fv
    todo = np.flatnonzero(~(fv.certificate > tol))
    if not len(todo):
        return fv
    sub = facet_values(cone, Xn[todo], values.subset(todo))
    margin, cert, feas = fv.margin.copy(), fv.certificate.copy(), fv.feasible.copy()
    margin[todo], cert[todo], feas[todo] = sub.margin, sub.certificate, sub.feasible
    return FacetValues(margin=margin, certificate=cert, feasible=feas)


def facet_values(cone: WrenchCone, Xn: np.ndarray, values=None) -> FacetValues:
    """Margin and I certificate of every twist from the cone's facets, batched (``Xn``: the
    normalized corners, :func:`normalized_corners`; ``values``: the direct support-function
    bounds of :func:`stable_transport.support.support_values`, or None)."""
    n = cone.n_parts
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
        hmax, hmin = _sum_max_min(cone.facet_plan, Xn, values)
        l1 = np.abs(W).sum(axis=1)
        margin = np.minimum(margin, (-hmax).min(axis=1))
        cert = np.maximum(cert, (hmin / l1).max(axis=1))
        feasible &= (centroid @ W.T).max(axis=1) <= 0.0
    return FacetValues(margin=margin, certificate=cert, feasible=feasible)


SEARCH_STEPS = 12
"""Frank-Wolfe steps of :func:`_feasible_search` (each one facet evaluation per twist)."""
_SEARCH_WORK = 400_000
"""The search runs when a step costs at most this many flops per twist (facets x 3n)."""


def _feasible_search(cone: WrenchCone, Xn: np.ndarray) -> np.ndarray:
    """Twists (mask) for which a point of the support polyhedra lies in K: not I, no LP
    needed. From the corners' centroid, each step takes the facet the point violates most,
    jumps to the vertex of the polyhedra (one corner per part) that minimizes it, and
    moves half-way there (Frank-Wolfe on ``max_f a_f . s``); the vertex and the new point
    are both tested. Full-dimensional cones only (a point must satisfy ``A z <= 0``
    exactly in floats; the equality rows of a degenerate cone are not searched)."""
    N = len(Xn)
    found = np.zeros(N, dtype=bool)
    if (cone.N.shape[1] or cone.A is None or not len(cone.A) or not N
            or len(cone.A) * cone.U.shape[0] > _SEARCH_WORK):
        return found
    n = cone.n_parts
    Wb = cone.facet_plan.W.reshape(-1, n, 3)  # (F, n, 3)
    point = Xn.mean(axis=3)  # (N, n, 3)
    for _ in range(SEARCH_STEPS):
        todo = np.flatnonzero(~found)
        if not len(todo):
            break
        s = point[todo]
        v = np.einsum("tnj,fnj->tf", s, Wb)
        found[todo[v.max(axis=1) <= 0.0]] = True
        worst = Wb[v.argmax(axis=1)]  # (t, n, 3)
        k = np.einsum("tnj,tnjk->tnk", worst, Xn[todo]).argmin(axis=2)
        vert = np.take_along_axis(Xn[todo], k[:, :, None, None], axis=3)[..., 0]
        found[todo[np.einsum("tnj,fnj->tf", vert, Wb).max(axis=1) <= 0.0]] = True
        point[todo] = 0.5 * (s + vert)
    return found


class _RobustMembership:
    """Is every point of ``x + ball`` in K, for the L1 ball of radius ``radius`` inside lin(K)
    (vertices ``+-radius U_j``)? LPs in lin(K) coordinates (module docstring); ``test``
    returns True, False or None (an LP undecided)."""

    def __init__(self, cone: WrenchCone, radius: float):
        self.cone = cone
        self.k = cone.dim
        self.member = ConeMembership(cone.U.T @ cone.G) if self.k else None
        self.E = radius * np.hstack([np.eye(self.k), -np.eye(self.k)])
        self.solves = 0

    @property
    def unknown(self) -> int:
        return self.member.unknown if self.member is not None else 0

    @property
    def detail(self) -> str:
        return self.member.detail if self.member is not None else ""

    def test(self, x: np.ndarray, *, ball: bool = True) -> bool | None:
        if self.k == 0:
            return False  # K = {0} holds no support wrench
        if self.cone.N.shape[1] and np.linalg.norm(self.cone.N.T @ x) > EQ_TOL:
            return False
        z = self.cone.U.T @ x
        for e in (self.E.T if ball else np.zeros((1, self.k))):
            self.solves += 1
            r = self.member.test(z + e)
            if r is not True:
                return r
        return True


def _robust_radius(cone: WrenchCone) -> float:
    """L1 radius TOL sqrt(k): its ball inside lin(K) holds the Euclidean ball of radius TOL."""
    return TOL * np.sqrt(max(cone.dim, 1))


def _lp_p_test(robust: _RobustMembership, Xn_one: np.ndarray, translation: bool
               ) -> bool | None:
    """Every corner combination (8^n; one for a translation), grown by the robust ball, is
    generatable: True, False, or None when an LP stayed undecided (then not P)."""
    n, K = Xn_one.shape[0], Xn_one.shape[2]
    choices = [range(1)] * n if translation else [range(K)] * n
    for combo in itertools.product(*choices):
        x = np.concatenate([Xn_one[i][:, k] for i, k in enumerate(combo)])
        r = robust.test(x)
        if r is not True:
            return r
    return True


def _diagonal_p_test(robust: _RobustMembership, Xn_one: np.ndarray) -> bool | None:
    """A necessary condition for P: the 8 combinations taking the same corner index k in
    every part (a few LPs; screens rotations before the decision-rule LP)."""
    n = Xn_one.shape[0]
    for k in range(Xn_one.shape[2]):
        r = robust.test(np.concatenate([Xn_one[i][:, k] for i in range(n)]), ball=False)
        if r is not True:
            return r
    return True


def _unknown_note(count: int, what: str, detail: str) -> str:
    last = f" (last HiGHS status: {detail})" if detail else ""
    return (f"{count} twist(s) labelled U because HiGHS could not decide their {what} under "
            f"any setting{last}")


def _i_test(cone: WrenchCone, Xn: np.ndarray, todo: np.ndarray, labels: np.ndarray,
            notes: list, tol: float = TOL) -> int:
    """Section V-A's slack LP for the twists ``todo``: I where the gap exceeds TOL, else U
    (``labels`` set in place, a note for undecided LPs); returns the LPs solved."""
    if not len(todo):
        return 0
    gaps = gap_lps(Xn[todo], cone.G)
    labels[todo] = np.where(gaps.gap > tol, "I", "U")
    if gaps.unknown.any():
        notes.append(_unknown_note(int(gaps.unknown.sum()), "I test (slack LP)", gaps.detail))
    return len(todo)


def _join(*notes: str) -> str:
    return "; ".join(x for x in notes if x)


def analyze(assembly: Assembly, twists, *, method: str = "facets") -> Classification:
    """Label N twists (N, 3) P, I or U, with their margins (see the module docstring).

    Intervals (docs/derivations.md Section 5): mass and support-friction intervals enter
    through the support sets (support/, ``conv(s_lo W u s_hi W)``); with contact-friction
    intervals, P (and the margin) comes from every contact at the low end of its interval
    (K is smallest there) and I from the high end (K largest): P for every value in the box,
    I for every value, U otherwise. A box's thresholds are ``TOL`` times the largest
    ``f_hi / f_max`` (a value's own normalized coordinates shrink by at most that factor),
    so P and I hold with each value's own margin ``TOL``.

    Fragile geometry (:func:`stable_transport.cone.p_assembly`): P only where the narrowed
    cone inside K proves it (its margins are reported), I only where a verified facet of K
    itself certifies it (a float LP cannot see a force closure that rests on the last bits
    of the input), everything else U; ``fragile`` holds the one-line note naming the
    contacts. Both methods follow the same rule, so they cannot disagree P against I."""
    sc = assembly.force_scales
    tol = TOL * (1.0 if sc is None else max(1.0, float(sc[:, 1].max())))
    if assembly.has_contact_ranges:
        lo = _analyze_as_given(assembly.contact_extreme(0), twists, method=method, tol=tol)
        hi = _analyze_as_given(assembly.contact_extreme(1), twists, method=method, tol=tol)
        labels = np.where(lo.labels == "P", "P", np.where(hi.labels == "I", "I", "U"))
        return Classification(twists=lo.twists, labels=labels, margin=lo.margin,
                              method=method, lp_solves=lo.lp_solves + hi.lp_solves,
                              note=_join(lo.note, hi.note), fragile=_join(lo.fragile, hi.fragile))
    return _analyze_as_given(assembly, twists, method=method, tol=tol)


def _analyze_as_given(assembly: Assembly, twists, *, method: str, tol: float) -> Classification:
    """:func:`analyze` of one assembly (no contact-friction intervals), fragile geometry
    included."""
    cls = _analyze(assembly, twists, method=method, tol=tol)
    inner, note = p_assembly(assembly)
    if not note:
        return cls
    t = cls.twists
    labels = np.full(len(t), "U", dtype="<U1")
    solves = cls.lp_solves
    if inner is None:
        margin = np.full(len(t), -np.inf)
    else:
        ic = _analyze(inner, t, method=method, tol=tol)
        labels[ic.labels == "P"] = "P"
        margin, solves = ic.margin, solves + ic.lp_solves
    cone = wrench_cone(assembly)
    if cone.A is not None:
        cert = facet_values(cone, normalized_corners(assembly, t)).certificate
        labels[(labels != "P") & (cert > tol)] = "I"
    return dataclasses.replace(cls, labels=labels, margin=margin, lp_solves=solves,
                               note=_join(cls.note, note), fragile=note)


def _analyze(assembly: Assembly, twists, *, method: str = "facets",
             tol: float = TOL) -> Classification:
    if method not in ("facets", "lp"):
        raise ValueError(f"method must be 'facets' or 'lp', got {method!r}")
    t = as_twists(twists)
    trans = is_translation(t)
    cone = wrench_cone(assembly, facets=(method == "facets"))
    Xn = normalized_corners(assembly, t)
    labels = np.full(len(t), "U", dtype="<U1")
    margin = np.full(len(t), np.nan)
    solves = 0
    notes = []
    use_facets = method == "facets" and cone.A is not None
    n, K = assembly.n_parts, Xn.shape[3]
    if method == "facets" and cone.A is None:
        notes.append("the wrench cone's facets could not be computed (double description "
                     "timed out or failed numerically); fell back to linear programs")
    if use_facets:
        fv = _facet_values_direct(cone, Xn, support_values(assembly, t), tol)
        margin = fv.margin
        p = margin > tol
        labels[p] = "P"
        certain_i = ~p & (fv.certificate > tol)
        labels[certain_i] = "I"
        # U where a support wrench combination is generatable (not I) and not P: no LP needed
        todo = np.flatnonzero(~p & ~certain_i & ~fv.feasible)
        todo = todo[~_feasible_search(cone, Xn[todo])]
    else:
        enumerate_p = (K ** n <= MAX_LP_COMBINATIONS if method == "lp"
                       else K ** n * 2 * max(cone.dim, 1) <= FALLBACK_LPS)
        if not enumerate_p and method == "lp":
            raise StableTransportError(
                f"method='lp' enumerates {K}^{n} = {K ** n} corner combinations per twist; "
                "use method='facets'")
        rule = (not enumerate_p) and int((~trans).sum()) <= FALLBACK_RULE_TWISTS
        if not enumerate_p:
            notes.append(
                f"the P test would need {K}^{n} = {K ** n} LP blocks per twist, so rotations "
                + ("are P only where one decision-rule LP proves it (sufficient, not "
                   "necessary: some U may be P)" if rule else
                   "are labelled I or U only (never P)"))
        radius = _robust_radius(cone)
        robust = _RobustMembership(cone, radius)
        todo = []
        undecided = 0
        for j in range(len(t)):
            if not (enumerate_p or trans[j]):
                ok = rule and _diagonal_p_test(robust, Xn[j])
                if ok:  # necessary condition passed: the decision-rule LP may prove P
                    ok = _affine_p_test(cone, Xn[j], radius)
                    solves += 1
                if ok:
                    labels[j] = "P"
                else:
                    undecided += ok is None
                    todo.append(j)
                continue
            ok = _lp_p_test(robust, Xn[j], bool(trans[j]))
            if ok:
                labels[j] = "P"
            else:
                undecided += ok is None
                todo.append(j)
        solves += robust.solves
        if undecided:
            notes.append(_unknown_note(undecided, "P test", robust.detail)
                         + " for P (they may still be proven I)")
        todo = np.asarray(todo, dtype=int)
        if method == "lp":  # margins come from the facets, when they can be had
            fcone = wrench_cone(assembly)
            if fcone.A is not None:
                margin = facet_values(fcone, Xn, support_values(assembly, t)).margin
    solves += _i_test(cone, Xn, todo, labels, notes, tol)
    return Classification(twists=t, labels=labels, margin=margin, method=method,
                          lp_solves=solves, note=_join(*notes))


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
    """Signed, scale-free robustness margin of N twists (Section VIII), from the facets (of
    the narrowed cone when the geometry is fragile: cone.p_assembly; -inf when none;
    contact-friction intervals: at their low ends, where it is least)."""
    if assembly.has_contact_ranges:
        assembly = assembly.contact_extreme(0)
    t = as_twists(twists)
    inner, note = p_assembly(assembly)
    if inner is None:
        return np.full(len(t), -np.inf)
    if note:
        assembly = inner
    cone = wrench_cone(assembly)
    if cone.A is None:
        raise StableTransportError("the wrench cone has too many facets to compute margins")
    return facet_values(cone, normalized_corners(assembly, t),
                        support_values(assembly, t)).margin


# --------------------------------------------------------------------------- certificate


@dataclass(frozen=True)
class Certificate:
    """An independent re-labelling of a few twists (e.g. a planned path's segments).

    ``labels``: the independent check's labels (P only where it proved P, I only where the
    slack LP proved I, else U); ``facet_labels`` and ``margins``: the facet method's labels
    and margins; ``agree``: per twist, ``labels == facet_labels``; ``check``: which
    independent check ran; ``note``: solver trouble or why a weaker check was used.
    ``certified`` is True iff every twist is P by both and the margins are positive. A
    disagreement is reported here, never resolved silently.
    """

    twists: np.ndarray
    labels: np.ndarray
    facet_labels: np.ndarray
    margins: np.ndarray
    check: str
    lp_solves: int = 0
    note: str = ""

    @property
    def certified(self) -> bool:
        return bool(np.all(self.labels == "P") & np.all(self.facet_labels == "P")
                    & np.all(self.margins > 0))

    @property
    def agree(self) -> np.ndarray:
        """Per twist: the independent label equals the facet label."""
        return self.labels == self.facet_labels

    @property
    def disagreements(self) -> np.ndarray:
        """Indices of the twists whose two labels differ."""
        return np.flatnonzero(~self.agree)

    def summary(self) -> str:
        """One sentence: what was checked, and how it came out."""
        k = len(self.labels)
        bad = self.disagreements
        tail = (f"; DISAGREEMENT on {len(bad)} of {k} twist(s): "
                + ", ".join(f"#{j} facets {self.facet_labels[j]} vs check {self.labels[j]}"
                            for j in bad[:5])) if len(bad) else f"; all {k} agree"
        return f"independent check: {self.check}{tail}"


CHECK_PAPER = ("paper's LPs (Section V-B) over all 8^n support-corner combinations, each grown "
               "by the robust ball of radius TOL in lin(K); slack LP (Section V-A) for I")
CHECK_AFFINE = ("decision-rule LP per twist (sufficient for P: weights b = sum_i gamma_i(k_i) "
                "+ gamma_ball(j) + mu >= 0 generate every corner combination grown by the "
                "robust ball of radius TOL in lin(K); no facet list); slack LP (Section V-A) "
                "for I")


def _affine_p_test(cone: WrenchCone, X: np.ndarray, radius: float) -> bool | None:
    """One LP proving that every corner combination of one rotation, grown by the L1 ball of
    ``radius`` inside lin(K), is generatable, without enumerating the 8^n combinations.

    Choice sets: a corner k_i per part i (targets ``e_i x^{ik}``) and a ball vertex
    (targets ``v_j = +-radius U_j``). Find ``gamma[s, c] >= 0`` (R^M), shifts ``delta_s``
    (R^3n, free) and ``mu >= 0`` (R^M) with ``G gamma[s, c] = target[s, c] + delta_s`` and
    ``sum_s delta_s + G mu = 0``. Then for every choice (c_s), ``b = sum_s gamma[s, c_s] + mu
    >= 0`` gives ``G b = sum_s target[s, c_s]``: the combination grown by that ball vertex,
    so it lies in K (an additively separable decision rule; sufficient for Section V-B's
    condition, and exact when each part's corners can be generated on their own). True
    when the LP is feasible (its solution checked), False when it is not (not proven P: the
    combinations may still lie in K), None when undecided.
    """
    import scipy.sparse as sp

    n = X.shape[0]
    D, M = cone.G.shape
    if cone.dim == 0:
        return False
    targets = []
    for i in range(n):
        T = np.zeros((D, X.shape[2]))
        T[3 * i:3 * i + 3] = X[i]
        targets.append(T)
    targets.append(radius * np.hstack([cone.U, -cone.U]))  # ball vertices (D, 2k)
    G = sp.csr_matrix(cone.G)
    eye = sp.identity(D, format="csr")
    # columns: gamma (all sets, choice-major, M each) | delta (D per set) | mu (M)
    sizes = [T.shape[1] for T in targets]
    C = sum(sizes)
    gam = sp.kron(sp.identity(C), G)  # (C D, C M)
    dl = sp.block_diag([-sp.kron(sp.csr_matrix(np.ones((c, 1))), eye) for c in sizes])
    top = sp.hstack([gam, dl, sp.csr_matrix((C * D, M))])
    bottom = sp.hstack([sp.csr_matrix((D, C * M)), sp.hstack([eye] * len(sizes)), G])
    A = sp.vstack([top, bottom]).tocsc()
    rhs = np.concatenate([np.concatenate([T.T.reshape(-1) for T in targets]), np.zeros(D)])
    nd = len(sizes) * D
    col_lo = np.concatenate([np.zeros(C * M), np.full(nd, -np.inf), np.zeros(M)])
    lp = LP.of(np.zeros(A.shape[1]), A, rhs, rhs, col_lo, np.full(A.shape[1], np.inf))
    res = solve(lp)
    if res.status == "unknown":
        return None
    return res.status == "optimal"


def certify(assembly: Assembly, twists, *, max_lps: int | None = None) -> Certificate:
    """Re-label ``twists`` independently of the facet list (the planner's path check).

    Translations: the single support wrench grown by the robust ball, LPs in lin(K)
    (Section V-C). Rotations: the paper's 8^n corner-combination LPs (Section V-B) when they
    need at most ``CERTIFY_LPS`` LPs in all, else the affine-rule LP of
    :func:`_affine_p_test` (one LP per twist, sufficient for P). Twists not proven P get the
    slack LP (Section V-A): I when its gap exceeds TOL, else U. What a P of this check
    proves: every support-corner combination of the twist (hence, by convexity, every
    support wrench of Section IV's polyhedra), grown by the Euclidean ball of radius TOL in
    lin(K), is generated by non-negative contact weights -- checked LP solutions of the
    contact generators G, with no facet list involved.

    The facet labels and margins come from :func:`analyze`; ``agree`` compares them with
    this check's labels. Contact-friction intervals: P checked at their low ends, I at their
    high ends (as :func:`analyze`). ``max_lps`` replaces ``CERTIFY_LPS`` (0: the affine-rule
    LP for every rotation, the planner's check when its time is short).
    """
    if assembly.has_contact_ranges:
        lo = certify(assembly.contact_extreme(0), twists, max_lps=max_lps)
        hi = certify(assembly.contact_extreme(1), twists, max_lps=max_lps)
        ref = analyze(assembly, twists)
        labels = np.where(lo.labels == "P", "P", np.where(hi.labels == "I", "I", "U"))
        return Certificate(twists=lo.twists, labels=labels, facet_labels=ref.labels,
                           margins=np.asarray(ref.margin, dtype=float), check=lo.check,
                           lp_solves=lo.lp_solves + hi.lp_solves, note=_join(lo.note, hi.note))
    t = as_twists(twists)
    trans = is_translation(t)
    ref = analyze(assembly, t)
    i_cone = wrench_cone(assembly, facets=False)
    inner, _ = p_assembly(assembly)  # P must hold in the narrowed cone of fragile geometry
    cone = wrench_cone(inner, facets=False) if inner is not None else None
    Xn = normalized_corners(assembly, t)
    n = assembly.n_parts
    if cone is None:  # fragile, and no narrowed cone: nothing is P
        cone, skip = i_cone, True
    else:
        skip = False
    radius = _robust_radius(cone)
    robust = _RobustMembership(cone, radius)
    per_twist = Xn.shape[3] ** n * 2 * max(cone.dim, 1)
    n_rot = int((~trans).sum())
    paper = n_rot * per_twist <= (CERTIFY_LPS if max_lps is None else max_lps)
    labels = np.full(len(t), "U", dtype="<U1")
    undecided = 0
    solves = 0
    for j in range(len(t)):
        if skip:
            continue
        if trans[j] or paper:
            ok = _lp_p_test(robust, Xn[j], bool(trans[j]))
        else:
            ok = _affine_p_test(cone, Xn[j], radius)
            solves += 1
        if ok:
            labels[j] = "P"
        undecided += ok is None
    solves += robust.solves
    notes = []
    if undecided:
        notes.append(_unknown_note(undecided, "P test", robust.detail))
    solves += _i_test(i_cone, Xn, np.flatnonzero(labels != "P"), labels, notes)
    check = CHECK_PAPER if paper or n_rot == 0 else CHECK_AFFINE
    if not (paper or n_rot == 0):
        notes.append(f"the paper's LPs would need {n_rot} x {per_twist} LPs (> "
                     f"{CERTIFY_LPS if max_lps is None else max_lps})")
    return Certificate(twists=t, labels=labels, facet_labels=ref.labels,
                       margins=np.asarray(ref.margin, dtype=float),
                       check=check, lp_solves=solves,
                       note=_join(ref.note, *notes))


# --------------------------------------------------------------------------- translations


@dataclass(frozen=True)
class TranslationSet:
    """P translation directions (Section V-C): 'empty', 'antipodal' (two opposite
    directions), 'arc' (one connected arc, possibly a single direction) or 'full'.

    ``intervals``: (start, end) angles in radians, counter-clockwise, ``start`` in [0, 2pi),
    ``start <= end``; degenerate ``(a, a)`` for single directions. These are the directions
    labelled P (margin > TOL); the exact closed arc reaches up to ~TOL beyond its ends, where
    translations are U, never I (module docstring). ``note``: LPs that could not be decided
    (their end points were left out, which can only shrink the set).
    """

    kind: str
    intervals: tuple[tuple[float, float], ...]
    note: str = ""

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


def _allowed_line(cone: WrenchCone, F: np.ndarray) -> tuple[int, np.ndarray | None]:
    """Rank of ``N^T F`` (the equality constraints on d) and, for rank 1, its null direction."""
    Cn = cone.N.T @ F  # must vanish: (3n-k, 2)
    if not Cn.size:
        return 0, None
    _, s, vt = np.linalg.svd(Cn)
    rank = int(np.sum(s > EQ_TOL))
    return rank, (vt[-1] if rank == 1 else None)


def _antipodal_or_arc(found: list[float]) -> TranslationSet:
    if len(found) == 2:
        return TranslationSet("antipodal", tuple(sorted((a, a) for a in found)))
    if len(found) == 1:
        return TranslationSet("arc", ((found[0], found[0]),))
    return TranslationSet("empty", ())


def _angle(d: np.ndarray) -> float:
    return float(np.mod(np.arctan2(d[1], d[0]), 2 * np.pi))


def stable_translations(assembly: Assembly, *, method: str = "facets") -> TranslationSet:
    """The P translation directions (Section V-C), with the margin of ``TOL`` applied.

    Intervals: contact friction at the low ends; mass and support-friction intervals scale
    each part's (normalized) translation wrench by ``s_i in [s_lo, s_hi]``, and P for every
    value is P at every corner of that box (K is convex): the facet constraints of all
    ``2^n`` corners together (docs/derivations.md Section 5). Fragile geometry: P in the
    narrowed cone only (cone.p_assembly)."""
    if assembly.has_contact_ranges:
        assembly = assembly.contact_extreme(0)
    inner, note = p_assembly(assembly)
    if inner is None:
        return TranslationSet("empty", (), note)
    assembly = inner
    sc = assembly.force_scales
    if method == "lp" and sc is None:
        return _stable_translations_lp(assembly)
    cone = wrench_cone(assembly)
    if cone.A is None:
        if sc is None:
            return _stable_translations_lp(assembly)
        return TranslationSet("empty", (), "the wrench cone's facets are needed for the P "
                                           "translations of an interval box; none claimed")
    F0 = _translation_matrix(assembly.n_parts)
    Fs = [F0]
    if sc is not None:
        n = assembly.n_parts
        Fs = [F0 * np.repeat([sc[i, k] for i, k in enumerate(corner)], 3)[:, None]
              for corner in itertools.product((0, 1), repeat=n)]
    # every corner's equality rows must vanish on d: N^T F_c d = 0
    Cn = np.vstack([cone.N.T @ Fc for Fc in Fs]) if cone.N.shape[1] else np.zeros((0, 2))
    rank, d0 = _allowed_line_rows(Cn)
    B = (np.vstack([-(cone.A @ cone.U.T @ Fc) for Fc in Fs]) if len(cone.A)
         else np.zeros((0, 2)))
    tau = np.full(len(B), TOL)
    if rank >= 2:
        return TranslationSet("empty", ())
    if rank == 1:
        return _antipodal_or_arc([_angle(sg * d0) for sg in (1.0, -1.0)
                                  if np.all(B @ (sg * d0) >= tau)])
    return _arc_from_constraints(B, tau)


def _allowed_line_rows(Cn: np.ndarray) -> tuple[int, np.ndarray | None]:
    """:func:`_allowed_line` for the stacked rows ``N^T F`` (they must vanish on d)."""
    if not Cn.size:
        return 0, None
    _, s, vt = np.linalg.svd(Cn)
    rank = int(np.sum(s > EQ_TOL))
    return rank, (vt[-1] if rank == 1 else None)


def _stable_translations_lp(assembly: Assembly) -> TranslationSet:
    """The paper's eight LPs on the edges of the square |d_x|, |d_y| <= 1 (Section V-C), in
    lin(K) coordinates, each made robust by the L1 ball of radius TOL sqrt(2k) inside lin(K)
    (|d| <= sqrt 2 on the square). When the equality constraints of K pin d to a line, its
    two directions are tested directly."""
    cone = wrench_cone(assembly, facets=False)
    F = _translation_matrix(assembly.n_parts)
    rank, d0 = _allowed_line(cone, F)
    if rank >= 2 or cone.dim == 0:
        return TranslationSet("empty", ())
    if rank == 1:
        robust = _RobustMembership(cone, _robust_radius(cone))
        found, unknown = [], 0
        for sg in (1.0, -1.0):
            r = robust.test(F @ (sg * d0))
            unknown += r is None
            if r:
                found.append(_angle(sg * d0))
        ts = _antipodal_or_arc(found)
        if unknown:
            ts = TranslationSet(ts.kind, ts.intervals, _unknown_note(
                unknown, "translation LP", robust.detail).replace("twist(s) labelled U",
                                                                  "direction(s) left out"))
        return ts
    k = cone.dim
    Fk, Gk = cone.U.T @ F, cone.U.T @ cone.G
    E = np.sqrt(2.0) * _robust_radius(cone) * np.hstack([np.eye(k), -np.eye(k)])
    pts, unknown = [], 0
    for fixed in (0, 1):
        for value in (1.0, -1.0):
            for maximize in (False, True):
                v = translation_extreme(Fk, Gk, fixed, value, maximize, E)
                if v is None:
                    continue
                if np.isnan(v):
                    unknown += 1
                    continue
                d = np.empty(2)
                d[fixed], d[1 - fixed] = value, v
                pts.append(_angle(d))
    note = (f"{unknown} of the 8 translation LPs could not be decided by HiGHS under any "
            "setting; their end points were left out (the set can only shrink)"
            if unknown else "")
    ts = _translation_set_of_points(pts)
    return TranslationSet(ts.kind, ts.intervals, note)


def _translation_set_of_points(pts: list[float]) -> TranslationSet:
    """The P set from the extreme directions the eight LPs found (Section V-C)."""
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
