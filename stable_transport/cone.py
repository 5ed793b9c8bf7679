"""The generatable wrench cone of an assembly and its facets, exact and verified.

The contacts do not change while the assembly moves with the pusher, so the stacked part
wrenches the contacts can generate form one polyhedral convex cone K = {G b : b >= 0} in
R^(3n), fixed per assembly (issue 3). We work in *normalized* wrench coordinates, per part
``(f_x / f_max, f_y / f_max, tau_cm / (f_max r))`` with the moment taken about the part's CM,
so every number below is free of units, masses and gravity.

K spans a linear subspace lin(K) = span(G) of dimension k (k < 3n with frictionless contacts:
the paper's equality constraints). With an orthonormal basis U of lin(K) and N of its
complement, x is in K iff ``N^T x = 0`` and ``A (U^T x) <= 0``, where the rows of A are the
facet normals of the full-dimensional cone U^T K in R^k.

K is that of the contacts exactly as given (exact.py: floats read as rationals, nothing
merged, issue 21); fragile geometry (nearly opposite friction edges) narrows the cone a P
must hold in (:func:`p_assembly`); k is the exact rank, and the facets are computed in exact
integer arithmetic (Normaliz) and verified before they are kept (facets.py): ``A`` is not
None only when ``verification.ok`` (docs/exactness.md, "The wrench cone's facets").
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .contacts import pushing_generators
from .errors import SolverError
from .facets import NOT_COMPUTED, FacetVerification, array_digest
from .model import Assembly

RANK_TOL = 1e-10
"""Relative singular-value threshold for the dimension of lin(K)."""


@dataclass(frozen=True)
class WrenchCone:
    """Generatable wrench cone in normalized coordinates (see module docstring).

    ``T`` (3n, 3n) maps assembly-frame stacked wrenches to normalized ones. ``G`` are the
    normalized unit generators (3n, M). ``U`` (3n, k) and ``N`` (3n, 3n-k) are orthonormal
    bases of lin(K) and its complement; ``A`` (F, k) unit facet normals in U coordinates
    (``A z <= 0``), or None when the facets were not computed. ``full`` is True when K is
    the whole space (force closure).
    """

    T: np.ndarray
    G: np.ndarray
    U: np.ndarray
    N: np.ndarray
    A: np.ndarray | None
    n_parts: int
    verification: FacetVerification = NOT_COMPUTED
    """How the facets were computed and verified (facets.py). ``A`` is not None only when
    ``verification.ok``: a facet list that failed a check is never used."""

    @property
    def dim(self) -> int:
        return self.U.shape[1]

    @property
    def full(self) -> bool:
        """Force closure: every stacked wrench can be generated."""
        return self.N.shape[1] == 0 and self.A is not None and len(self.A) == 0

    @property
    def n_facets(self) -> int | None:
        return None if self.A is None else len(self.A)

    @cached_property
    def facet_plan(self) -> RowPlan | None:
        """Facet normals in the full space, W = A U^T (F, 3n), ready for batched evaluation."""
        return None if self.A is None or not len(self.A) else RowPlan(self.A @ self.U.T,
                                                                      self.n_parts)

    @cached_property
    def span_plan(self) -> RowPlan | None:
        """Rows of N^T (the equality constraints), ready for batched evaluation."""
        return RowPlan(self.N.T, self.n_parts) if self.N.shape[1] else None


class RowPlan:
    """Rows w (R, 3n) split per part into distinct unit directions times a scale, so that
    ``max_k w_i . x^{ik} = scale * max_k u . x^{ik}`` is reduced once per direction (facets
    of an assembly cone share few distinct part blocks: ~12% of rows on a 7-part chain)."""

    def __init__(self, W: np.ndarray, n: int):
        self.W = np.asarray(W, dtype=float)
        R = len(self.W)
        blocks = self.W.reshape(R, n, 3)
        self.dirs, self.index = [], np.empty((n, R), dtype=np.intp)
        self.scale = np.linalg.norm(blocks, axis=2).T  # (n, R)
        for i in range(n):
            unit = blocks[:, i] / np.where(self.scale[i] > 0, self.scale[i], 1.0)[:, None]
            u, inv = np.unique(np.round(unit, 12), axis=0, return_inverse=True)
            self.dirs.append(u)
            self.index[i] = inv.reshape(-1)
        self.n = n


CHECK_TOL = 1e-7
"""Tolerance of :func:`check_cone` (normalized units: generators have unit length)."""


def check_cone(cone: WrenchCone) -> str | None:
    """Why ``cone`` is not a consistent wrench cone, or None when it is one (cheap enough to
    run on every cone read from a cache: ~10 ms for 18,000 facets): shapes, finite numbers,
    orthonormal ``U`` and ``N`` spanning the space, generators in lin(K) and on the closed
    side of every facet; and when facets are present, a verification record that passed
    (facets.py) whose digest matches the arrays, so that the facet list is the one whose
    validity, rank and completeness were verified when it was computed."""
    n = cone.n_parts
    D = 3 * n
    arrays = {"T": cone.T, "G": cone.G, "U": cone.U, "N": cone.N}
    if cone.A is not None:
        arrays["A"] = cone.A
    for name, a in arrays.items():
        if not isinstance(a, np.ndarray) or a.ndim != 2 or not np.all(np.isfinite(a)):
            return f"{name} is not a finite matrix"
    k = cone.U.shape[1]
    if (cone.T.shape != (D, D) or cone.G.shape[0] != D or cone.U.shape[0] != D
            or cone.N.shape != (D, D - k)):
        return "array shapes do not match the number of parts"
    Q = np.hstack([cone.U, cone.N])
    if not np.allclose(Q.T @ Q, np.eye(D), atol=1e-9):
        return "U and N are not orthonormal bases of complementary subspaces"
    if cone.G.shape[1] and np.abs(cone.N.T @ cone.G).max(initial=0.0) > CHECK_TOL:
        return "a generator lies outside lin(K)"
    if cone.A is not None and len(cone.A):
        if cone.A.shape[1] != k or not np.allclose(np.linalg.norm(cone.A, axis=1), 1.0,
                                                   atol=1e-9):
            return "facet normals are not unit vectors in lin(K) coordinates"
        if (cone.A @ (cone.U.T @ cone.G)).max(initial=-np.inf) > CHECK_TOL:
            return "a generator lies on the open side of a facet"
    if cone.A is not None:
        v = cone.verification
        if not isinstance(v, FacetVerification) or not v.ok:
            return "the facets are not verified"
        if v.n_facets != len(cone.A):
            return "the facet count differs from the verified one"
        if v.digest != array_digest(cone.T, cone.G, cone.U, cone.N, cone.A):
            return "the arrays differ from the verified ones (digest mismatch)"
    return None


def normalization(assembly: Assembly) -> np.ndarray:
    """Diagonal T mapping stacked wrenches whose part blocks have their torque about that
    part's CM (as :func:`~stable_transport.contacts.pushing_generators` and
    :func:`~stable_transport.support.cm_support_corners` give them) to normalized ones: per
    part ``diag(1/f_max, 1/f_max, 1/(f_max r))``.

    The moment about the CM is computed where the wrench is made (from ``x - c``), never as
    ``tau_0 - c x f`` from a torque about a far origin, which cancels catastrophically when
    the assembly lies 1e7 sizes away from it.
    """
    scale = np.column_stack([assembly.f_max, assembly.f_max,
                             assembly.f_max * assembly.support_radii]).ravel()
    return np.diag(1.0 / scale)


def prune_redundant(G: np.ndarray, *, indices: bool = False) -> np.ndarray:
    """Drop generators that lie in the cone of the others (HiGHS membership LPs), so that
    near-duplicate contacts (a finely split edge) do not reach the facet engine. A solver
    failure keeps the generator (keeping one is always correct). With ``indices`` the kept
    column indices are returned instead of the columns."""
    from .lp import ConeMembership

    keep = list(range(G.shape[1]))
    for j in range(G.shape[1]):
        others = [i for i in keep if i != j]
        try:
            inside = bool(others) and ConeMembership(G[:, others]).contains(G[:, j])
        except SolverError:
            inside = False
        if inside:
            keep = others
    return np.asarray(keep, dtype=int) if indices else G[:, keep]


def pusher_first_order(G: np.ndarray, n: int) -> np.ndarray:
    """Column order of G by breadth-first depth from the pusher of the parts each generator
    touches (the double description runs much faster when it grows the cone outward from
    the pusher: 1 s instead of 10 s on a chain of 7 blocks)."""
    touched = [np.unique(np.flatnonzero(np.abs(G[:, j]) > 1e-14) // 3) for j in range(G.shape[1])]
    depth = np.full(n, np.inf)
    frontier = {int(t[0]) for t in touched if len(t) == 1}
    d = 0
    while frontier:
        for i in frontier:
            depth[i] = d
        nxt = set()
        for t in touched:
            if len(t) == 2 and any(depth[i] == d for i in t):
                nxt |= {int(i) for i in t if not np.isfinite(depth[i])}
        frontier, d = nxt, d + 1
    key = [(max(depth[t]) if len(t) else 0.0, max(t) if len(t) else 0) for t in touched]
    return np.array(sorted(range(len(key)), key=lambda j: key[j]), dtype=int)


_ROW_ORDERS = ("MAX_CUTOFF", "MIN_INDEX", "LEX_MIN", "MIX_CUTOFF")
"""cddlib row orders of the float double description (:func:`float_facets`, kept as an
independent cross-check of the exact engine; not used for labels)."""


def _merge(parts: list[np.ndarray]) -> np.ndarray:
    """Union of facet lists (unit rows), duplicates removed, in a canonical (sorted) order so
    that the result does not depend on which row order finished first."""
    A = np.vstack(parts)
    _, idx = np.unique(np.round(A, 8), axis=0, return_index=True)
    return A[idx]


def float_facets(G: np.ndarray, U: np.ndarray, want: int = 2) -> np.ndarray:
    """Float double description (cddlib): facets from the first ``want`` row orders that
    succeed, merged. Unverified: a cross-check and benchmark baseline only."""
    found, last = [], None
    for order in _ROW_ORDERS:
        try:
            found.append(_facets_once(G, U, order))
        except SolverError as exc:
            last = exc
        if len(found) == want:
            break
    if not found:
        raise last
    return _merge(found)


def _facets_once(G: np.ndarray, U: np.ndarray, order: str) -> np.ndarray:
    """Unit facet normals A (``A z <= 0``, z = U^T x) of K = {G b : b >= 0}, float cddlib.

    cddlib's equality rows (``lin_set``) must be exactly lin(K)'s complement: 3n - k of
    them. Float cddlib sometimes reports more (it takes a normal tilted by 1e-8 rad for
    parallel), and dropping those rows turned K into a cylinder (issue 13's false P): such
    an answer is an error here. Each inequality is expressed in the coordinates of lin(K).
    """
    import cdd

    D, m = G.shape
    rays = np.hstack([np.zeros((m, 1)), G.T])
    mat = cdd.matrix_from_array(rays.tolist(), rep_type=cdd.RepType.GENERATOR)
    try:
        poly = cdd.polyhedron_from_matrix(mat, row_order=getattr(cdd.RowOrderType, order))
        ineq = cdd.copy_inequalities(poly)
    except Exception as exc:  # cddlib numerical failure
        raise SolverError(str(exc), solver="cdd", status=type(exc).__name__) from exc
    if len(ineq.lin_set) != D - U.shape[1]:
        raise SolverError(f"cddlib reports {len(ineq.lin_set)} equalities for a cone of "
                          f"codimension {D - U.shape[1]}", solver="cdd", status="lin_set")
    H = np.array(ineq.array, dtype=float).reshape(-1, D + 1)
    keep = np.setdiff1d(np.arange(len(H)), np.fromiter(ineq.lin_set, int, len(ineq.lin_set)))
    A = -H[keep, 1:] @ U  # b + W x >= 0 with b = 0  ->  (-W) x <= 0, in lin(K) coordinates
    A = A[np.linalg.norm(A, axis=1) > 1e-12]
    A = A / np.linalg.norm(A, axis=1, keepdims=True) if len(A) else A.reshape(0, U.shape[1])
    # Sanity: every generator satisfies every facet.
    if len(A) and np.max(A @ (U.T @ G)) > 1e-7:
        raise SolverError("facets do not contain the generators", solver="cdd",
                          status="inconsistent")
    return A


FACET_TIME_LIMIT = 60.0
"""Seconds the facet computation may take before we give up on facets (``A`` is None)."""
ENGINE_ATTEMPTS = 3
"""Engine runs (another column order, GMP integers) before a cone is left without facets."""
_INPROCESS_DIM = 15
"""Cones of at most this dimension are computed in-process (milliseconds); larger ones in
the worker process of ``facets.py``, under the time limit."""


def _facets(columns, k: int, time_limit: float, attempt: int = 0):
    """Exact support hyperplanes of cone(columns) (facets.normaliz_facets); None on timeout."""
    from .facets import normaliz_facets

    return normaliz_facets(columns, time_limit=time_limit, in_process=k <= _INPROCESS_DIM,
                           attempt=attempt)


def wrench_cone(assembly: Assembly, *, facets: bool = True,
                time_limit: float | None = None) -> WrenchCone:
    """The assembly's generatable wrench cone, cached on the assembly.

    With ``facets=True`` the facets are computed, unless the double description takes longer
    than ``time_limit`` seconds (default ``FACET_TIME_LIMIT``): then ``A`` is None and callers
    fall back to linear programs.
    """
    limit = FACET_TIME_LIMIT if time_limit is None else time_limit
    if not facets:
        return assembly.cached(("wrench_cone", False), lambda: _build(assembly, False, limit))
    # The first computation's time limit decides: later calls reuse the cached cone.
    return assembly.cached(("wrench_cone", True), lambda: _build(assembly, True, limit))


def _build(assembly: Assembly, facets: bool, time_limit: float) -> WrenchCone:
    """Read the contacts exactly as given (exact.py: no merging), build the float generators,
    lin(K) (its dimension exact), and with ``facets`` the exact facets, verified
    (facets.py) before they are kept."""
    from .exact import exact_generators, normalized_columns
    from .facets import exact_rank

    n = assembly.n_parts
    T = normalization(assembly)
    ex = exact_generators(assembly)
    rows = ex.matrix()
    if len(pushing_generators(assembly).T) != ex.n:  # pushing_generators changed its columns
        raise SolverError("the exact generators do not match pushing_generators",
                          solver="exact", status="columns")
    # float generators rounded from the exact ones (no cancellation far from the origin)
    G = normalized_columns(ex, assembly)
    if G.shape[1]:
        G = G / np.linalg.norm(G, axis=0)
        k = exact_rank(rows)
        u, s, _ = np.linalg.svd(G, full_matrices=True)
        k_float = int(np.sum(s > RANK_TOL * s[0])) if len(s) else 0
        if k_float == k:
            U, N = u[:, :k], u[:, k:]
        else:  # a near-dependency the float SVD misjudges: lin(K) from exact data
            U, N = _exact_span(rows, assembly, ex, k)
    else:
        U, N, k = np.eye(3 * n), np.zeros((3 * n, 0)), 0
    A, ver = None, NOT_COMPUTED
    if facets:
        A, ver = _verified_facets(G, U, rows, k, assembly, ex, time_limit)
    if A is not None:
        ver = ver.replace(digest=array_digest(T, G, U, N, A))
    return WrenchCone(T=T, G=G, U=U, N=N, A=A, n_parts=n, verification=ver)


def _exact_span(rows, asm: Assembly, ex, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal bases U (3n, k) of lin(K) and N of its complement from the exact
    equations (the integer null space of G^T), mapped to normalized coordinates."""
    from .exact import to_float_rows, to_normalized
    from .facets import exact_nullspace

    D = len(rows)
    E = exact_nullspace([list(c) for c in ex.columns])  # x with g . x = 0 for every g
    En = to_normalized(to_float_rows(E), asm, ex.ref) if E else np.zeros((0, D))
    q, _ = np.linalg.qr(np.hstack([En.T, np.eye(D)]))
    return q[:, len(E):], q[:, :len(E)]


def _pruned(G: np.ndarray, columns) -> list[int]:
    """Indices of the generators given to the engine: exact duplicates removed, then those
    the membership LPs find in the cone of the others (a hint only: the verification
    checks every generator against every facet in exact arithmetic)."""
    seen, keep = set(), []
    for j, c in enumerate(columns):
        if c not in seen and any(c):
            seen.add(c)
            keep.append(j)
    return [keep[j] for j in prune_redundant(G[:, keep], indices=True)]


def _engine(G, rows, k, asm, ex, time_limit, attempt: int = 0):
    """Exact facets of K from the engine: (EngineResult, the generators it was given, in
    order) or (None, why). The generators are pruned by float LPs first; one that the
    exact answer puts outside (or off lin(K)) is given back and the engine runs again."""
    import time

    from .facets import int_matmul

    keep = _pruned(G, ex.columns)
    t = time.monotonic()
    seconds = 0.0
    while True:
        order = pusher_first_order(G[:, keep], asm.n_parts)
        given = [keep[j] for j in order]
        left = time_limit - (time.monotonic() - t)
        try:
            res = (_facets([ex.columns[j] for j in given], k, left, attempt) if left > 0
                   else None)
        except SolverError as exc:
            return None, f"the facet engine failed: {exc}"
        if res is None:
            return None, f"the facet computation took longer than {time_limit:g} s"
        seconds += res.seconds
        out = sorted(set(range(len(ex.columns))) - set(keep))
        if not out:
            break
        rest = [[r[j] for j in out] for r in rows]
        bad = np.zeros(len(out), dtype=bool)
        if res.hyperplanes:
            bad |= (int_matmul(res.hyperplanes, rest) < 0).any(axis=0)
        if res.equations:
            bad |= (int_matmul(res.equations, rest) != 0).any(axis=0)
        if not bad.any():
            break
        keep = sorted(set(keep) | {out[j] for j in np.flatnonzero(bad)})
    return dataclasses.replace(res, seconds=seconds), given


def _float_facets_of(H, equations, asm, ex, U) -> np.ndarray:
    """Unit float normals in U coordinates of exact hyperplanes ``h . x_raw >= 0``."""
    from .exact import reduce_modulo, to_float_rows, to_normalized

    if not H:
        return np.zeros((0, U.shape[1]))
    a = -to_normalized(to_float_rows(reduce_modulo(H, equations)), asm, ex.ref) @ U
    norm = np.linalg.norm(a, axis=1, keepdims=True)
    return a / np.where(norm > 0, norm, 1.0)


def _verified_facets(G, U, rows, k, asm, ex, time_limit):
    """(A, verification): exact facets and the checks of facets.verify_facets; A is None
    unless every check passed."""
    import time

    from .facets import verify_facets

    method = "normaliz (exact integers)"
    if k == 0:
        return np.zeros((0, 0)), FacetVerification(
            ok=True, method="trivial (K = {0})", completeness="trivial", n_facets=0)
    t = time.monotonic()
    failed = []
    for attempt in range(ENGINE_ATTEMPTS):  # a list that fails verification: run again
        left = time_limit - (time.monotonic() - t)
        res, given = _engine(G, rows, k, asm, ex, left, attempt) if left > 0 else (
            None, f"the facet computation took longer than {time_limit:g} s")
        if res is None:
            return None, FacetVerification(ok=False, method=method, reason="; ".join(
                failed + [given])).timed(engine_seconds=time.monotonic() - t)
        A = _float_facets_of(res.hyperplanes, res.equations, asm, ex, U)
        checked = verify_facets(res.hyperplanes, res.equations, rows, k, A, U.T @ G,
                                subspace=res.subspace, method=method,
                                engine_seconds=res.seconds, extreme=given)
        if checked.verification.ok:
            break
        failed.append(f"attempt {attempt + 1}: {checked.verification.reason}")
    v = checked.verification
    if failed and v.ok:
        v = v.replace(method=f"{method}, after {len(failed)} rejected attempt(s)")
    elif failed:
        v = v.replace(reason="; ".join(failed))
    return checked.A, v


def p_assembly(assembly: Assembly) -> tuple[Assembly | None, str]:
    """The assembly whose wrench cone a P label must hold in, and a one-line note.

    Normally the assembly itself (note ''). When its geometry is fragile
    (:func:`stable_transport.exact.fragility`: friction edges of two contacts on the same parts
    opposite up to round-off, so the last bits of the input decide whether K contains their
    line, often force closure), the narrowed assembly of :func:`stable_transport.exact.narrowed`,
    whose cone lies inside K: P only where that smaller cone proves it, and I still from K
    itself (exact for the input as given). None when no narrowed cone is free of the
    fragility: then nothing is P. Cached on the assembly."""
    return assembly.cached(("p_assembly",), lambda: _p_assembly(assembly))


def _p_assembly(assembly: Assembly) -> tuple[Assembly | None, str]:
    from .exact import fragility, narrowed

    frag = fragility(assembly)
    if not frag.any:
        return assembly, ""
    inner = narrowed(assembly, frag)
    note = frag.note(assembly)
    if inner is None:
        note += " (no narrowed cone is free of it: no twist is labelled P)"
    return inner, note


PROOF_TIGHT = 1e-9
"""A loaded facet is tight at a generator when ``|a . g| <= PROOF_TIGHT`` (unit vectors)."""


def prove_facets(cone: WrenchCone, assembly: Assembly,
                 time_limit: float | None = None) -> str | None:
    """Why the facet list of ``cone`` (read from a cache) is not proven to be this assembly's,
    or None (issue 20, High-1: a checksum protects against damage, not against a writer).

    Nothing of the entry is trusted: the exact generators are rebuilt from the assembly and
    the exact engine recomputes the support hyperplanes; each is checked valid in exact
    integers (every generator on its closed side), the equations must number 3n - k, and the
    loaded list must be that list: as many facets, and the same set of generators on each
    (exact for the recomputed hyperplanes, |a . g| <= PROOF_TIGHT for the loaded normals),
    so no facet is missing, extra or moved. The float normals' accuracy is check_cone's."""
    from .exact import exact_generators
    from .facets import int_matmul

    if cone.A is None:
        return "it has no facets"
    k = cone.U.shape[1]
    if k == 0:
        return None if len(cone.A) == 0 else "facets listed for K = {0}"
    ex = exact_generators(assembly)
    rows = ex.matrix()
    limit = FACET_TIME_LIMIT if time_limit is None else time_limit
    cols = list(dict.fromkeys(c for c in ex.columns if any(c)))  # no pruning LPs: all of them
    try:
        res = _facets(cols, k, limit)
    except SolverError as exc:
        return f"its facets could not be recomputed to prove it ({exc})"
    if res is None:
        return f"its facets could not be recomputed within {limit:g} s to prove it"
    if len(res.equations) != 3 * assembly.n_parts - k:
        return "the recomputed equations do not match lin(K)"
    H = int_matmul(res.hyperplanes, rows) if res.hyperplanes else np.zeros((0, ex.n), int)
    if len(H) and (H < 0).any():
        return "a recomputed hyperplane is not valid (engine failure)"
    exact = {frozenset(np.flatnonzero(h == 0).tolist()) for h in H}
    Z = cone.U.T @ cone.G
    loaded = [frozenset(np.flatnonzero(np.abs(a @ Z) <= PROOF_TIGHT).tolist()) for a in cone.A]
    if len(loaded) != len(exact) or set(loaded) != exact:
        return (f"its {len(cone.A)} facets are not the {len(exact)} facets recomputed from "
                "the contacts (a forged or foreign entry)")
    return None
