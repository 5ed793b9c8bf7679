"""Small linear programs on HiGHS (highspy), robust to the solver's bad days.

Every LP is solved by :func:`solve`: a cascade of HiGHS settings (``ATTEMPTS``: defaults, then
presolve off, primal simplex, interior point with crossover, no scaling, looser tolerances),
each answer checked before it is believed (a claimed optimum must satisfy the constraints in
our own arithmetic, to ``CHECK_TOL``). An LP that no attempt decides has status
``"unknown"``: callers turn that into the label U with a note, never into P or I, and never
into an exception. (Seen: status Unbounded on the bounded slack LP of a jaw with
mu = 0.5 + 1e-9, status Unknown on a translation LP of a jaw with mu = 0.5 + 1e-7 and on
warm-started membership LPs; every one is decided by a later attempt.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FEAS_TOL = 1e-10
"""HiGHS primal and dual feasibility tolerances (the first attempts)."""
CHECK_TOL = 1e-9
"""A claimed solution must satisfy every constraint to this (absolute, in the LP's own units:
normalized wrenches of size ~1) when recomputed here."""

ATTEMPTS: tuple[tuple[str, dict], ...] = (
    ("defaults", {}),
    ("presolve off", {"presolve": "off"}),
    ("presolve off, primal simplex", {"presolve": "off", "simplex_strategy": 4}),
    ("interior point, crossover", {"presolve": "off", "solver": "ipm", "run_crossover": "on"}),
    ("no scaling, primal simplex", {"presolve": "off", "simplex_strategy": 4,
                                    "simplex_scale_strategy": 0}),
    ("interior point, tolerance 1e-9", {"solver": "ipm", "run_crossover": "on",
                                        "primal_feasibility_tolerance": 1e-9,
                                        "dual_feasibility_tolerance": 1e-9}),
)
"""HiGHS option sets tried in turn until one gives a checked optimum or infeasibility."""

_BANNER_DONE = False


def _new_highs():
    """A Highs object; the first one prints a banner on stdout, which we swallow at the file
    descriptor level so that mechanics never writes to the terminal."""
    global _BANNER_DONE
    import highspy

    if _BANNER_DONE:
        return highspy.Highs()
    import os
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
            h.setOptionValue("output_flag", False)
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    _BANNER_DONE = True
    return h


def _highs(options: dict | None = None):
    h = _new_highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("primal_feasibility_tolerance", FEAS_TOL)
    h.setOptionValue("dual_feasibility_tolerance", FEAS_TOL)
    h.setOptionValue("random_seed", 0)
    for k, v in (options or {}).items():
        h.setOptionValue(k, v)
    return h


@dataclass(frozen=True)
class CSC:
    """A sparse matrix in compressed sparse columns (what HiGHS takes), with ``A @ x``; built
    here so that the classifier's LPs do not need scipy.sparse (a slow import)."""

    shape: tuple[int, int]
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray

    @staticmethod
    def of(A) -> CSC:
        """From a dense array or anything with scipy's ``tocsc()``."""
        if hasattr(A, "tocsc"):
            A = A.tocsc()
            A.sum_duplicates()
            A.sort_indices()
            return CSC(tuple(A.shape), A.indptr.astype(np.int32), A.indices.astype(np.int32),
                       A.data.astype(float))
        A = np.asarray(A, dtype=float)
        r, c = np.nonzero(A)
        return CSC.from_triplets(r, c, A[r, c], shape=A.shape)

    @staticmethod
    def from_triplets(rows, cols, vals, *, shape) -> CSC:
        """Entries ``(rows[k], cols[k]) = vals[k]`` (no duplicates)."""
        rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
        order = np.lexsort((rows, cols))
        counts = np.bincount(cols, minlength=shape[1])
        indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
        return CSC((int(shape[0]), int(shape[1])), indptr, rows[order].astype(np.int32),
                   np.asarray(vals, dtype=float)[order])

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        cols = np.repeat(np.arange(self.shape[1]), np.diff(self.indptr))
        return np.bincount(self.indices, weights=self.data * x[cols], minlength=self.shape[0])


@dataclass(frozen=True)
class LP:
    """``min c x`` s.t. ``row_lo <= A x <= row_hi``, ``col_lo <= x <= col_hi``."""

    c: np.ndarray
    A: CSC
    row_lo: np.ndarray
    row_hi: np.ndarray
    col_lo: np.ndarray
    col_hi: np.ndarray

    @staticmethod
    def of(c, A, row_lo, row_hi, col_lo, col_hi) -> LP:
        f = lambda v: np.asarray(v, dtype=float)  # noqa: E731
        return LP(f(c), A if isinstance(A, CSC) else CSC.of(A), f(row_lo), f(row_hi),
                  f(col_lo), f(col_hi))

    def violation(self, x: np.ndarray) -> float:
        """Largest violation of a row or column bound by ``x`` (0 when feasible)."""
        ax = self.A @ x
        v = [np.maximum(self.row_lo - ax, 0.0), np.maximum(ax - self.row_hi, 0.0),
             np.maximum(self.col_lo - x, 0.0), np.maximum(x - self.col_hi, 0.0)]
        return float(max((a.max(initial=0.0) for a in v), default=0.0))


@dataclass(frozen=True)
class LPResult:
    """``status``: 'optimal', 'infeasible' or 'unknown'; ``x`` the checked solution (optimal
    only); ``attempt``: the settings that decided it; ``detail``: HiGHS's last status."""

    status: str
    x: np.ndarray | None = None
    attempt: str = ""
    detail: str = ""


def _pass(h, lp: LP) -> bool:
    import highspy

    A = lp.A
    m = highspy.HighsLp()
    m.num_col_ = A.shape[1]
    m.num_row_ = A.shape[0]
    m.col_cost_ = lp.c
    m.col_lower_ = lp.col_lo
    m.col_upper_ = lp.col_hi
    m.row_lower_ = lp.row_lo
    m.row_upper_ = lp.row_hi
    m.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    m.a_matrix_.start_ = A.indptr
    m.a_matrix_.index_ = A.indices
    m.a_matrix_.value_ = A.data
    return h.passModel(m) != highspy.HighsStatus.kError


def _outcome(h, lp: LP, check) -> tuple[str, np.ndarray | None, str]:
    """Run ``h`` and read its answer: ('optimal', x) only if x passes our checks."""
    import highspy

    try:
        h.run()
    except Exception as exc:  # noqa: BLE001 - a solver crash is one more failed attempt
        return "failed", None, f"{type(exc).__name__}: {exc}"
    ms = h.getModelStatus()
    name = h.modelStatusToString(ms)
    if ms == highspy.HighsModelStatus.kInfeasible:
        return "infeasible", None, name
    if ms != highspy.HighsModelStatus.kOptimal:
        return "failed", None, name
    x = np.asarray(h.getSolution().col_value, dtype=float)
    if x.shape != (lp.A.shape[1],) or not np.all(np.isfinite(x)):
        return "failed", None, "no finite solution"
    if lp.violation(x) > CHECK_TOL or (check is not None and not check(x)):
        return "failed", None, f"{name}, but the solution fails the check"
    return "optimal", x, name


def solve(lp: LP, *, check=None, attempts=ATTEMPTS, can_be_infeasible: bool = True) -> LPResult:
    """Solve ``lp`` with each of ``attempts`` until one decides it (see the module docstring).

    ``check(x)`` may reject a claimed optimum (then the next attempt runs). With
    ``can_be_infeasible=False`` an 'infeasible' answer is a solver failure too.
    """
    detail = ""
    for name, options in attempts:
        h = _highs(options)
        if not _pass(h, lp):
            detail = "HiGHS rejected the model"
            continue
        status, x, detail = _outcome(h, lp, check)
        if status == "optimal":
            return LPResult("optimal", x, name, detail)
        if status == "infeasible" and can_be_infeasible:
            return LPResult("infeasible", None, name, detail)
    return LPResult("unknown", None, "", detail)


class ConeMembership:
    """Is ``x`` in cone(G) = {G b : b >= 0}? One warm HiGHS model with right-hand sides
    swapped; any doubtful answer is re-solved from scratch by :func:`solve`.

    :meth:`test` returns True (a checked b >= 0 with ``|G b - x| <= CHECK_TOL``), False
    (infeasible) or None (undecided); ``unknown`` counts the undecided calls.
    """

    def __init__(self, G: np.ndarray):
        self.G = np.asarray(G, dtype=float)
        self._rows = np.arange(self.G.shape[0], dtype=np.int32)
        self._h = None
        self.unknown = 0
        self.detail = ""

    def _lp(self, x: np.ndarray) -> LP:
        D, M = self.G.shape
        return LP.of(np.zeros(M), self.G, x, x, np.zeros(M), np.full(M, np.inf))

    def test(self, x: np.ndarray) -> bool | None:
        x = np.asarray(x, dtype=float)
        if self.G.shape[1] == 0:
            return bool(np.all(np.abs(x) <= CHECK_TOL))
        lp = self._lp(x)
        if self._h is None:
            self._h = _highs()
            _pass(self._h, lp)
        else:
            self._h.changeRowsBounds(len(x), self._rows, x, x)
        status, _, _ = _outcome(self._h, lp, None)
        if status == "optimal":
            return True
        if status == "infeasible":
            return False
        self._h = None  # a warm model that failed once is not reused
        res = solve(lp)
        if res.status == "unknown":
            self.unknown += 1
            self.detail = res.detail
            return None
        return res.status == "optimal"

    def contains(self, x: np.ndarray) -> bool:
        """``test(x) is True``: an undecided LP does not put x in the cone."""
        return self.test(x) is True


@dataclass(frozen=True)
class Gaps:
    """Per twist the L-infinity gap (NaN where undecided) and HiGHS's last status there."""

    gap: np.ndarray
    detail: str = ""

    @property
    def unknown(self) -> np.ndarray:
        return np.isnan(self.gap)


def _gap_lp(X: np.ndarray, G: np.ndarray) -> LP:
    """The slack I LP of ``support_gaps`` for a chunk of twists, block diagonal."""
    b, n, _, K = X.shape
    D, M = G.shape
    na = K * n
    R, C = 2 * D + n, na + M + 1
    tmpl = np.zeros((R, C))
    tmpl[:D, na:na + M] = -G
    tmpl[D:2 * D, na:na + M] = G
    tmpl[:2 * D, -1] = -1.0
    for i in range(n):
        tmpl[2 * D + i, K * i:K * i + K] = 1.0
    blocks = np.broadcast_to(tmpl, (b, R, C)).copy()
    S = np.zeros((b, D, na))
    for i in range(n):
        S[:, 3 * i:3 * i + 3, K * i:K * i + K] = X[:, i]
    blocks[:, :D, :na] = S
    blocks[:, D:2 * D, :na] = -S
    bj, r, c = np.nonzero(blocks)
    A = CSC.from_triplets(bj * R + r, bj * C + c, blocks[bj, r, c], shape=(b * R, b * C))
    row_lo = np.concatenate([np.full(2 * D, -np.inf), np.ones(n)])
    row_hi = np.concatenate([np.zeros(2 * D), np.ones(n)])
    cost = np.zeros((b, C))
    cost[:, -1] = 1.0
    return LP.of(cost.ravel(), A, np.tile(row_lo, b), np.tile(row_hi, b), np.zeros(b * C),
                 np.full(b * C, np.inf))


def _gap_of(x: np.ndarray, X: np.ndarray, G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(LP's t, recomputed L-inf residual) per twist of a chunk solution ``x``."""
    b, n, _, K = X.shape
    M = G.shape[1]
    C = K * n + M + 1
    x = x.reshape(b, C)
    a = np.clip(x[:, :K * n], 0.0, None).reshape(b, n, K)
    a = a / np.where(a.sum(axis=2, keepdims=True) > 0, a.sum(axis=2, keepdims=True), 1.0)
    s = np.einsum("bnjk,bnk->bnj", X, a).reshape(b, -1)
    w = np.clip(x[:, K * n:K * n + M], 0.0, None) @ G.T
    return x[:, -1], np.abs(s - w).max(axis=1)


def support_gaps(Xn: np.ndarray, G: np.ndarray, *, chunk: int = 128) -> np.ndarray:
    """:func:`gap_lps`'s gaps alone (NaN where undecided)."""
    return gap_lps(Xn, G, chunk=chunk).gap


def gap_lps(Xn: np.ndarray, G: np.ndarray, *, chunk: int = 128) -> Gaps:
    """L-infinity distance between each twist's support polyhedra and the wrench cone.

    The I test of Section V-A with a slack: ``min t`` over ``a^i`` (one simplex per part over
    its K corners) and ``b >= 0`` subject to ``|S a - G b| <= t`` componentwise; zero means
    feasible (not I). ``Xn`` (B, n, 3, K) normalized corners, ``G`` (3n, M) generators.
    Twists are solved ``chunk`` at a time as one block-diagonal LP (the blocks share no
    variable, so minimizing the sum of the t's minimizes each); a chunk that no attempt
    solves is split down to single twists. The optimum's primal solution is checked (its
    residual recomputed here must not exceed t by more than ``CHECK_TOL``); the gap of a twist
    that stays undecided is NaN.
    """
    Xn = np.asarray(Xn, dtype=float)
    B = Xn.shape[0]
    out = np.full(B, np.nan)
    detail = ""
    todo = [(s, min(s + chunk, B)) for s in range(0, B, chunk)]
    while todo:
        lo, hi = todo.pop(0)
        X = Xn[lo:hi]

        def check(x, X=X):
            t, resid = _gap_of(x, X, G)
            return bool(np.all(resid <= t + CHECK_TOL))

        res = solve(_gap_lp(X, G), check=check, can_be_infeasible=False)
        if res.status == "optimal":
            out[lo:hi] = np.maximum(_gap_of(res.x, X, G)[0], 0.0)
        elif hi - lo > 1:
            mid = (lo + hi) // 2
            todo[:0] = [(lo, mid), (mid, hi)]
        else:
            detail = res.detail
    return Gaps(out, detail)


def translation_extreme(F: np.ndarray, G: np.ndarray, fixed: int, fixed_value: float,
                        maximize: bool, perturb: np.ndarray) -> float | None:
    """One of the eight LPs of Section V-C (derived in docs/derivations.md).

    On the square edge ``d[fixed] = fixed_value``, ``-1 <= d[free] <= 1``, find the extreme
    ``d[free]`` such that ``F d + e in cone(G)`` for every perturbation column e of
    ``perturb`` (robust margin; pass a zero column for the plain test). None if infeasible,
    NaN if no attempt decides the LP.
    """
    import scipy.sparse as sp

    free = 1 - fixed
    D, M = G.shape
    P = perturb.shape[1]
    # columns: d_free (1), then one b block per perturbation
    blocks = sp.block_diag([sp.csr_matrix(G)] * P) if M else sp.csr_matrix((D * P, 0))
    A = sp.hstack([sp.csr_matrix(np.tile(-F[:, [free]], (P, 1))), blocks]).tocsc()
    rhs = (np.tile(F[:, fixed] * fixed_value, P) + perturb.T.reshape(-1))
    c = np.zeros(1 + M * P)
    c[0] = -1.0 if maximize else 1.0
    col_lo = np.concatenate([[-1.0], np.zeros(M * P)])
    col_hi = np.concatenate([[1.0], np.full(M * P, np.inf)])
    res = solve(LP.of(c, A, rhs, rhs, col_lo, col_hi))
    if res.status == "infeasible":
        return None
    if res.status == "unknown":
        return float("nan")
    return float(res.x[0])
