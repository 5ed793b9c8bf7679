"""Twist-space maps (Section VI): P/I/U labels of CORs on an adaptive grid, and the sphere.

For each rotation sense, a coarse grid of CORs is labelled first; cells whose label differs
from a neighbouring cell's are then split in four, level by level, until the cells are no
bigger than the requested resolution (the paper's "progressively finer grids ... home in on the
boundary"). Every level is one batched call of :func:`stable_transport.labels.analyze` with
all new CORs of both senses stacked. Unlike the paper, CORs inside the parts' support disks are
classified too (the classifier's bound there is conservative), not skipped.

:func:`sphere_points` puts the P twists on the unit velocity sphere
``vx^2 + vy^2 + (l w)^2 = 1`` (Section V-C, Fig. 10), the P translations on its equator.

Pure numpy: no files, no printing; progress goes through a callback.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .labels import analyze, stable_translations
from .model import Assembly
from .twist import cor_twist, sphere_twist

LABELS = ("I", "U", "P")
"""Label letters in code order (0, 1, 2), used for the integer label rasters."""

DEFAULT_GROWTH = 1.5
"""The default region is the assembly's bounding box grown by this times its size, each side."""

DEFAULT_CELLS_PER_SIZE = 20
"""Default resolution = assembly size / this (the paper's 25 units for its ~500-unit parts)."""

MIN_COARSE_CELLS = 8
"""The coarse grid has at least this many cells along the region's shorter side."""

DEFAULT_LATITUDE_DEG = 40.0
"""Latitude at which :func:`sphere_points` puts the P COR closest to the origin (Section VI)."""

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class MapSettings:
    """How a :class:`CorMap` was sampled.

    ``region`` is ``[[xmin, ymin], [xmax, ymax]]``; ``cell`` the finest cell's ``(dx, dy)``
    (each at most ``resolution``); the coarse cells are ``2**levels`` finest cells a side;
    ``size`` is the assembly's characteristic length (larger side of its bounding box).
    """

    region: np.ndarray
    resolution: float
    cell: np.ndarray
    levels: int
    method: str
    size: float


@dataclass(frozen=True)
class CorMap:
    """Labelled CORs of both rotation senses (Section VI, Figs. 9 and 11).

    Samples (every COR tested, one entry each): ``cor_x``, ``cor_y``, ``sense`` (+1 ccw,
    -1 cw), ``label`` (one-letter strings 'P', 'I', 'U') and ``margin`` (the classifier's
    signed margin). Leaf cells, which tile ``settings.region`` once per sense: ``cells`` (K, 4)
    rows ``x0, y0, x1, y1`` and ``cell_sample`` (K,) the index of the sample at each cell's
    centre. ``translations`` is the classifier's set of P translation directions (Sec. V-C).
    """

    cor_x: np.ndarray
    cor_y: np.ndarray
    sense: np.ndarray
    label: np.ndarray
    margin: np.ndarray
    cells: np.ndarray
    cell_sample: np.ndarray
    translations: object
    settings: MapSettings

    @property
    def cor(self) -> np.ndarray:
        """Sample CORs, (M, 2)."""
        return np.column_stack([self.cor_x, self.cor_y])

    @property
    def cell_label(self) -> np.ndarray:
        return self.label[self.cell_sample]

    @property
    def cell_sense(self) -> np.ndarray:
        return self.sense[self.cell_sample]

    @property
    def cell_margin(self) -> np.ndarray:
        return self.margin[self.cell_sample]

    def counts(self, *, cells: bool = False) -> dict[int, dict[str, int]]:
        """Number of samples (or leaf cells) per sense (-1, +1) and label."""
        sense = self.cell_sense if cells else self.sense
        label = self.cell_label if cells else self.label
        return {s: {lab: int(np.count_nonzero((sense == s) & (label == lab)))
                    for lab in ("P", "U", "I")} for s in (-1, 1)}

    def area(self) -> dict[int, dict[str, float]]:
        """Area of the leaf cells per sense and label (in squared length units)."""
        w = (self.cells[:, 2] - self.cells[:, 0]) * (self.cells[:, 3] - self.cells[:, 1])
        sense, label = self.cell_sense, self.cell_label
        return {s: {lab: float(w[(sense == s) & (label == lab)].sum())
                    for lab in ("P", "U", "I")} for s in (-1, 1)}


@dataclass(frozen=True)
class SpherePoints:
    """P twists on the unit velocity sphere ``vx^2 + vy^2 + (l w)^2 = 1`` (Fig. 10).

    ``points`` (N, 3) are ``(vx, vy, l w)`` of the P CORs (unit length), ``sense`` their
    rotation senses; ``equator`` (M, 3) samples the P translation directions (third
    coordinate 0); ``length_scale`` is l.
    """

    points: np.ndarray
    sense: np.ndarray
    equator: np.ndarray
    length_scale: float


def _frozen(a, dtype=None) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


def assembly_bounds(assembly: Assembly) -> np.ndarray:
    """Bounding box ``[[xmin, ymin], [xmax, ymax]]`` of the parts and the pusher."""
    pts = np.vstack([p.polygon for p in assembly.parts] + [assembly.pusher.polygon])
    return np.array([pts.min(axis=0), pts.max(axis=0)])


def assembly_size(assembly: Assembly) -> float:
    """Characteristic length: the larger side of the bounding box of parts and pusher."""
    lo, hi = assembly_bounds(assembly)
    return float(max(hi - lo))


def default_region(assembly: Assembly, growth: float = DEFAULT_GROWTH) -> np.ndarray:
    """Bounding box of parts and pusher grown by ``growth`` times its size on each side."""
    lo, hi = assembly_bounds(assembly)
    pad = growth * assembly_size(assembly)
    return np.array([lo - pad, hi + pad])


def default_resolution(assembly: Assembly) -> float:
    """Assembly size / 20: 25 units for the paper's examples (Section VI)."""
    return assembly_size(assembly) / DEFAULT_CELLS_PER_SIZE


def _region(region) -> np.ndarray:
    r = np.asarray(region, dtype=float)
    if r.shape == (4,):
        r = r.reshape(2, 2)
    if r.shape != (2, 2) or not np.all(np.isfinite(r)) or not np.all(r[1] > r[0]):
        raise ValueError("region must be [[xmin, ymin], [xmax, ymax]] (or xmin, ymin, xmax, "
                         f"ymax) with xmax > xmin and ymax > ymin, got {region!r}")
    return r


MAX_FINE_CELLS = 4_000_000
"""Largest finest-level grid (cells per sense) a map may ask for."""


def _grid(region: np.ndarray, resolution: float) -> tuple[int, np.ndarray, np.ndarray]:
    """Levels and coarse cell counts (nx0, ny0) so that the finest cells are <= resolution."""
    extent = region[1] - region[0]
    if not resolution > 0:
        raise ValueError(f"the resolution must be positive, got {resolution:g}")
    fine = float(np.prod(np.ceil(extent / resolution)))
    if fine > MAX_FINE_CELLS:
        raise ValueError(f"a {extent[0]:g} x {extent[1]:g} region at resolution {resolution:g} "
                         f"needs {fine:.3g} finest cells (at most {MAX_FINE_CELLS:.0e}); "
                         "use a coarser resolution or a smaller region")
    levels = max(0, math.floor(math.log2(extent.min() / (MIN_COARSE_CELLS * resolution))))
    coarse = resolution * 2**levels
    n0 = np.maximum(1, np.ceil(extent / coarse - 1e-9)).astype(int)
    cell = extent / (n0 * 2**levels)
    return levels, n0, cell


def _paint(raster: np.ndarray, k, i, j, s, code) -> None:
    """raster[k, i:i+s, j:j+s] = code for aligned square leaves, one size at a time."""
    nx, ny = raster.shape[1:]
    for size in np.unique(s):
        m = s == size
        view = raster.reshape(2, nx // size, size, ny // size, size)
        view[k[m], i[m] // size, :, j[m] // size, :] = code[m][:, None, None]


def _disagree(raster: np.ndarray) -> np.ndarray:
    """Finest cells whose label differs from an edge neighbour's (both sides marked)."""
    d = np.zeros(raster.shape, dtype=bool)
    dx = raster[:, 1:, :] != raster[:, :-1, :]
    dy = raster[:, :, 1:] != raster[:, :, :-1]
    d[:, 1:, :] |= dx
    d[:, :-1, :] |= dx
    d[:, :, 1:] |= dy
    d[:, :, :-1] |= dy
    return d


def _to_refine(d: np.ndarray, k, i, j, s) -> np.ndarray:
    """Leaves larger than one finest cell with a disagreeing finest cell in their footprint."""
    nx, ny = d.shape[1:]
    out = np.zeros(len(s), dtype=bool)
    for size in np.unique(s):
        if size == 1:
            continue
        m = np.flatnonzero(s == size)
        block = d.reshape(2, nx // size, size, ny // size, size).any(axis=(2, 4))
        out[m] = block[k[m], i[m] // size, j[m] // size]
    return out


def cor_map(assembly: Assembly, *, region=None, resolution: float | None = None,
            method: str = "facets", progress: Progress | None = None) -> CorMap:
    """Label both rotation senses over a box of CORs with an adaptive grid (Section VI).

    ``region``: ``[[xmin, ymin], [xmax, ymax]]`` (default :func:`default_region`);
    ``resolution``: largest side of the finest cells (default :func:`default_resolution`);
    ``method`` is passed to :func:`~stable_transport.labels.analyze`; ``progress(done, total)``
    is called after each refinement level (``total`` grows as cells are split).
    """
    reg = default_region(assembly) if region is None else _region(region)
    res = default_resolution(assembly) if resolution is None else float(resolution)
    if not (res > 0 and math.isfinite(res)):
        raise ValueError(f"resolution must be a positive number, got {resolution!r}")
    levels, n0, cell = _grid(reg, res)
    s0 = 2**levels
    nx, ny = n0 * s0
    senses = np.array([-1, 1])  # raster index k: 0 cw, 1 ccw

    # Leaves: raster index k, lower-left finest cell (i, j), side s (finest cells).
    gi, gj = np.meshgrid(np.arange(n0[0]) * s0, np.arange(n0[1]) * s0, indexing="ij")
    k = np.repeat([0, 1], gi.size)
    i = np.tile(gi.ravel(), 2)
    j = np.tile(gj.ravel(), 2)
    s = np.full(k.size, s0)

    xs, ys, ss, labs, margins = [], [], [], [], []
    raster = np.zeros((2, nx, ny), dtype=np.int8)
    code_of = {lab: c for c, lab in enumerate(LABELS)}
    done = 0
    leaf_sample = np.empty(0, dtype=int)
    new = np.ones(k.size, dtype=bool)
    while True:
        # Label the new leaves: one batched classifier call for both senses.
        kn, inew, jnew, sn = k[new], i[new], j[new], s[new]
        cx = reg[0, 0] + (inew + sn / 2) * cell[0]
        cy = reg[0, 1] + (jnew + sn / 2) * cell[1]
        result = analyze(assembly, cor_twist(np.column_stack([cx, cy]), senses[kn]),
                                   method=method)
        lab = result.labels
        first = sum(len(x) for x in xs)
        xs.append(cx)
        ys.append(cy)
        ss.append(senses[kn])
        labs.append(lab)
        margins.append(np.asarray(result.margin, dtype=float).reshape(-1))
        sample = np.empty(k.size, dtype=int)
        sample[~new] = leaf_sample
        sample[new] = first + np.arange(kn.size)
        leaf_sample = sample
        done += kn.size

        codes = np.array([code_of[x] for x in lab], dtype=np.int8)
        _paint(raster, kn, inew, jnew, sn, codes)
        split = _to_refine(_disagree(raster), k, i, j, s)
        if progress is not None:
            progress(done, done + 4 * int(split.sum()))
        if not split.any():
            break
        # Split the marked leaves in four; keep the others.
        h = s[split] // 2
        ks, is_, js = k[split], i[split], j[split]
        ck = np.repeat(ks, 4)
        ci = np.repeat(is_, 4) + np.tile([0, 1, 0, 1], len(h)) * np.repeat(h, 4)
        cj = np.repeat(js, 4) + np.tile([0, 0, 1, 1], len(h)) * np.repeat(h, 4)
        keep = ~split
        leaf_sample = leaf_sample[keep]
        k = np.concatenate([k[keep], ck])
        i = np.concatenate([i[keep], ci])
        j = np.concatenate([j[keep], cj])
        s = np.concatenate([s[keep], np.repeat(h, 4)])
        new = np.concatenate([np.zeros(keep.sum(), dtype=bool), np.ones(ck.size, dtype=bool)])

    # Order the leaves deterministically: sense, then x, then y.
    order = np.lexsort((j, i, k))
    k, i, j, s, leaf_sample = k[order], i[order], j[order], s[order], leaf_sample[order]
    x0 = reg[0, 0] + i * cell[0]
    y0 = reg[0, 1] + j * cell[1]
    cells = np.column_stack([x0, y0, x0 + s * cell[0], y0 + s * cell[1]])
    settings = MapSettings(region=_frozen(reg), resolution=res, cell=_frozen(cell),
                           levels=levels, method=method, size=assembly_size(assembly))
    return CorMap(
        cor_x=_frozen(np.concatenate(xs)), cor_y=_frozen(np.concatenate(ys)),
        sense=_frozen(np.concatenate(ss)), label=_frozen(np.concatenate(labs)),
        margin=_frozen(np.concatenate(margins)), cells=_frozen(cells),
        cell_sample=_frozen(leaf_sample), translations=stable_translations(assembly),
        settings=settings)


def default_length_scale(cor_map: CorMap, latitude_deg: float = DEFAULT_LATITUDE_DEG) -> float:
    """l putting the P COR closest to the origin at ``latitude_deg`` (Section VI).

    A COR c of sense s maps to ``(s cy, -s cx, s l) / sqrt(|c|^2 + l^2)``: latitude
    ``atan(l / |c|)``, so ``l = |c|min tan(latitude)``. Without a P COR (or with one at the
    origin) the assembly size is used.
    """
    p = cor_map.label == "P"
    if p.any():
        d = float(np.min(np.hypot(cor_map.cor_x[p], cor_map.cor_y[p])))
        if d > 1e-9 * cor_map.settings.size:
            return d * math.tan(math.radians(latitude_deg))
    return cor_map.settings.size


def _interval_angles(translations, step: float) -> np.ndarray:
    """Angles sampling the P translation set (intervals, antipodal pairs or the full circle)."""
    kind = getattr(translations, "kind", "empty")
    if kind == "full":
        return np.arange(0.0, 2 * math.pi, step)
    parts = []
    for a, b in getattr(translations, "intervals", ()):
        n = max(1, math.ceil((b - a) / step))
        parts.append(np.linspace(a, b, n + 1) if b > a else np.array([a]))
    return np.concatenate(parts) if parts else np.empty(0)


def sphere_points(cor_map: CorMap, length_scale: float | None = None, *,
                  equator_step_deg: float = 1.0) -> SpherePoints:
    """P twists on the unit velocity sphere {v : vx^2 + vy^2 + (l w)^2 = 1} (Sec. V-C, Fig. 10).

    Rotations come from the map's P samples (unit |w| twists scaled onto the sphere), the
    equator from the map's P translation directions. ``length_scale`` defaults to
    :func:`default_length_scale`.
    """
    l = default_length_scale(cor_map) if length_scale is None else float(length_scale)
    if not (l > 0 and math.isfinite(l)):
        raise ValueError(f"length_scale must be a positive number, got {length_scale!r}")
    p = cor_map.label == "P"
    sense = cor_map.sense[p].astype(float)
    v = sphere_twist(cor_twist(np.column_stack([cor_map.cor_x[p], cor_map.cor_y[p]]),
                               sense).reshape(-1, 3), l)
    ang = _interval_angles(cor_map.translations, math.radians(equator_step_deg))
    eq = np.column_stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)])
    return SpherePoints(points=_frozen(v), sense=_frozen(cor_map.sense[p]), equator=_frozen(eq),
                        length_scale=l)
