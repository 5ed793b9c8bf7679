"""Small linear programs on HiGHS (highspy), with a model reused across right-hand sides.

Every status other than optimal or infeasible is a ``SolverError`` carrying HiGHS's status:
a solver failure is never read as a label.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .errors import SolverError

FEAS_TOL = 1e-10
"""HiGHS primal and dual feasibility tolerances."""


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


def _highs():
    h = _new_highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("primal_feasibility_tolerance", FEAS_TOL)
    h.setOptionValue("dual_feasibility_tolerance", FEAS_TOL)
    h.setOptionValue("random_seed", 0)
    return h


def _pass(h, c, A, row_lo, row_hi, col_lo, col_hi):
    import highspy

    A = sp.csc_matrix(A)
    lp = highspy.HighsLp()
    lp.num_col_ = A.shape[1]
    lp.num_row_ = A.shape[0]
    lp.col_cost_ = np.asarray(c, dtype=float)
    lp.col_lower_ = np.asarray(col_lo, dtype=float)
    lp.col_upper_ = np.asarray(col_hi, dtype=float)
    lp.row_lower_ = np.asarray(row_lo, dtype=float)
    lp.row_upper_ = np.asarray(row_hi, dtype=float)
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = A.indptr.astype(np.int32)
    lp.a_matrix_.index_ = A.indices.astype(np.int32)
    lp.a_matrix_.value_ = A.data.astype(float)
    status = h.passModel(lp)
    if status == highspy.HighsStatus.kError:
        raise SolverError("could not pass the model", solver="HiGHS", status=status)


def _run(h) -> str:
    """Run and return 'optimal' or 'infeasible'; raise on anything else."""
    import highspy

    h.run()
    ms = h.getModelStatus()
    if ms == highspy.HighsModelStatus.kOptimal:
        return "optimal"
    if ms == highspy.HighsModelStatus.kInfeasible:
        return "infeasible"
    raise SolverError("linear program not solved", solver="HiGHS", status=h.modelStatusToString(ms))


class ConeMembership:
    """Is ``x`` in cone(G) = {G b : b >= 0}? One HiGHS model, right-hand sides swapped."""

    def __init__(self, G: np.ndarray):
        self.G = np.asarray(G, dtype=float)
        D, M = self.G.shape
        self._h = _highs()
        _pass(self._h, np.zeros(M), self.G if M else np.zeros((D, 0)), np.zeros(D), np.zeros(D),
              np.zeros(M), np.full(M, np.inf))
        self._rows = np.arange(D, dtype=np.int32)

    def contains(self, x: np.ndarray) -> bool:
        x = np.asarray(x, dtype=float)
        if self.G.shape[1] == 0:
            return bool(np.all(np.abs(x) <= FEAS_TOL))
        self._h.changeRowsBounds(len(x), self._rows, x, x)
        return _run(self._h) == "optimal"


def support_gap(X: np.ndarray, G: np.ndarray, n_parts: int) -> float:
    """L-infinity distance between the support polytope and the wrench cone (the I test).

    ``min t`` over ``a`` (one simplex per part, 8 corners each), ``b >= 0`` subject to
    ``|X a - G b| <= t`` componentwise, where X (3n, 8n) is block diagonal with each
    part's normalized corners (Section V-A with a slack; zero means feasible).
    """
    D, na = X.shape
    M = G.shape[1]
    nc = na // n_parts
    # columns: a (na), b (M), t (1)
    ones = np.ones((D, 1))
    top = sp.hstack([sp.csr_matrix(X), sp.csr_matrix(-G), sp.csr_matrix(-ones)])
    bot = sp.hstack([sp.csr_matrix(-X), sp.csr_matrix(G), sp.csr_matrix(-ones)])
    simplex = sp.hstack([sp.kron(sp.eye(n_parts), np.ones((1, nc))),
                         sp.csr_matrix((n_parts, M + 1))])
    A = sp.vstack([top, bot, simplex]).tocsc()
    lo = np.concatenate([np.full(2 * D, -np.inf), np.ones(n_parts)])
    hi = np.concatenate([np.zeros(2 * D), np.ones(n_parts)])
    c = np.zeros(na + M + 1)
    c[-1] = 1.0
    h = _highs()
    _pass(h, c, A, lo, hi, np.zeros(na + M + 1), np.full(na + M + 1, np.inf))
    if _run(h) != "optimal":
        raise SolverError("the slack I test cannot be infeasible", solver="HiGHS",
                          status="infeasible")
    return float(h.getInfo().objective_function_value)


def translation_extreme(F: np.ndarray, G: np.ndarray, fixed: int, fixed_value: float,
                        maximize: bool, perturb: np.ndarray) -> float | None:
    """One of the eight LPs of Section V-C (derived in docs/derivations.md).

    On the square edge ``d[fixed] = fixed_value``, ``-1 <= d[free] <= 1``, find the extreme
    ``d[free]`` such that ``F d + e in cone(G)`` for every perturbation column e of
    ``perturb`` (robust margin; pass a zero column for the plain test). None if infeasible.
    """
    free = 1 - fixed
    D, M = G.shape
    P = perturb.shape[1]
    # columns: d_free (1), then one b block per perturbation
    blocks = sp.block_diag([sp.csr_matrix(G)] * P) if M else sp.csr_matrix((D * P, 0))
    A = sp.hstack([sp.csr_matrix(np.tile(-F[:, [free]], (P, 1))), blocks]).tocsc()
    rhs = (np.tile(F[:, fixed] * fixed_value, P) + perturb.T.reshape(-1))
    c = np.zeros(1 + M * P)
    c[0] = -1.0 if maximize else 1.0
    h = _highs()
    col_lo = np.concatenate([[-1.0], np.zeros(M * P)])
    col_hi = np.concatenate([[1.0], np.full(M * P, np.inf)])
    _pass(h, c, A, rhs, rhs, col_lo, col_hi)
    if _run(h) == "infeasible":
        return None
    return float(h.getSolution().col_value[0])
