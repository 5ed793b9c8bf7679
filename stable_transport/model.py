"""Model objects: parts, pusher, point contacts, assembly (Sections II and III).

All coordinates are in one assembly frame fixed to the pusher. Arrays are made read-only.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from .errors import ModelError

SUPPORT_MODELS = ("paper", "footprint")
"""Support wrench models of a part (stable_transport/support/)."""

PUSHER = -1
"""Index used for ``Contact.other`` when the other body is the pusher."""


def _frozen(a, shape_tail=None, name="array") -> np.ndarray:
    arr = np.array(a, dtype=float)
    if shape_tail is not None and arr.shape[-len(shape_tail):] != shape_tail:
        raise ModelError(f"{name} must have shape (..., {', '.join(map(str, shape_tail))}), "
                         f"got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelError(f"{name} must be finite")
    arr.setflags(write=False)
    return arr


def local_origin(points: np.ndarray) -> np.ndarray:
    """Centre of the bounding box of ``points``: the reference for sums over coordinates, so
    that a shape 1e7 sizes from the frame's origin loses nothing (``p - o`` is exact for
    points within a factor 2 of ``o``, Sterbenz)."""
    p = np.asarray(points, dtype=float)
    return 0.5 * (p.min(axis=0) + p.max(axis=0))


def polygon_area(polygon: np.ndarray) -> float:
    """Signed area (shoelace formula about the local origin); positive for counter-clockwise
    vertices."""
    p = np.asarray(polygon, dtype=float)
    p = p - local_origin(p)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def polygon_centroid(polygon: np.ndarray) -> np.ndarray:
    """Area centroid of a simple polygon (shoelace sums about the local origin)."""
    p = np.asarray(polygon, dtype=float)
    o = local_origin(p)
    x, y = (p - o).T
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2.0
    return o + np.array([((x + xn) * cross).sum() / (6 * a), ((y + yn) * cross).sum() / (6 * a)])


def _ccw(polygon) -> np.ndarray:
    p = np.array(polygon, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise ModelError(f"a polygon needs at least 3 vertices of 2 coordinates, got {p.shape}")
    if polygon_area(p) < 0:
        p = p[::-1].copy()
    return p


@dataclass(frozen=True)
class Part:
    """A rigid planar part sliding on the support plane (Section II).

    ``support_radius`` is r of Section IV: the distance from the CM to the farthest point of
    the support area (default: the farthest vertex of the support area from the CM).

    ``support_model``: ``"paper"`` (Section IV's 8 corners over the disk of radius r) or
    ``"footprint"`` (a proven outer polytope of the exact support wrench set over the
    support area, stable_transport/support/footprint.py). ``support_area``: ``None`` (the
    part's polygon), ``"disk"`` (the disk of radius r about the CM) or a polygon (e.g. the
    feet of a crate); it must lie inside the part and contain the CM (checked by the
    scenario loader).
    """

    name: str
    polygon: np.ndarray
    mass: float
    mu_support: float
    cm: np.ndarray = None  # type: ignore[assignment]
    support_radius: float = None  # type: ignore[assignment]
    support_model: str = "paper"
    support_area: object = None
    mass_range: tuple | None = None
    mu_support_range: tuple | None = None
    """Intervals ``(lo, hi)`` of what is not known exactly (``mass`` and ``mu_support`` are
    then nominal values inside them, the normalization of the wrench coordinates): a label
    holds for every value in the box (labels.py, docs/derivations.md Section 5)."""

    def __post_init__(self):
        poly = _frozen(_ccw(self.polygon), (2,), f"part {self.name!r} polygon")
        object.__setattr__(self, "polygon", poly)
        if self.support_model not in SUPPORT_MODELS:
            raise ModelError(f"part {self.name!r}: support_model must be one of "
                             f"{', '.join(SUPPORT_MODELS)}, got {self.support_model!r}")
        area = self.support_area
        if area is not None and not (isinstance(area, str) and area == "disk"):
            if isinstance(area, str):
                raise ModelError(f"part {self.name!r}: support_area must be 'disk' or a "
                                 f"polygon, got {area!r}")
            area = _frozen(_ccw(area), (2,), f"part {self.name!r} support_area")
            object.__setattr__(self, "support_area", area)
        if not (self.mass > 0):
            raise ModelError(f"part {self.name!r}: mass must be positive, got {self.mass}")
        if not (self.mu_support > 0):
            raise ModelError(f"part {self.name!r}: mu_support must be positive, "
                             f"got {self.mu_support}")
        cm = polygon_centroid(poly) if self.cm is None else self.cm
        object.__setattr__(self, "cm", _frozen(cm, (2,), f"part {self.name!r} cm"))
        if self.support_radius is None:
            ref = area if isinstance(area, np.ndarray) else poly
            r = float(np.max(np.linalg.norm(ref - self.cm, axis=1)))
            object.__setattr__(self, "support_radius", r)
        elif not (self.support_radius > 0):
            raise ModelError(f"part {self.name!r}: support_radius must be positive, "
                             f"got {self.support_radius}")
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "mu_support", float(self.mu_support))
        for key in ("mass_range", "mu_support_range"):
            rng = getattr(self, key)
            if rng is None:
                continue
            lo, hi = (float(x) for x in rng)
            nominal = getattr(self, key[:-6])
            if not (0 < lo <= nominal <= hi):
                raise ModelError(f"part {self.name!r}: {key} must be 0 < lo <= "
                                 f"{key[:-6]} <= hi, got ({lo}, {hi}) and {nominal}")
            object.__setattr__(self, key, (lo, hi))
        object.__setattr__(self, "support_radius", float(self.support_radius))


@dataclass(frozen=True)
class Pusher:
    """The pusher (fixture) polygon, fixed in the assembly frame; may be non-convex."""

    polygon: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "polygon", _frozen(_ccw(self.polygon), (2,), "pusher polygon"))


@dataclass(frozen=True)
class Contact:
    """A point contact (Section III): ``normal`` points into ``part``.

    ``other`` is the index of the other part, or ``PUSHER`` (-1). A non-unit normal is
    normalized; ``mu`` is the Coulomb coefficient of the contact (0: frictionless).
    """

    part: int
    other: int
    point: np.ndarray
    normal: np.ndarray
    mu: float = 0.0
    mu_range: tuple | None = None
    """``(lo, hi)``: the contact's friction is only known to lie in it (``mu`` nominal)."""

    def __post_init__(self):
        object.__setattr__(self, "point", _frozen(self.point, (2,), "contact point"))
        n = np.array(self.normal, dtype=float)
        norm = float(np.linalg.norm(n)) if n.shape == (2,) else 0.0
        if not norm > 1e-12:
            raise ModelError(f"contact normal must be a non-zero 2-vector, got {self.normal}")
        object.__setattr__(self, "normal", _frozen(n / norm, (2,), "contact normal"))
        if not (self.mu >= 0):
            raise ModelError(f"contact mu must be non-negative, got {self.mu}")
        if self.part == self.other:
            raise ModelError(f"a contact joins two different bodies, got part {self.part} twice")
        object.__setattr__(self, "mu", float(self.mu))
        if self.mu_range is not None:
            lo, hi = (float(x) for x in self.mu_range)
            if not (0 <= lo <= self.mu <= hi):
                raise ModelError(f"contact mu_range must be 0 <= lo <= mu <= hi, got "
                                 f"({lo}, {hi}) and {self.mu}")
            object.__setattr__(self, "mu_range", (lo, hi))


@dataclass(frozen=True)
class Assembly:
    """Parts, pusher and the pushing contacts between them (Sections II and III)."""

    parts: tuple[Part, ...]
    pusher: Pusher
    contacts: tuple[Contact, ...]
    gravity: float = 9.81
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False, hash=False)

    def __post_init__(self):
        object.__setattr__(self, "parts", tuple(self.parts))
        object.__setattr__(self, "contacts", tuple(self.contacts))
        n = len(self.parts)
        if n == 0:
            raise ModelError("an assembly needs at least one part")
        if not (self.gravity > 0):
            raise ModelError(f"gravity must be positive, got {self.gravity}")
        for c in self.contacts:
            if not (0 <= c.part < n) or not (c.other == PUSHER or 0 <= c.other < n):
                raise ModelError(f"contact refers to a part index outside 0..{n - 1}: {c}")

    @property
    def n_parts(self) -> int:
        return len(self.parts)

    @property
    def f_max(self) -> np.ndarray:
        """Support friction magnitude in translation, f_max = mu_s m g, per part (n,)."""
        return np.array([p.mu_support * p.mass * self.gravity for p in self.parts])

    @property
    def cms(self) -> np.ndarray:
        """Centres of mass, (n, 2)."""
        return np.array([p.cm for p in self.parts])

    @property
    def support_radii(self) -> np.ndarray:
        """Support radii r, (n,)."""
        return np.array([p.support_radius for p in self.parts])

    @property
    def force_scales(self) -> np.ndarray | None:
        """Per part ``(f_lo, f_hi) / f_max`` (n, 2) when some mass or support friction is an
        interval (``f = mu_s m g`` ranges over the product of the intervals), else None."""
        if all(p.mass_range is None and p.mu_support_range is None for p in self.parts):
            return None
        out = np.ones((self.n_parts, 2))
        for i, p in enumerate(self.parts):
            m = p.mass_range or (p.mass, p.mass)
            u = p.mu_support_range or (p.mu_support, p.mu_support)
            out[i] = (m[0] * u[0] / (p.mass * p.mu_support), m[1] * u[1] / (p.mass * p.mu_support))
        return out

    @property
    def has_contact_ranges(self) -> bool:
        return any(c.mu_range is not None for c in self.contacts)

    def contact_extreme(self, end: int) -> Assembly:
        """This assembly with every contact friction at the low (``end`` 0) or high (1) end
        of its interval (parts unchanged): K grows with friction (Section 5)."""
        import dataclasses

        def at(c: Contact) -> Contact:
            if c.mu_range is None:
                return c
            return dataclasses.replace(c, mu=c.mu_range[end], mu_range=None)

        return self.cached(("contact_extreme", end), lambda: Assembly(
            self.parts, self.pusher, tuple(at(c) for c in self.contacts), self.gravity))

    def part_index(self, name: str) -> int:
        for i, p in enumerate(self.parts):
            if p.name == name:
                return i
        raise KeyError(name)

    def cached(self, key, make):
        """Memoize derived data (e.g. the wrench cone) on this immutable assembly."""
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]


def assembly_key(assembly: Assembly) -> str:
    """sha256 of an assembly's content (parts' polygons, masses, support friction, CMs,
    support radii and, unless ``paper``, support model and area; the pusher; the contacts;
    gravity), memoized on the assembly: the one key of the caches, of
    ``Scenario.content_hash`` and of a trajectory CSV's metadata line."""

    def make() -> str:
        h = hashlib.sha256()

        def put(x):
            h.update(np.ascontiguousarray(np.asarray(x, dtype=float)).tobytes())
            h.update(b"|")

        for p in assembly.parts:
            put(p.polygon)
            put([p.mass, p.mu_support, p.support_radius, *p.cm])
            if p.mass_range is not None or p.mu_support_range is not None:
                h.update(b"ranges")
                put([*(p.mass_range or (0, 0)), *(p.mu_support_range or (0, 0))])
            if p.support_model != "paper":  # paper-model keys stay what they were
                poly = isinstance(p.support_area, np.ndarray)
                h.update(f"{p.support_model}:{'poly' if poly else p.support_area}".encode())
                if poly:
                    put(p.support_area)
        put(assembly.pusher.polygon)
        for c in assembly.contacts:
            put([c.part, c.other, *c.point, *c.normal, c.mu])
            if c.mu_range is not None:
                put([*c.mu_range])
        put([assembly.gravity])
        return h.hexdigest()

    return assembly.cached("assembly_key", make)
