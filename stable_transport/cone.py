"""The generatable wrench cone of an assembly and its facets (double description).

The contacts do not change while the assembly moves with the pusher, so the stacked part
wrenches the contacts can generate form one polyhedral convex cone K = {G b : b >= 0} in
R^(3n), fixed per assembly (issue 3). We work in *normalized* wrench coordinates, per part
``(f_x / f_max, f_y / f_max, tau_cm / (f_max r))`` with the moment taken about the part's CM,
so every number below is free of units, masses and gravity.

K spans a linear subspace lin(K) = span(G) of dimension k (k < 3n with frictionless contacts:
the paper's equality constraints). With an orthonormal basis U of lin(K) and N of its
complement, x is in K iff ``N^T x = 0`` and ``A (U^T x) <= 0``, where the rows of A are the
facet normals of the full-dimensional cone U^T K in R^k (pycddlib, double description).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .contacts import pushing_generators
from .errors import SolverError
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

    def normalize(self, wrenches: np.ndarray) -> np.ndarray:
        """Assembly-frame part wrenches (..., n, 3, K) -> normalized stacked (..., 3n, K)."""
        w = np.asarray(wrenches, dtype=float)
        shp = w.shape
        flat = w.reshape(shp[:-3] + (3 * self.n_parts, shp[-1]))
        return np.einsum("ij,...jk->...ik", self.T, flat)


def normalization(assembly: Assembly) -> np.ndarray:
    """Block-diagonal T: per part, moment about the CM, divided by f_max and f_max r."""
    n = assembly.n_parts
    T = np.zeros((3 * n, 3 * n))
    for i, (p, f) in enumerate(zip(assembly.parts, assembly.f_max, strict=True)):
        cx, cy = p.cm
        # tau_cm = tau_0 - c x f = tau_0 - cx fy + cy fx
        block = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [cy, -cx, 1.0]])
        block = np.diag([1.0 / f, 1.0 / f, 1.0 / (f * p.support_radius)]) @ block
        T[3 * i:3 * i + 3, 3 * i:3 * i + 3] = block
    return T


def facet_count_bound(m: int, k: int) -> float:
    """Upper bound theorem: facets of a pointed k-dim cone with m generators (a (k-1)-polytope
    with m vertices) are at most those of the cyclic polytope C(m, k-1)."""
    d = k - 1
    if d <= 0 or m <= d:
        return float(m + 1)
    h = d // 2
    if d % 2 == 0:
        return (m / (m - h)) * math.comb(m - h, h)
    return 2.0 * math.comb(m - h - 1, h)


def _facets(Z: np.ndarray) -> np.ndarray:
    """Unit facet normals A (A z <= 0) of the full-dimensional cone {Z b : b >= 0}."""
    import cdd

    k, m = Z.shape
    if m == 0:
        raise SolverError("no generators", solver="cdd", status="empty")
    rays = np.hstack([np.zeros((m, 1)), Z.T])
    mat = cdd.matrix_from_array(rays.tolist(), rep_type=cdd.RepType.GENERATOR)
    try:
        poly = cdd.polyhedron_from_matrix(mat)
        ineq = cdd.copy_inequalities(poly)
    except Exception as exc:  # cddlib numerical failure
        raise SolverError(str(exc), solver="cdd", status=type(exc).__name__) from exc
    H = np.array(ineq.array, dtype=float).reshape(-1, k + 1)
    rows = [-H[i, 1:] for i in range(len(H))]  # b + A z >= 0 with b = 0  ->  (-A) z <= 0
    for i in ineq.lin_set:  # an equality in a full-dimensional cone only from round-off
        rows.append(H[i, 1:])
    A = np.array([r for r in rows if np.linalg.norm(r) > 1e-12]).reshape(-1, k)
    A = A / np.linalg.norm(A, axis=1, keepdims=True) if len(A) else A
    # Sanity: every generator satisfies every facet.
    if len(A) and np.max(A @ (Z / np.linalg.norm(Z, axis=0))) > 1e-7:
        raise SolverError("facets do not contain the generators", solver="cdd",
                          status="inconsistent")
    return A


def wrench_cone(assembly: Assembly, *, facets: bool = True,
                max_facets: float = 2e6) -> WrenchCone:
    """The assembly's generatable wrench cone, cached on the assembly.

    With ``facets=True`` the facets are computed unless the upper-bound estimate exceeds
    ``max_facets``, in which case ``A`` is None (callers fall back to linear programs).
    """
    key = ("wrench_cone", facets, max_facets)
    return assembly.cached(key, lambda: _build(assembly, facets, max_facets))


def _build(assembly: Assembly, facets: bool, max_facets: float) -> WrenchCone:
    n = assembly.n_parts
    T = normalization(assembly)
    G = T @ pushing_generators(assembly)
    if G.shape[1]:
        G = G / np.linalg.norm(G, axis=0)
        u, s, _ = np.linalg.svd(G, full_matrices=True)
        k = int(np.sum(s > RANK_TOL * s[0])) if len(s) else 0
    else:
        u, k = np.eye(3 * n), 0
    U, N = u[:, :k], u[:, k:]
    A = None
    if facets:
        if k == 0:
            A = np.zeros((0, 0))
        elif facet_count_bound(G.shape[1], k) <= max_facets:
            A = _facets(U.T @ G)
    return WrenchCone(T=T, G=G, U=U, N=N, A=A, n_parts=n)
