"""Is the stable push the only consistent motion? Contact-mode enumeration (beyond the paper).

A P label says that sticking at every contact (the assembly moving rigidly with the pusher) is
*a* consistent quasi-static solution for every admissible support distribution (Section II).
With contact friction another solution may also be consistent (Section VIII; Fig. 4). This
module asks, for a P twist xi, whether some other contact mode is consistent too.

Formulation (quasi-static, Coulomb friction at the pushing contacts, Section IV's support
bounds). The parts move at twists ``xi + delta_i`` (``delta_pusher = 0``). At a contact c
between part i and body k (normal n into i, tangent t = (-n_y, n_x)) the relative velocity is
``Delta_c = J_c (delta_i - delta_k)`` with ``J_c delta = (dvx - dw y_c, dvy + dw x_c)``; write
``alpha_c = n . Delta_c`` and ``beta_c = t . Delta_c``. A mode is consistent when

* kinematics: alpha_c >= 0 for every contact (no penetration), and delta != 0;
* forces: a contact with alpha_c > 0 (separating) carries nothing; with alpha_c = 0 and
  beta_c > 0 (part i slides along +t) only the friction-cone edge ``cos g n - sin g t``
  (friction opposes the slip), with beta_c < 0 only ``cos g n + sin g t``, with beta_c = 0
  both edges (sticking); a frictionless contact carries its normal force whenever alpha_c = 0;
* equilibrium: these forces generate every part's support wrench s_i, with s_i in part i's
  support polyhedron (Section IV) of its own twist ``xi + delta_i``.

We decide the *infinitesimal* modes: departures with |delta| small compared with the push,
where ``S(xi + delta_i) -> S(xi)`` (continuous for CORs outside the support disks; the box
bound inside them contains every support wrench anyway). A departure from the stable motion
starts this way: relative velocities grow from zero. Then kinematics and forces decouple:

1. The contact velocities are linear functionals of delta in R^(3n): the rows
   ``alpha_c``, ``beta_c`` (frictional contacts only). Each nonzero delta with all alpha >= 0
   gets the set E(delta) of allowed friction-cone edges. E grows when delta moves to the
   boundary of its face of the hyperplane arrangement (a positive alpha or a nonzero beta can
   only become 0 there), and the force condition is monotone in E (more edges, more wrenches).
   So it suffices to test the *extreme rays* of the arrangement inside {alpha >= 0}: 1-D
   intersections of 3n - 1 independent rows (enumerated exhaustively, batched SVDs), and only
   their inclusion-maximal edge sets E_q.
2. For every E_q: does some choice of support wrenches from the 8-corner polyhedra of xi
   (the paper's V-A LP with the generators restricted to E_q) balance? That is
   ``support_gaps(X, G[:, E_q]) <= TOL`` (HiGHS), one batched LP per E_q.

``unique = True`` proves: no contact mode other than sticking everywhere is consistent, to first
order in the relative velocities, for any support distribution within Section IV's bounds (so
no part can *start* to slide, rotate or separate). It says nothing about modes whose relative
velocities are finite from the outset. ``False`` names a consistent alternative mode (the
witness): some contacts sliding or separating, with support wrenches the bounds admit.
``None`` when the twist is not P, or the enumeration would exceed ``MAX_SUBSETS`` row subsets.
Pure numpy/HiGHS; batched over twists.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from .cone import normalization
from .contacts import pushing_generators
from .labels import TOL, analyze
from .lp import support_gaps
from .model import PUSHER, Assembly
from .support import normalized_support_corners
from .twist import as_twists

MAX_SUBSETS = 300_000
"""Largest number of (3n - 1)-row subsets enumerated for the extreme rays (beyond: None)."""
ZERO = 1e-9
"""|alpha|, |beta| at or below this (unit rows, unit ray) count as zero."""
MODE_NAMES = {"S": "sticks", "+": "slides +t", "-": "slides -t", "B": "separates",
              "C": "keeps contact"}


@dataclass(frozen=True)
class ContactModes:
    """The twist-independent part: extreme rays of the contact-velocity arrangement.

    ``rays`` (R, 3n) unit relative twists; ``modes`` (R, m) one code per contact (S stick,
    + / - slide along +t / -t, B separate, C frictionless contact kept); ``edges`` (R, M) the
    allowed generator columns (pushing_generators order); ``maximal`` indices of the rays whose
    edge sets are inclusion-maximal (distinct); ``reason`` is set when not enumerated.
    """

    rays: np.ndarray
    modes: np.ndarray
    edges: np.ndarray
    maximal: np.ndarray
    reason: str | None = None

    @property
    def complete(self) -> bool:
        return self.reason is None


@dataclass(frozen=True)
class Uniqueness:
    """Per twist: ``unique`` True/False/None, ``reason`` (None when decided), ``witness`` the
    index of a consistent alternative ray in ``modes.rays`` (-1 if none), and its ``gap``."""

    unique: np.ndarray
    reason: tuple
    witness: np.ndarray
    modes: ContactModes

    def describe(self, j: int, assembly: Assembly) -> str:
        """A sentence for twist j's witness mode (empty when there is none)."""
        k = int(self.witness[j])
        if k < 0:
            return ""
        return describe_mode(assembly, self.modes.modes[k])


def describe_mode(assembly: Assembly, codes) -> str:
    """'contact 3 (long-vertical) slides +t; ...' for the non-sticking contacts of a mode."""
    names = [p.name for p in assembly.parts]
    out = []
    for j, (c, code) in enumerate(zip(assembly.contacts, codes, strict=True)):
        if code in ("S", "C"):
            continue
        other = "pusher" if c.other == PUSHER else names[c.other]
        out.append(f"contact {j} ({names[c.part]}-{other}) {MODE_NAMES[code]}")
    return "; ".join(out)


def velocity_rows(assembly: Assembly) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows ``alpha`` (m, 3n) and ``beta`` (m, 3n) of the contact velocities (module
    docstring), and a (m,) mask of frictional contacts."""
    n, m = assembly.n_parts, len(assembly.contacts)
    alpha = np.zeros((m, 3 * n))
    beta = np.zeros((m, 3 * n))
    fric = np.array([c.mu > 0 for c in assembly.contacts], dtype=bool)
    for j, c in enumerate(assembly.contacts):
        nrm = np.asarray(c.normal)
        t = np.array([-nrm[1], nrm[0]])
        x, y = c.point
        # point velocity of a twist (vx, vy, w) at (x, y): (vx - w y, vy + w x)
        Jn = np.array([nrm[0], nrm[1], -nrm[0] * y + nrm[1] * x])
        Jt = np.array([t[0], t[1], -t[0] * y + t[1] * x])
        for body, sign in ((c.part, 1.0), (c.other, -1.0)):
            if body == PUSHER:
                continue
            alpha[j, 3 * body:3 * body + 3] += sign * Jn
            beta[j, 3 * body:3 * body + 3] += sign * Jt
    return alpha, beta, fric


def _unique_rows(R: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length, duplicates up to sign removed, zero rows dropped."""
    norms = np.linalg.norm(R, axis=1)
    R = R[norms > 1e-12] / norms[norms > 1e-12, None]
    keep: list[np.ndarray] = []
    for r in R:
        if not any(min(np.abs(r - k).max(), np.abs(r + k).max()) <= 1e-9 for k in keep):
            keep.append(r)
    return np.array(keep).reshape(-1, R.shape[1] if R.ndim == 2 else 0)


def _codes(alpha_v: np.ndarray, beta_v: np.ndarray, fric: np.ndarray) -> np.ndarray:
    """Mode codes (R, m) from contact velocities of rays."""
    codes = np.full(alpha_v.shape, "S", dtype="<U1")
    sep = alpha_v > ZERO
    codes[fric & (beta_v > ZERO)] = "+"
    codes[fric & (beta_v < -ZERO)] = "-"
    codes[:, ~fric] = "C"
    codes[sep] = "B"
    return codes


def _edges(codes: np.ndarray, assembly: Assembly) -> np.ndarray:
    """Allowed generator columns (R, M) of mode codes, in pushing_generators order (per
    contact: [cos g n + sin g t, cos g n - sin g t], or [n] when frictionless)."""
    cols = []
    for j, c in enumerate(assembly.contacts):
        code = codes[:, j]
        if c.mu > 0:
            cols.append((code == "S") | (code == "-"))  # e1 = n + t: opposes slip along -t
            cols.append((code == "S") | (code == "+"))  # e2 = n - t: opposes slip along +t
        else:
            cols.append(code == "C")
    return np.column_stack(cols) if cols else np.zeros((len(codes), 0), dtype=bool)


def contact_modes(assembly: Assembly, *, max_subsets: int = MAX_SUBSETS) -> ContactModes:
    """Extreme rays of the contact-velocity arrangement in {alpha >= 0} and their modes
    (module docstring, step 1); cached on the assembly."""
    return assembly.cached(("contact_modes", max_subsets),
                           lambda: _contact_modes(assembly, max_subsets))


def _contact_modes(assembly: Assembly, max_subsets: int) -> ContactModes:
    n, m = assembly.n_parts, len(assembly.contacts)
    D = 3 * n
    alpha, beta, fric = velocity_rows(assembly)
    # rotation columns in units of the assembly size, rows of unit length: sign tests at ZERO
    pts = np.vstack([p.polygon for p in assembly.parts])
    L = float(np.ptp(pts, axis=0).max()) or 1.0
    col = np.tile([1.0, 1.0, 1.0 / L], n)
    alpha, beta = alpha * col, beta * col
    alpha = alpha / np.linalg.norm(alpha, axis=1, keepdims=True)
    bn = np.linalg.norm(beta, axis=1, keepdims=True)
    beta = beta / np.where(bn > 0, bn, 1.0)
    M = int(sum(2 if c.mu > 0 else 1 for c in assembly.contacts))
    empty = ContactModes(rays=np.zeros((0, D)), modes=np.zeros((0, m), dtype="<U1"),
                         edges=np.zeros((0, M), dtype=bool), maximal=np.zeros(0, dtype=int))
    H = _unique_rows(np.vstack([alpha, beta[fric]]))
    if np.linalg.matrix_rank(H) < D:
        return ContactModes(**{**empty.__dict__,
                               "reason": "a part can move without changing any contact"})
    count = math.comb(len(H), D - 1)
    if count > max_subsets:
        return ContactModes(**{**empty.__dict__,
                               "reason": f"too many contact modes to enumerate: C({len(H)}, "
                                         f"{D - 1}) = {count} row subsets > {max_subsets}"})
    rays = []
    batch = 20_000
    it = combinations(range(len(H)), D - 1)
    while True:
        idx = np.array([c for _, c in zip(range(batch), it, strict=False)], dtype=int)
        if not len(idx):
            break
        sub = H[idx]  # (B, D-1, D)
        _, s, vt = np.linalg.svd(sub)
        ok = s[:, -1] > 1e-9 * s[:, 0]  # rank D - 1: a 1-D null space
        r = vt[ok, -1, :]
        rays.append(r)
        rays.append(-r)
    R = np.vstack(rays) if rays else np.zeros((0, D))
    if len(R):
        av = R @ alpha.T
        R = R[np.all(av >= -ZERO, axis=1)]
    if not len(R):
        return empty
    av, bv = R @ alpha.T, R @ beta.T
    codes = _codes(av, bv, fric)
    # distinct modes (a ray is determined by its zero pattern, so modes dedupe rays)
    _, first = np.unique(codes.view(np.dtype((np.void, codes.dtype.itemsize * m))),
                         return_index=True)
    first = np.sort(first)
    R, codes = R[first], codes[first]
    edges = _edges(codes, assembly)
    # inclusion-maximal distinct edge sets
    _, uniq = np.unique(np.packbits(edges, axis=1), axis=0, return_index=True)
    uniq = np.sort(uniq)
    E = edges[uniq]
    sub = (E[:, None, :] <= E[None, :, :]).all(axis=2)  # sub[a, b]: E_a subset of E_b
    proper = sub & ~np.eye(len(E), dtype=bool)
    maximal = uniq[~proper.any(axis=1)]
    return ContactModes(rays=R, modes=codes, edges=edges, maximal=maximal)


def uniqueness(assembly: Assembly, twists, *, labels=None,
               max_subsets: int = MAX_SUBSETS) -> Uniqueness:
    """Is sticking everywhere the only consistent (infinitesimal) contact mode of each P twist?

    ``labels``: the twists' P/I/U labels when the caller has them (else computed). Non-P twists
    get ``None`` ("not P"). See the module docstring for what True proves.
    """
    t = as_twists(twists)
    N = len(t)
    if labels is None:
        labels = analyze(assembly, t).labels
    labels = np.asarray(labels).astype(str)
    modes = contact_modes(assembly, max_subsets=max_subsets)
    unique = np.full(N, None, dtype=object)
    reason = ["not P: uniqueness is asked of stable pushes only"] * N
    witness = np.full(N, -1, dtype=int)
    p = np.flatnonzero(labels == "P")
    if not len(p):
        return Uniqueness(unique=unique, reason=tuple(reason), witness=witness, modes=modes)
    if assembly.has_contact_ranges:
        # the modes' cones move with friction in no monotone way: not decided over a box
        for j in p:
            reason[j] = ("contact friction is an interval: uniqueness over the box is not "
                         "checked (it is not monotone in friction)")
        return Uniqueness(unique=unique, reason=tuple(reason), witness=witness, modes=modes)
    if not modes.complete:
        for j in p:
            reason[j] = modes.reason
        return Uniqueness(unique=unique, reason=tuple(reason), witness=witness, modes=modes)
    T = normalization(assembly)
    G = T @ pushing_generators(assembly)
    Xn = normalized_support_corners(assembly, t[p])  # (P, n, 3, 8), the cone's coordinates
    undecided = np.ones(len(p), dtype=bool)
    found = np.full(len(p), -1, dtype=int)
    for k in modes.maximal:
        todo = np.flatnonzero(undecided)
        if not len(todo):
            break
        gaps = support_gaps(Xn[todo], G[:, modes.edges[k]])
        hit = gaps <= TOL
        found[todo[hit]] = k
        undecided[todo[hit]] = False
    for a, j in enumerate(p):
        unique[j] = bool(found[a] < 0)
        reason[j] = None
        witness[j] = found[a]
    return Uniqueness(unique=unique, reason=tuple(reason), witness=witness, modes=modes)


def unique_predicate(assembly: Assembly, *, max_subsets: int = MAX_SUBSETS):
    """A control-set filter: twists (N, 3) -> bool mask, True where the push is P and unique
    (``build_control_set(..., admissible=unique_predicate(assembly))``). Undecidable
    (``None``) counts as not admissible."""

    def admissible(twists) -> np.ndarray:
        u = uniqueness(assembly, twists, max_subsets=max_subsets)
        return np.array([x is True for x in u.unique], dtype=bool)

    return admissible
