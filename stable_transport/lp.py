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
        self._rows = np.arange(self.G.shape[0], dtype=np.int32)
        self._h = self._model(np.zeros(self.G.shape[0]))

    def _model(self, x: np.ndarray):
        D, M = self.G.shape
        h = _highs()
        _pass(h, np.zeros(M), self.G, x, x, np.zeros(M), np.full(M, np.inf))
        return h

    def contains(self, x: np.ndarray) -> bool:
        x = np.asarray(x, dtype=float)
        if self.G.shape[1] == 0:
            return bool(np.all(np.abs(x) <= FEAS_TOL))
        self._h.changeRowsBounds(len(x), self._rows, x, x)
        try:
            return _run(self._h) == "optimal"
        except SolverError:
            # A warm-started solve can end with status Unknown (seen after a few infeasible
            # right-hand sides); solve this one from scratch before calling it a failure.
            self._h = self._model(x)
            return _run(self._h) == "optimal"


def support_gaps(Xn: np.ndarray, G: np.ndarray, *, chunk: int = 128) -> np.ndarray:
    """L-infinity distance between each twist's support polyhedra and the wrench cone.

    The I test of Section V-A with a slack: ``min t`` over ``a^i`` (one simplex per part over
    its 8 corners) and ``b >= 0`` subject to ``|S a - G b| <= t`` componentwise; zero means
    feasible (not I). ``Xn`` (B, n, 3, 8) normalized corners, ``G`` (3n, M) generators.
    Twists are solved ``chunk`` at a time as one block-diagonal LP (the blocks share no
    variable, so minimizing the sum of the t's minimizes each).
    """
    Xn = np.asarray(Xn, dtype=float)
    B, n = Xn.shape[:2]
    D, M = G.shape
    na = 8 * n
    R, C = 2 * D + n, na + M + 1
    tmpl = np.zeros((R, C))
    tmpl[:D, na:na + M] = -G
    tmpl[D:2 * D, na:na + M] = G
    tmpl[:2 * D, -1] = -1.0
    for i in range(n):
        tmpl[2 * D + i, 8 * i:8 * i + 8] = 1.0
    row_lo = np.concatenate([np.full(2 * D, -np.inf), np.ones(n)])
    row_hi = np.concatenate([np.zeros(2 * D), np.ones(n)])
    out = np.empty(B)
    for s in range(0, B, chunk):
        X = Xn[s:s + chunk]
        b = len(X)
        blocks = np.broadcast_to(tmpl, (b, R, C)).copy()
        S = np.zeros((b, D, na))
        for i in range(n):
            S[:, 3 * i:3 * i + 3, 8 * i:8 * i + 8] = X[:, i]
        blocks[:, :D, :na] = S
        blocks[:, D:2 * D, :na] = -S
        bj, r, c = np.nonzero(blocks)
        A = sp.csc_matrix((blocks[bj, r, c], (bj * R + r, bj * C + c)), shape=(b * R, b * C))
        cost = np.zeros((b, C))
        cost[:, -1] = 1.0
        h = _highs()
        _pass(h, cost.ravel(), A, np.tile(row_lo, b), np.tile(row_hi, b), np.zeros(b * C),
              np.full(b * C, np.inf))
        if _run(h) != "optimal":
            raise SolverError("the slack I test cannot be infeasible", solver="HiGHS",
                              status="infeasible")
        x = np.asarray(h.getSolution().col_value).reshape(b, C)
        out[s:s + b] = np.maximum(x[:, -1], 0.0)
    return out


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
