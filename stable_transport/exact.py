"""Exact rational data of the wrench cone K: contacts read exactly, integer generators.

The facets of K are computed on exact integers (``facets.py``), so the face structure is that
of one well-defined *exact geometry* (docs/exactness.md):

1. Nothing is merged (issue 21: merging near-equal normals, points or friction could
   enlarge K). Fragile geometry, friction edges of two contacts opposite up to round-off,
   is found by :func:`fragility` and narrowed by :func:`narrowed` (a sub-cone for P).
2. Every float is read as a rational (:func:`rational`): its shortest decimal repr when that
   is short (``0.45 -> 9/20``), else the float itself, exactly. The same float always gives
   the same rational, so exact coincidences of the input survive.
3. :func:`exact_generators` builds the generators of Section V in those rationals, with the
   edge forces ``n +- mu t`` (positive multiples of the unit edges ``cos(g) n +- sin(g) t``,
   ``g = atan mu``) and, per part, the moment about ``ref_i`` (the CM read as rationals),
   each column scaled to coprime integers. Column j is column j of
   :func:`stable_transport.contacts.pushing_generators`.

The normalized coordinates of cone.py are a per-part linear image of these raw coordinates:
``x_n = (f_x / F, f_y / F, (tau_ref - d x f) / (F r))`` with ``d = cm - ref`` (below one ulp),
so a facet ``h . x_raw >= 0`` is ``(L^-T h) . x_n >= 0`` (:func:`to_normalized`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from math import gcd, lcm

import numpy as np

from .model import PUSHER, Assembly, Contact

NICE_DENOMINATOR = 1 << 20
"""Floats whose shortest decimal has at most this denominator are read as that decimal."""


def rational(x: float, scale: float = 1.0) -> Fraction:
    """The exact value this module reads for the float ``x``: the shortest decimal repr when
    it has a small denominator (``rational(0.45) == 9/20``: what a person typed), else the
    float itself, exactly (``Fraction(x)``: a dyadic rational). Nothing is rounded, so the
    cone is that of the input as given (issue 21; until then CAD floats were rounded to a
    2^-40 grid, which decided near-opposite friction edges by the grid). ``scale`` is kept
    for callers and ignored. A function of the float: equal floats give equal rationals."""
    del scale
    r = Fraction(repr(float(x)))
    if r.denominator <= NICE_DENOMINATOR:
        return r
    return Fraction(float(x))


def assembly_size(assembly: Assembly) -> float:
    """The largest extent of the parts (the length scale of :func:`fragility_tolerance`)."""
    pts = np.vstack([p.polygon for p in assembly.parts])
    return float(np.ptp(pts, axis=0).max()) or 1.0


@dataclass(frozen=True)
class ExactGenerators:
    """Integer generators (M columns of 3n Python ints, moment about ``ref`` per part) and
    the data of the map to normalized coordinates (module docstring)."""

    columns: tuple[tuple[int, ...], ...]
    ref: tuple[tuple[Fraction, Fraction], ...]
    n_parts: int

    @property
    def n(self) -> int:
        return len(self.columns)

    def matrix(self) -> list[list[int]]:
        """Rows (3n lists of M ints)."""
        D = 3 * self.n_parts
        return [[c[r] for c in self.columns] for r in range(D)]


def _primitive(col: list[Fraction]) -> tuple[int, ...]:
    den = lcm(*(v.denominator for v in col))
    ints = [int(v * den) for v in col]
    g = 0
    for v in ints:
        g = gcd(g, v)
    return tuple(v // g for v in ints) if g else tuple(ints)


def exact_generators(assembly: Assembly) -> ExactGenerators:
    """The generators of K in exact integers (module docstring, items 2 and 3)."""
    n = assembly.n_parts
    L = assembly_size(assembly)
    ref = tuple((rational(p.cm[0], L), rational(p.cm[1], L)) for p in assembly.parts)
    cols = []
    zero = Fraction(0)
    for c in assembly.contacts:
        nx, ny = rational(c.normal[0]), rational(c.normal[1])
        px, py = rational(c.point[0], L), rational(c.point[1], L)
        mu = rational(c.mu)
        tx, ty = -ny, nx
        edges = ([(nx, ny)] if c.mu == 0 else
                 [(nx + mu * tx, ny + mu * ty), (nx - mu * tx, ny - mu * ty)])
        for fx, fy in edges:
            col = [zero] * (3 * n)
            for part, sign in ((c.part, 1), (c.other, -1)):
                if part == PUSHER:
                    continue
                rx, ry = px - ref[part][0], py - ref[part][1]
                col[3 * part:3 * part + 3] = [sign * fx, sign * fy, sign * (rx * fy - ry * fx)]
            cols.append(_primitive(col))
    return ExactGenerators(columns=tuple(cols), ref=ref, n_parts=n)


def to_float_rows(rows) -> np.ndarray:
    """Integer rows (Python ints of any size) as float rows, each scaled by a power of two
    so that its largest entry is about 1 (every entry correctly rounded)."""
    try:
        out = np.asarray(rows, dtype=np.int64)
    except OverflowError:
        out = None
    if out is not None and (out.size == 0 or np.abs(out).max() < (1 << 53)):
        out = out.astype(float).reshape(len(rows), -1)
        big = np.abs(out).max(axis=1, keepdims=True) if out.size else out[:, :0]
        return out / np.where(big > 0, 2.0 ** np.floor(np.log2(np.where(big > 0, big, 1))), 1)
    rows = [list(r) for r in rows]
    if not rows:
        return np.zeros((0, 0))
    out = np.empty((len(rows), len(rows[0])))
    for i, r in enumerate(rows):
        big = max((abs(v) for v in r), default=0)
        shift = max(big.bit_length() - 1, 0)
        if big < (1 << 53):
            out[i] = np.asarray(r, dtype=float) / float(1 << shift)
        else:
            d = 1 << shift
            out[i] = [v / d for v in r]
    return out


def to_normalized(rows: np.ndarray, assembly: Assembly, ref) -> np.ndarray:
    """Linear forms h on raw coordinates (R, 3n floats) as forms on normalized coordinates:
    per part ``(F (h0 - d_y h2), F (h1 + d_x h2), F r h2)``, ``d = cm - ref`` (module
    docstring)."""
    out = np.array(rows, dtype=float, copy=True)
    for i, (p, f) in enumerate(zip(assembly.parts, assembly.f_max, strict=True)):
        dx = float(Fraction(float(p.cm[0])) - ref[i][0])
        dy = float(Fraction(float(p.cm[1])) - ref[i][1])
        h0, h1, h2 = (rows[:, 3 * i + j] for j in range(3))
        out[:, 3 * i] = f * (h0 - dy * h2)
        out[:, 3 * i + 1] = f * (h1 + dx * h2)
        out[:, 3 * i + 2] = f * p.support_radius * h2
    return out


def normalized_columns(ex: ExactGenerators, assembly: Assembly) -> np.ndarray:
    """The exact generators as float vectors in normalized coordinates (3n, M): per part
    ``(f_x / F, f_y / F, tau_cm / (F r))`` with ``tau_cm = tau_ref - (cm - ref) x f``
    computed exactly and rounded once, so an assembly far from its frame's origin loses
    nothing to cancellation (columns are scaled to unit length by the caller)."""
    n = ex.n_parts
    out = np.zeros((3 * n, ex.n))
    d = [(Fraction(float(p.cm[0])) - ex.ref[i][0], Fraction(float(p.cm[1])) - ex.ref[i][1])
         for i, p in enumerate(assembly.parts)]
    F = [float(f) for f in assembly.f_max]
    R = [float(p.support_radius) for p in assembly.parts]
    for j, col in enumerate(ex.columns):
        big = max((abs(v) for v in col), default=0)
        if not big:
            continue
        for i in range(n):
            fx, fy, tz = col[3 * i:3 * i + 3]
            if not (fx or fy or tz):
                continue
            tcm = Fraction(tz) - (d[i][0] * fy - d[i][1] * fx)
            out[3 * i, j] = float(Fraction(fx, big)) / F[i]
            out[3 * i + 1, j] = float(Fraction(fy, big)) / F[i]
            out[3 * i + 2, j] = float(tcm / big) / (F[i] * R[i])
    return out


def reduce_modulo(rows: list, equations: list) -> list:
    """Integer forms h (on raw coordinates) with their component along the equations E
    removed: ``h d (I - E^T (E E^T)^-1 E)``, d > 0 the common denominator (python-flint).
    On lin(K) (E x = 0) the result is d h, so it is the same facet; but its float rounding
    keeps the digits that matter (Normaliz's forms carry large multiples of the equations)."""
    if not equations or not rows:
        return rows
    import flint

    E = flint.fmpz_mat(equations)
    Et = E.transpose()
    P = flint.fmpq_mat(Et) * (E * Et).inv() * flint.fmpq_mat(E)
    D = len(equations[0])
    eye = flint.fmpq_mat(D, D)
    for i in range(D):
        eye[i, i] = 1
    num, _ = (eye - P).numer_denom()
    out = (flint.fmpz_mat(rows) * num).tolist()
    return [[int(v) for v in r] for r in out]


# --------------------------------------------------------------------------- fragile geometry

FRAGILE_TOL = 1e-9
"""Friction edges (or frictionless normals) of two contacts that act on the same parts and
are opposite up to this much, measured in normalized wrench units (the angle times
``1 + |p - c| / r``), but not exactly, make the cone *fragile*: whether K contains the line
they nearly span (often: force closure) is decided by the last bits of the input. Raised to
``FRAGILE_ULPS`` ulps of the frame's largest coordinate over the assembly size when the
assembly lies far from its origin (the float noise of normals computed there)."""
FRAGILE_ULPS = 1024.0


@dataclass(frozen=True)
class FragilePair:
    """Two contacts (indices into ``assembly.contacts``) with nearly opposite edges."""

    a: int
    b: int
    deviation: float
    """Angle from exact opposition times ``1 + |p - c| / r`` (normalized wrench units)."""


@dataclass(frozen=True)
class Fragility:
    """What :func:`fragility` found: the pairs and the tolerance they were held to."""

    pairs: tuple[FragilePair, ...]
    tolerance: float

    @property
    def any(self) -> bool:
        return bool(self.pairs)

    def contacts(self) -> list[int]:
        return sorted({i for p in self.pairs for i in (p.a, p.b)})

    def note(self, assembly: Assembly) -> str:
        """One line naming the contacts (empty when not fragile)."""
        if not self.pairs:
            return ""
        names = [p.name for p in assembly.parts]

        def who(i):
            c = assembly.contacts[i]
            other = "pusher" if c.other == PUSHER else names[c.other]
            return f"#{i} ({names[c.part]}-{other})"

        worst = max(p.deviation for p in self.pairs)
        pairs = ", ".join(f"{who(p.a)} and {who(p.b)}" for p in self.pairs[:4])
        more = f" and {len(self.pairs) - 4} more pair(s)" if len(self.pairs) > 4 else ""
        return (f"fragile geometry: contacts {pairs}{more} have friction edges within "
                f"{worst:.2g} (tolerance {self.tolerance:.2g}) of opposite, so round-off "
                "decides whether the cone contains their line; P only where the cone with "
                "those contacts narrowed proves it")


def fragility_tolerance(assembly: Assembly) -> float:
    """``max(FRAGILE_TOL, FRAGILE_ULPS eps R / L)``: R the largest coordinate (distance of the
    assembly from its frame's origin), L the assembly size."""
    pts = [p.polygon for p in assembly.parts] + [c.point[None] for c in assembly.contacts]
    R = float(np.abs(np.vstack(pts)).max())
    return max(FRAGILE_TOL, FRAGILE_ULPS * float(np.finfo(float).eps) * R / assembly_size(assembly))


def _edges(c: Contact) -> list[tuple[Fraction, Fraction]]:
    nx, ny = rational(c.normal[0]), rational(c.normal[1])
    if c.mu == 0:
        return [(nx, ny)]
    mu = rational(c.mu)
    return [(nx - mu * ny, ny + mu * nx), (nx + mu * ny, ny - mu * nx)]


def fragility(assembly: Assembly) -> Fragility:
    """Pairs of contacts on the same parts (both on the pusher and part i, or both between
    parts i and j) with an edge of one within the tolerance of opposite to an edge of the
    other. Exactly opposite (in the exact reading, :func:`rational`) counts too when a friction
    edge is involved: a rounding of the same drawing in another frame (the unit edges
    ``cos(g) n +- sin(g) t`` as floats, a rotation) makes them not quite opposite, and the
    cone jumps (an axis-aligned L corner with mu = 1 is force closure exactly, not after a
    rotation). Two frictionless normals exactly opposite are the input's own coincidence."""
    tol = fragility_tolerance(assembly)
    groups: dict[tuple, list] = {}
    frictional = [c.mu > 0 for c in assembly.contacts]
    for ci, c in enumerate(assembly.contacts):
        if c.other == PUSHER:
            key, sign, on = (c.part,), 1, (c.part,)
        else:
            key = (min(c.part, c.other), max(c.part, c.other))
            sign, on = (1 if c.part == key[0] else -1), key
        lever = max(float(np.hypot(*(c.point - assembly.parts[i].cm)))
                    / assembly.parts[i].support_radius for i in on)
        edges = [(sign * ex, sign * ey) for ex, ey in _edges(c)]
        groups.setdefault(key, []).append((ci, edges, lever))
    pairs = []
    for members in groups.values():
        for x in range(len(members)):
            for y in range(x + 1, len(members)):
                (ia, ea, la), (ib, eb, lb) = members[x], members[y]
                worst = None
                for ax, ay in ea:
                    for bx, by in eb:
                        cross = ax * by - ay * bx
                        dot = ax * bx + ay * by
                        if dot >= 0 or (cross == 0 and not (frictional[ia] or frictional[ib])):
                            continue  # exactly opposite normals alone: not decided by round-off
                        angle = abs(math.atan2(float(cross), float(-dot)))
                        dev = angle * (1.0 + max(la, lb))
                        if dev <= tol and (worst is None or dev > worst):
                            worst = dev
                if worst is not None:
                    pairs.append(FragilePair(ia, ib, worst))
    return Fragility(tuple(pairs), tol)


def narrowed(assembly: Assembly, frag: Fragility) -> Assembly | None:
    """A sub-cone assembly for fragile geometry: each contact of a fragile pair with friction
    gets its friction angle narrowed by ``2 (1 + j) tol / (1 + |p - c| / r)`` (j: its place
    among those contacts, so that two edges that were exactly opposite do not stay so; its
    edges turn towards its normal: their cone is a subset of the old one); a pair of
    frictionless normals is dropped (their generators removed: a subset too). So its wrench
    cone lies inside the given one, and a P there is a P of the given contacts. Tried with
    the steps doubled up to 3 times; None when the result stays fragile."""
    if not frag.any:
        return assembly
    flagged: list[int] = []
    for p in frag.pairs:  # narrow the frictional ones; drop a pair of frictionless normals
        fr = [i for i in (p.a, p.b) if assembly.contacts[i].mu > 0]
        flagged += [i for i in (fr or (p.a, p.b)) if i not in flagged]
    place = {ci: j for j, ci in enumerate(sorted(flagged))}
    for attempt in range(4):
        out = []
        for ci, c in enumerate(assembly.contacts):
            if ci not in place:
                out.append(c)
                continue
            if c.mu == 0:
                continue
            on = (c.part,) if c.other == PUSHER else (c.part, c.other)
            lever = max(float(np.hypot(*(c.point - assembly.parts[i].cm)))
                        / assembly.parts[i].support_radius for i in on)
            step = 2.0 * (1 + place[ci]) * (2 ** attempt) * frag.tolerance / (1.0 + lever)
            g = math.atan(c.mu) - step
            mu = math.tan(g) * (1 - 1e-12) if g > 0 else 0.0
            if mu > 0:
                out.append(Contact(c.part, c.other, c.point, c.normal, mu))
        inner = Assembly(assembly.parts, assembly.pusher, out, assembly.gravity)
        if not fragility(inner).any:
            return inner
    return None
