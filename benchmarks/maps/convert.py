"""Convert public motion-planning maps into stable-transport planning scenarios.

Reads the source files from checkouts given on the command line (nothing is downloaded or
copied: the scenarios hold our conversion, with the source cited in each header) and writes
``benchmarks/maps/*.yaml``. The readers are our own, written from the formats' specifications:

- **Collada** (``.dae``, OMPL.app's ``resources/2D``): the triangles of every mesh instanced in
  the visual scene (node matrices, translate / rotate / scale composed), in world coordinates;
  the 2-D shapes are extruded along the file's y axis (SketchUp, ``Z_UP`` read by Assimp as
  ``(x, z, -y)``), so the map plane is ``(x, z)`` of the file, as OMPL.app's SE(2) problems see
  it. The union of the projected triangles of positive area is the obstacle set.
- **SVG** (Bench-MR's ``polygon_mazes``, Inkscape paths of straight segments): each ``<path>``
  is one polygon (commands ``M m L l H h V v Z z``, the layer's ``translate``), y flipped so
  the map reads as drawn.
- **Grids**: a MovingAI ``.map`` (``@ O T W`` blocked, ``. G S`` free) or an image (a pixel is
  occupied when its grey value is at most half of full scale, Bench-MR's default threshold);
  occupied cells become unit squares, unioned.

Every obstacle is then made fit for a scenario: clipped to the workspace, simplified without
ever shrinking (``simplify(tol)`` of the polygon grown by ``tol``, unioned with the original;
small free gaps narrower than ``2 tol`` close: never a new passage), cut into simple pieces
without holes (a polygon with holes is split along a vertical line through a hole, recursively),
and checked against ``stable_transport/limits.py``.

Run (paths to checkouts of the two repositories, at the commits cited in the headers):

    python benchmarks/maps/convert.py --omplapp DIR --omplapp-commit SHA \
        --benchmr DIR --benchmr-commit SHA [--out benchmarks/maps] [--only NAME,...]

The held-out maps (``HOLDOUT``) go to ``OUT/holdout``, the sources' other queries
(``CFG_QUERIES``) to ``OUT/cfg``.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import Polygon, box
from shapely.ops import split

ASSEMBLY = """\
name: {name}
units: {{length: cm, mass: kg}}
gravity: 981
pusher:
  polygon: [[-1, -1], [16, -1], [16, 0], [0, 0], [0, 15], [-1, 15]]
parts:
  - name: large
    polygon: [[0, 0], [12, 0], [12, 8], [0, 8]]
    mass: 0.2856
    mu_support: 0.3
  - name: small
    polygon: [[0, 8], [8, 8], [8, 12], [0, 12]]
    mass: 0.0952
    mu_support: 0.3
contact_mu: 0.0
contacts: auto
"""
"""The open-floor assembly and pusher (scenarios/open_floor.yaml), copied exactly."""

ASSEMBLY_NOTE = """\
# Assembly: the Section VII fixture of scenarios/open_floor.yaml (12 x 8 cm and 8 x 4 cm parts in
# a right-angle pusher, about 17 x 16 cm with the pusher; frictionless contacts; minimum turning
# radii about 15.5 / 16.5 cm), copied exactly; units cm."""


# --- readers ------------------------------------------------------------------------------------

def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _floats(text: str | None) -> np.ndarray:
    return np.array(text.split(), dtype=float) if text and text.strip() else np.zeros(0)


def _node_matrix(node) -> np.ndarray:
    """The node's local transform: its <matrix>, <translate>, <rotate>, <scale> in order."""
    m = np.eye(4)
    for child in node:
        kind, v = _local(child.tag), _floats(child.text)
        if kind == "matrix":
            t = v.reshape(4, 4)
        elif kind == "translate":
            t = np.eye(4)
            t[:3, 3] = v
        elif kind == "scale":
            t = np.diag([*v, 1.0])
        elif kind == "rotate":
            axis, ang = v[:3] / np.linalg.norm(v[:3]), math.radians(v[3])
            k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]],
                          [-axis[1], axis[0], 0]])
            t = np.eye(4)
            t[:3, :3] = np.eye(3) + math.sin(ang) * k + (1 - math.cos(ang)) * k @ k
        else:
            continue
        m = m @ t
    return m


def _mesh_triangles(geometry) -> np.ndarray:
    """(n, 3, 3) triangles of one <geometry>'s <mesh> (``triangles`` and triangle
    ``polylist`` / ``polygons`` primitives; lines are ignored)."""
    mesh = next((c for c in geometry if _local(c.tag) == "mesh"), None)
    if mesh is None:
        return np.zeros((0, 3, 3))
    sources = {}
    for src in mesh:
        if _local(src.tag) != "source":
            continue
        arr = next(c for c in src.iter() if _local(c.tag) == "float_array")
        acc = next(c for c in src.iter() if _local(c.tag) == "accessor")
        stride = int(acc.get("stride", "1"))
        sources[src.get("id")] = _floats(arr.text).reshape(-1, stride)[:, :3]
    for v in mesh:
        if _local(v.tag) == "vertices":
            pos = next(i for i in v if _local(i.tag) == "input" and i.get("semantic") == "POSITION")
            sources[v.get("id")] = sources[pos.get("source").lstrip("#")]
    tris = []
    for prim in mesh:
        kind = _local(prim.tag)
        if kind not in ("triangles", "polylist", "polygons"):
            continue
        inputs = [i for i in prim if _local(i.tag) == "input"]
        stride = 1 + max(int(i.get("offset", "0")) for i in inputs)
        vin = next(i for i in inputs if i.get("semantic") == "VERTEX")
        pts, off = sources[vin.get("source").lstrip("#")], int(vin.get("offset", "0"))
        faces = []
        if kind == "polygons":
            for p in (c for c in prim if _local(c.tag) == "p"):
                faces.append(_floats(p.text).astype(int).reshape(-1, stride)[:, off])
        else:
            idx = np.concatenate([_floats(p.text) for p in prim if _local(p.tag) == "p"]
                                 ).astype(int).reshape(-1, stride)[:, off]
            counts = ([3] * (len(idx) // 3) if kind == "triangles" else
                      _floats(next(c for c in prim if _local(c.tag) == "vcount").text)
                      .astype(int).tolist())
            k = 0
            for n in counts:
                faces.append(idx[k:k + n])
                k += n
        for f in faces:  # fan triangulation (SketchUp's faces are triangles already)
            for j in range(1, len(f) - 1):
                tris.append(pts[[f[0], f[j], f[j + 1]]])
    return np.array(tris).reshape(-1, 3, 3)


def read_dae(path: Path) -> shapely.Geometry:
    """The obstacle region of an OMPL.app 2-D Collada world, in its map plane ``(x, z)``."""
    root = ET.parse(path).getroot()
    geometries = {g.get("id"): g for g in root.iter() if _local(g.tag) == "geometry"}
    lib_nodes = {n.get("id"): n for lib in root.iter() if _local(lib.tag) == "library_nodes"
                 for n in lib if _local(n.tag) == "node"}
    scene = next(s for s in root.iter() if _local(s.tag) == "visual_scene")
    tris = []

    def visit(node, m):
        m = m @ _node_matrix(node)
        for child in node:
            kind = _local(child.tag)
            if kind == "node":
                visit(child, m)
            elif kind == "instance_node":
                visit(lib_nodes[child.get("url").lstrip("#")], m)
            elif kind == "instance_geometry":
                t = _mesh_triangles(geometries[child.get("url").lstrip("#")])
                if len(t):
                    h = np.concatenate([t, np.ones((*t.shape[:2], 1))], axis=2)
                    tris.append((h @ m.T)[..., :3])

    for node in scene:
        if _local(node.tag) == "node":
            visit(node, np.eye(4))
    t = np.concatenate(tris)[..., [0, 2]]  # map plane (x, z): the shapes are extruded along y
    area = 0.5 * np.abs((t[:, 1, 0] - t[:, 0, 0]) * (t[:, 2, 1] - t[:, 0, 1])
                        - (t[:, 2, 0] - t[:, 0, 0]) * (t[:, 1, 1] - t[:, 0, 1]))
    t = t[area > 1e-9 * max(1.0, float(np.ptp(t.reshape(-1, 2), axis=0).max())) ** 2]
    return shapely.union_all(shapely.polygons(t)).buffer(0)


_SVG_TOKEN = re.compile(r"[MmLlHhVvZz]|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def _svg_path(d: str) -> list[np.ndarray]:
    """Rings of an SVG path of straight segments (``M m L l H h V v Z z``)."""
    toks, rings, ring = _SVG_TOKEN.findall(d), [], []
    cmd, i, cur, first = "M", 0, np.zeros(2), np.zeros(2)

    def num():
        nonlocal i
        i += 1
        return float(toks[i - 1])

    while i < len(toks):
        if toks[i].isalpha():
            cmd, i = toks[i], i + 1
            if cmd in "Zz":
                if ring:
                    rings.append(np.array(ring))
                ring, cur = [], first.copy()
                continue
        rel = cmd.islower()
        c = cmd.upper()
        if c == "M":
            p = np.array([num(), num()])
            cur = cur + p if rel else p
            if ring:
                rings.append(np.array(ring))
            ring, first = [cur.copy()], cur.copy()
            cmd = "l" if rel else "L"  # later pairs are line-tos
        elif c == "L":
            p = np.array([num(), num()])
            cur = cur + p if rel else p
            ring.append(cur.copy())
        elif c == "H":
            x = num()
            cur = np.array([cur[0] + x if rel else x, cur[1]])
            ring.append(cur.copy())
        elif c == "V":
            y = num()
            cur = np.array([cur[0], cur[1] + y if rel else y])
            ring.append(cur.copy())
        else:
            raise ValueError(f"SVG path command {cmd!r} is not supported (straight segments only)")
    if ring:
        rings.append(np.array(ring))
    return rings


def read_svg(path: Path) -> tuple[shapely.Geometry, tuple[float, float]]:
    """The polygons of a Bench-MR SVG map (y up) and the size of its view box."""
    root = ET.parse(path).getroot()
    vb = _floats(root.get("viewBox").replace(",", " "))
    polys = []

    def visit(el, off):
        tr = el.get("transform")
        if tr:
            m = re.fullmatch(r"\s*translate\(\s*([-+\deE.]+)[ ,]+([-+\deE.]+)\s*\)\s*", tr)
            if not m:
                raise ValueError(f"{path}: transform {tr!r} is not supported (translate only)")
            off = off + np.array([float(m.group(1)), float(m.group(2))])
        if _local(el.tag) == "path":
            for r in _svg_path(el.get("d")):
                if len(r) >= 3:
                    p = (r + off - vb[:2]) * np.array([1.0, -1.0]) + np.array([0.0, vb[3]])
                    polys.append(Polygon(p).buffer(0))
        for child in el:
            visit(child, off)

    visit(root, np.zeros(2))
    return shapely.union_all(polys), (float(vb[2]), float(vb[3]))


def read_movingai(path: Path) -> np.ndarray:
    """A MovingAI ``.map`` as a boolean grid, ``True`` = blocked, row 0 at the top."""
    lines = path.read_text().splitlines()
    h = int(next(ln for ln in lines if ln.startswith("height")).split()[1])
    w = int(next(ln for ln in lines if ln.startswith("width")).split()[1])
    rows = lines[lines.index("map") + 1:][:h]
    grid = np.array([[ch in "@OTW" for ch in row[:w]] for row in rows])
    assert grid.shape == (h, w), (grid.shape, h, w)
    return grid


def read_image(path: Path, threshold: float = 0.5) -> np.ndarray:
    """An occupancy image as a boolean grid (grey <= threshold * 255 is occupied), row 0 at
    the top (Pillow, through matplotlib's dependency)."""
    from PIL import Image  # noqa: PLC0415

    a = np.asarray(Image.open(path).convert("L"), dtype=float)
    return a <= threshold * 255.0


def grid_geometry(grid: np.ndarray, cell: float, *, origin=(0.0, 0.0)) -> shapely.Geometry:
    """Occupied cells as squares of side ``cell`` (row 0 at the top, y up), unioned; runs of
    cells in a row are merged first."""
    h, w = grid.shape
    rects = []
    for r in range(h):
        row = grid[r]
        y0 = origin[1] + (h - 1 - r) * cell
        c = 0
        while c < w:
            if row[c]:
                c1 = c
                while c1 < w and row[c1]:
                    c1 += 1
                rects.append(box(origin[0] + c * cell, y0, origin[0] + c1 * cell, y0 + cell))
                c = c1
            else:
                c += 1
    return shapely.union_all(rects) if rects else Polygon()


# --- obstacles fit for a scenario ---------------------------------------------------------------

def _polygons(g) -> list[Polygon]:
    if g.is_empty:
        return []
    if isinstance(g, Polygon):
        return [g]
    if hasattr(g, "geoms"):
        return [p for sub in g.geoms for p in _polygons(sub)]
    return []


def simplify_outward(g, tol: float) -> shapely.Geometry:
    """A simpler region that contains ``g`` and stays within ``2 tol`` of it: the
    simplification of ``g`` grown by ``tol``, unioned with ``g`` (never shrinks an obstacle)."""
    if tol <= 0:
        return g
    grown = g.buffer(tol, join_style="mitre", mitre_limit=2.0)
    return shapely.union(grown.simplify(tol, preserve_topology=True), g).buffer(0)


def _without_slivers(p: Polygon, width: float = 0.02) -> Polygon:
    """``p`` with its holes narrower than ``width`` filled (slivers between a mesh's triangles:
    below the 0.01 rounding, no footprint fits; filling only grows the obstacle)."""
    keep = [r for r in p.interiors if not Polygon(r).buffer(-width / 2).is_empty]
    return p if len(keep) == len(p.interiors) else Polygon(p.exterior, keep)


def _without_holes(p: Polygon, depth: int = 0) -> list[Polygon]:
    """``p`` cut into polygons without holes (vertical cuts through a hole's centre)."""
    if not p.interiors:
        return [p]
    if depth > 40:
        raise ValueError("could not cut a polygon's holes")
    hole = Polygon(p.interiors[0])
    rp = hole.representative_point()
    hx0, hy0, hx1, hy1 = hole.bounds
    x0, y0, x1, y1 = p.bounds
    # a cut through a hole that only touches the piece's edge leaves one piece: try the next
    cuts = [shapely.LineString([(x, y0 - 1), (x, y1 + 1)]) for x in (rp.x, (hx0 + hx1) / 2)]
    cuts += [shapely.LineString([(x0 - 1, y), (x1 + 1, y)]) for y in (rp.y, (hy0 + hy1) / 2)]
    for cut in cuts:
        pieces = _polygons(split(p, cut))
        if len(pieces) > 1:
            break
    else:
        raise ValueError("could not cut a polygon's holes")
    out = []
    for q in pieces:
        out.extend(_without_holes(q, depth + 1))
    return out


def _clean_ring(p: Polygon, tol: float) -> np.ndarray:
    """The exterior's vertices (no repeat, collinear ones dropped), counter-clockwise.

    One vertex is dropped at a time and judged against its current neighbours: judging every
    vertex against the original ring would drop both copies of a repeat, and with them a
    corner of the polygon."""
    p = shapely.orient_polygons(p) if hasattr(shapely, "orient_polygons") else \
        shapely.geometry.polygon.orient(p)
    ring = np.asarray(p.exterior.coords)[:-1]
    thr = 1e-12 * max(1.0, tol) ** 2
    while len(ring) >= 3:
        prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        cross = ((ring[:, 0] - prev[:, 0]) * (nxt[:, 1] - ring[:, 1])
                 - (ring[:, 1] - prev[:, 1]) * (nxt[:, 0] - ring[:, 0]))
        bad = (np.hypot(*(ring - prev).T) <= 1e-9) | (np.abs(cross) <= thr)
        if not bad.any():
            break
        ring = np.delete(ring, int(np.flatnonzero(bad)[0]), axis=0)
    return ring


def _dedupe(ring: np.ndarray) -> np.ndarray:
    """``ring`` without repeated (consecutive, also last-first) and collinear vertices."""
    while True:
        n = len(ring)
        if n < 3:
            return ring
        prev, nxt = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        cross = ((ring[:, 0] - prev[:, 0]) * (nxt[:, 1] - ring[:, 1])
                 - (ring[:, 1] - prev[:, 1]) * (nxt[:, 0] - ring[:, 0]))
        same = np.all(ring == prev, axis=1)
        if same.any():  # repeats first: the vertex before a repeat also has cross == 0
            ring = ring[~same]
            continue
        if not np.any(cross == 0):
            return ring
        ring = np.delete(ring, int(np.flatnonzero(cross == 0)[0]), axis=0)


def obstacles_for(g, workspace, *, tol: float, max_vertices: int = 200) -> list[np.ndarray]:
    """The obstacle polygons of region ``g`` inside ``workspace`` ``((x0, y0), (x1, y1))``:
    clipped, simplified outward by ``tol``, cut into hole-free pieces (a piece with more than
    ``max_vertices`` vertices is cut in two), rounded outward to 0.01 (a vertex moves at most
    0.0071, covered by growing each piece by 0.01 first). No piece is ever dropped."""
    ws = box(*workspace[0], *workspace[1])
    g = shapely.intersection(g.buffer(0), ws)
    g = simplify_outward(g, tol)
    g = shapely.intersection(g, ws.buffer(tol)).buffer(0)
    pieces = []
    for p in _polygons(g):
        try:
            pieces.extend(_without_holes(p))
        except ValueError:  # a sliver hole that no straight cut removes (H_planar's mesh)
            pieces.extend(_without_holes(_without_slivers(p)))
    out = []
    while pieces:
        p = pieces.pop()
        if len(p.exterior.coords) - 1 > max_vertices:
            x0, y0, x1, y1 = p.bounds
            if x1 - x0 >= y1 - y0:
                cut = shapely.LineString([((x0 + x1) / 2, y0 - 1), ((x0 + x1) / 2, y1 + 1)])
            else:
                cut = shapely.LineString([(x0 - 1, (y0 + y1) / 2), (x1 + 1, (y0 + y1) / 2)])
            for q in _polygons(split(p, cut)):
                pieces.extend(_without_holes(q))
            continue
        # round outward: the piece grown by 0.01 (mitre), then its vertices rounded to 0.01
        # (repeats and collinear vertices that rounding makes are dropped)
        for grow in (0.01, 0.02, 0.04):
            grown = p.buffer(grow, join_style="mitre", mitre_limit=1.5).simplify(grow * 0.4)
            ring = _dedupe(np.round(_clean_ring(grown, tol), 2))
            if len(ring) >= 3 and (q := Polygon(ring)).is_valid and q.buffer(1e-9).covers(p):
                break
        else:
            raise ValueError("could not round an obstacle outward")
        out.append(ring)
    out.sort(key=lambda r: (round(float(r[:, 0].min()), 2), round(float(r[:, 1].min()), 2)))
    return out


# --- scenarios ----------------------------------------------------------------------------------

FOOTPRINT_CENTRE = (7.5, 7.0)
"""Centre of the assembly's bounding box in its frame (pusher and parts span x -1..16,
y -1..15): where a source's robot-centre pose puts the assembly."""

SOURCES = {
    "omplapp": dict(url="https://github.com/ompl/omplapp",
                    licence="OMPL.app: Rice University software licence (academic, "
                            "non-commercial; LICENSE of the repository); OMPL: BSD-3-Clause"),
    "benchmr": dict(url="https://github.com/robot-motion/bench-mr",
                    licence="MIT (LICENSE of the repository, Copyright (c) 2017 Eric Heiden)"),
}


@dataclass(frozen=True)
class MapScenario:
    """One converted map and its query. Source coordinates are the map plane's (DAE, SVG with
    y up) or cells (grids, ``(column, row)`` from the top left); ``scale`` is cm per source
    unit; ``crop`` ``(x0, y0, x1, y1)`` in source units (the workspace, moved to the origin).
    Poses: ``(x, y, theta_deg)`` of the assembly frame in the scenario (cm) or, with
    ``*_centre``, the source pose ``(x, y, theta_rad)`` of the robot's centre (the footprint's
    centre goes there)."""

    name: str
    title: str
    source: str
    path: str
    kind: str  # dae | svg | movingai | image
    scale: float
    crop: tuple[float, float, float, float]
    tests: str
    start: tuple | None = None
    goal: tuple | None = None
    start_centre: tuple | None = None
    goal_centre: tuple | None = None
    tolerance: tuple[float, float] = (3.0, 10.0)
    simplify: float = 0.0
    """Outward simplification tolerance, cm."""
    query_note: str = ""
    expect: str = "plan"
    """'plan', or 'no plan' (the query's goal cannot be reached; both bounds finite)."""
    extra: tuple = field(default_factory=tuple)


def _source_geometry(spec: MapScenario, root: Path) -> shapely.Geometry:
    f = root / spec.path
    if spec.kind == "dae":
        return read_dae(f)
    if spec.kind == "svg":
        return read_svg(f)[0]
    grid = read_movingai(f) if spec.kind == "movingai" else read_image(f)
    # cells as unit squares with (column, row) = (x, y) and y down: flip to y up about the crop
    return grid_geometry(grid, 1.0)  # row 0 at the top: y = rows - row (y up)


def _to_scenario(spec: MapScenario, g) -> tuple[shapely.Geometry, tuple]:
    """Crop, move the crop's corner to the origin (y up) and scale to cm; the workspace."""
    x0, y0, x1, y1 = spec.crop
    g = shapely.intersection(g, box(x0, y0, x1, y1))
    g = affinity.scale(affinity.translate(g, -x0, -y0), spec.scale, spec.scale, origin=(0, 0))
    ws = ((0.0, 0.0), (round((x1 - x0) * spec.scale, 2), round((y1 - y0) * spec.scale, 2)))
    return g, ws


def frame_pose(spec: MapScenario, pose_centre, grid_rows: int | None = None) -> tuple:
    """A source robot-centre pose ``(x, y, theta_rad)`` as the assembly frame's pose in the
    scenario (cm, degrees), the footprint's centre on the source position."""
    x, y, th = pose_centre
    if grid_rows is not None:  # grid sources: (column, row) from the top, y down
        y = grid_rows - y
    x0, y0 = spec.crop[0], spec.crop[1]
    cx, cy = (x - x0) * spec.scale, (y - y0) * spec.scale
    c, s = math.cos(th), math.sin(th)
    ox = cx - (c * FOOTPRINT_CENTRE[0] - s * FOOTPRINT_CENTRE[1])
    oy = cy - (s * FOOTPRINT_CENTRE[0] + c * FOOTPRINT_CENTRE[1])
    return (round(ox, 2), round(oy, 2), round(math.degrees(th), 2))


def _fmt(v: float) -> str:
    s = f"{v:.2f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _poly(ring) -> str:
    return "[" + ", ".join(f"[{_fmt(x)}, {_fmt(y)}]" for x, y in ring) + "]"


def scenario_text(spec: MapScenario, obstacles, ws, start, goal, commit: str) -> str:
    src = SOURCES[spec.source]
    nv = sum(len(o) for o in obstacles)
    w, h = ws[1]
    header = [
        f"# {spec.title}",
        f"# Source: {src['url']}, file {spec.path}, commit {commit}",
        f"# Licence of the source: {src['licence']}.",
        f"# Conversion (benchmarks/maps/convert.py): {spec.kind} read, crop "
        f"{_fmt(spec.crop[0])}..{_fmt(spec.crop[2])} x {_fmt(spec.crop[1])}..{_fmt(spec.crop[3])} "
        f"source units, moved to the origin and scaled {_fmt(spec.scale)} cm per unit "
        f"(workspace {_fmt(w)} x {_fmt(h)} cm);",
        f"# obstacles simplified outward by {_fmt(spec.simplify)} cm (never shrunk), cut into "
        f"hole-free pieces, vertices rounded outward to 0.01 cm: {len(obstacles)} obstacles, "
        f"{nv} vertices.",
    ]
    header += [f"# {ln}" if ln else "#" for ln in spec.query_note.strip().splitlines()]
    header += [f"# Tests: {spec.tests}", f"# Expect: {spec.expect}."]
    header += ASSEMBLY_NOTE.splitlines()
    body = ASSEMBLY.format(name=f"{spec.name} ({spec.title.split(':')[0]})")
    lines = ["planning:",
             f"  workspace: [[{_fmt(ws[0][0])}, {_fmt(ws[0][1])}], [{_fmt(w)}, {_fmt(h)}]]",
             "  obstacles:"]
    lines += [f"    - {_poly(o)}" for o in obstacles] if obstacles else ["    []"]
    lines += [f"  start: [{_fmt(start[0])}, {_fmt(start[1])}, {_fmt(start[2])}]",
              f"  goal: [{_fmt(goal[0])}, {_fmt(goal[1])}, {_fmt(goal[2])}]",
              f"  goal_tolerance: {{position: {_fmt(spec.tolerance[0])}, "
              f"angle: {_fmt(spec.tolerance[1])}}}",
              "  speed: {linear: 7, angular: 20}",
              "  planner: lattice",
              "  time_limit: 10",
              "  seed: 1"]
    return "\n".join(header) + "\n" + body + "\n".join(lines) + "\n"


def convert(spec: MapScenario, root: Path, commit: str) -> tuple[str, dict]:
    """The scenario text of ``spec`` read from checkout ``root``, and figures about it."""
    g = _source_geometry(spec, root)
    rows = None
    if spec.kind in ("movingai", "image"):
        rows = (read_movingai(root / spec.path) if spec.kind == "movingai"
                else read_image(root / spec.path)).shape[0]
    crop = spec.crop
    if rows is not None:  # crops of grids are given in (column, row) from the top
        crop = (crop[0], rows - crop[3], crop[2], rows - crop[1])
    spec_c = dataclasses_replace(spec, crop=crop)
    g, ws = _to_scenario(spec_c, g)
    obstacles = obstacles_for(g, ws, tol=spec.simplify)
    start = spec.start or frame_pose(spec_c, spec.start_centre, rows)
    goal = spec.goal or frame_pose(spec_c, spec.goal_centre, rows)
    text = scenario_text(spec, obstacles, ws, start, goal, commit)
    return text, dict(obstacles=len(obstacles), vertices=sum(len(o) for o in obstacles),
                      max_vertices=max((len(o) for o in obstacles), default=0),
                      workspace=ws, start=start, goal=goal)


def dataclasses_replace(obj, **kw):
    import dataclasses  # noqa: PLC0415

    return dataclasses.replace(obj, **kw)


# --- the suite ----------------------------------------------------------------------------------

_D = math.radians
OMPL2D = "resources/2D"

SPECS: tuple[MapScenario, ...] = (
    MapScenario(
        name="bugtrap", title="OMPL.app BugTrap_planar: out of a bug trap",
        source="omplapp", path=f"{OMPL2D}/BugTrap_planar_env.dae", kind="dae", scale=5.0,
        crop=(-50, -50, 50, 50), start_centre=(7.02, -12.0, 0.0),
        goal_centre=(-36.98, -10.0, 2.25147473507),
        query_note="Query: BugTrap_planar.cfg's start (inside the trap, in its lower pocket) and "
                   "goal (outside, to the left),\nrobot centre -> the footprint's centre. The "
                   "trap's mouth is a 30 cm channel 85 cm long.",
        tests="bug trap (leave a pocket through a long channel pointing the other way)"),
    MapScenario(
        name="maze", title="OMPL.app Maze_planar: a maze of curved walls",
        source="omplapp", path=f"{OMPL2D}/Maze_planar_env.dae", kind="dae", scale=6.0,
        crop=(-50, -50, 50, 50), start_centre=(0.01, -0.15, 0.0),
        goal_centre=(41.01, -0.15, 0.802851455917),
        query_note="Query: Maze_planar.cfg's start and goal, robot centre -> the footprint's "
                   "centre; narrowest passage\non the way about 37 cm.",
        tests="maze"),
    MapScenario(
        name="unique_maze", title="OMPL.app UniqueSolutionMaze: a maze with one solution",
        source="omplapp", path=f"{OMPL2D}/UniqueSolutionMaze_env.dae", kind="dae", scale=6.0,
        crop=(-50.36, -49.75, 49.64, 50.21), start_centre=(-43.95, -42.75, 0.0),
        goal_centre=(44.05, 45.25, 0.0),
        query_note="Query: UniqueSolutionMaze.cfg's start and goal (corner to corner), robot "
                   "centre -> the footprint's centre;\ncorridors about 46 cm, right-angle bends.",
        tests="maze (one homotopy class, many right-angle bends and dead ends)"),
    MapScenario(
        name="random_polygons", title="OMPL.app RandomPolygons_planar: clutter",
        source="omplapp", path=f"{OMPL2D}/RandomPolygons_planar_env.dae", kind="dae",
        scale=4.0, crop=(-50, -50, 50, 50), start_centre=(-32.99, 42.85, _D(-90)),
        goal_centre=(14.01, -43.15, 0.802851455917),
        query_note="Query: RandomPolygons_planar.cfg's start and goal, robot centre -> the "
                   "footprint's centre; the start\nheading is -90 deg, not the .cfg's 0: at 0 "
                   "the forward-only assembly faces a polygon 20 cm ahead\nwith the top wall "
                   "29 cm to its left (in 17 runs of every planner at 0 the search never came\n"
                   "within 389 cm of the goal, 398 cm away).",
        tests="clutter (many small convex obstacles)"),
    MapScenario(
        name="passage", title="OMPL.app Passage_planar: a narrow slanted passage",
        source="omplapp", path=f"{OMPL2D}/Passage_planar_env.dae", kind="dae", scale=3.5,
        crop=(-50, -50, 50, 50), start_centre=(-35.0, -35.0, _D(90)),
        goal_centre=(35.0, 35.0, _D(90)),
        query_note="Query (ours: the source has no .cfg): bottom left to top right. Both walls "
                   "touch the workspace edge,\nso the only way is the 30 cm gap between their "
                   "tips.",
        tests="narrow passage (a slanted gap twice the footprint's width; walls touch the "
              "boundary)"),
    MapScenario(
        name="parking", title="Bench-MR parking1: into a parking slot",
        source="benchmr", path="bin/polygon_mazes/parking1.svg", kind="svg", scale=10.0,
        crop=(0, 0, 18.7, 14.45), start_centre=(10.4, 2.6, _D(90)),
        goal_centre=(4.03, 12.2, _D(90)),
        query_note="Query (ours): from the gap in the lower row of cars, nose in, to the free "
                   "slot of the upper row\n(30 cm wide), across a 45 cm lane.",
        tests="U-turn-like S manoeuvre into a slot barely twice the footprint's width"),
    MapScenario(
        name="warehouse_uturn", title="Bench-MR warehouse: U-turn into a 44 cm aisle",
        source="benchmr", path="bin/polygon_mazes/warehouse.svg", kind="svg", scale=6.7,
        crop=(0, 0, 85.8, 80.5), start_centre=(25.7, 45.0, _D(-90)),
        goal_centre=(42.25, 45.0, _D(90)), simplify=0.5,
        query_note="Query (ours): from the first aisle between shelves heading down, to the "
                   "second aisle (44 cm wide)\nheading up: out at the bottom, along the 62 cm "
                   "cross lane, a U-turn into the next aisle.",
        tests="U-turn into an aisle"),
    MapScenario(
        name="intel_lab", title="Bench-MR intel-lab: from the corridor into a room",
        source="benchmr", path="bin/image_mazes/intel-lab.png", kind="image", scale=1.5,
        crop=(0, 290, 290, 581), start_centre=(120, 460, _D(0)),
        goal_centre=(181.3, 427.7, _D(0)),
        simplify=1.5,
        query_note="Query (ours): the south-west quarter of the Intel lab map (an occupancy "
                   "image, 1.5 cm per pixel):\nfrom the ring corridor into a side room "
                   "through its door. Cells: grey <= 50% is occupied.",
        tests="indoor map from an occupancy image (noisy walls, door)"),
    MapScenario(
        name="berlin", title="MovingAI Berlin_0_256 (via Bench-MR): a street crop",
        source="benchmr", path="bin/moving_ai_scenarios/Berlin_0_256.map", kind="movingai",
        scale=5.0, crop=(128, 128, 224, 224), start_centre=(140, 150, _D(0)),
        goal_centre=(218, 157, _D(90)),
        simplify=2.5,
        query_note="Query (ours): a 96 x 96 cell crop of the street map (5 cm per cell): from the "
                   "west, along the street\nnorth of a long block "
                   "(past a small block), then north between two blocks.\nThe map is from "
                   "the Moving AI Lab's 2D street benchmark\n"
                   "(https://www.movingai.com/benchmarks/street/index.html), as "
                   "Bench-MR's bin/moving_ai_scenarios/README.md credits it.",
        tests="street map (grid cells, building blocks)"),
    MapScenario(
        name="bugtrap_no_plan", title="OMPL.app BugTrap_planar, small: goal inside the trap",
        source="omplapp", path=f"{OMPL2D}/BugTrap_planar_env.dae", kind="dae", scale=2.2,
        crop=(-50, -50, 50, 50), start_centre=(-36.98, -10.0, 0.0),
        goal_centre=(-7.0, 0.0, _D(90)),
        query_note="Query (ours): the bug trap at 2.2 cm per unit; the goal is inside the trap, "
                   "whose only opening is a\n13.2 cm channel (source y -3..3), narrower than "
                   "the footprint's smallest width (15.33 cm): no plan\nexists, though the goal "
                   "pose is free and the lower bound is finite.",
        tests="no plan (goal in a pocket the assembly cannot enter)", expect="no plan"),
)


HOLDOUT: tuple[MapScenario, ...] = (
    MapScenario(
        name="barriers", title="OMPL.app Barriers_easy: across a hall of barriers",
        source="omplapp", path=f"{OMPL2D}/Barriers_easy_env.dae", kind="dae", scale=1.0,
        crop=(0, -440.23, 661.03, 0.49), start_centre=(34.81, -75.0, 0.0),
        goal_centre=(620.0, -375.0, -math.pi),
        query_note="Query: Barriers.cfg's start and goal, robot centre -> the footprint's "
                   "centre; 1 cm per unit, so the\ngaps between the barriers are 40-80 cm; "
                   "the goal faces back the way the assembly comes.",
        tests="clutter (a hall of barriers; the goal heading reversed)"),
    MapScenario(
        name="h_slot", title="OMPL.app H_planar: through the H's slot",
        source="omplapp", path=f"{OMPL2D}/H_planar_env.dae", kind="dae", scale=4.0,
        crop=(-55, -55.03, 55, 55.03), start_centre=(-35.0, -35.0, _D(90)),
        goal_centre=(30.0, 35.0, _D(90)),
        query_note="Query (ours: the source has no .cfg): up the left column, through the "
                   "22 cm slot between the H's\nblocks (100 cm long; the footprint's smallest "
                   "width is 15.33 cm), then up the right column.",
        tests="narrow passage (a long slot 1.4 times the footprint's smallest width)"),
    MapScenario(
        name="warehouse2", title="Bench-MR warehouse2: round a block of boxes",
        source="benchmr", path="bin/polygon_mazes/warehouse2.svg", kind="svg", scale=6.7,
        crop=(0, 0, 124.5, 81.3), start_centre=(20.0, 41.5, 0.0),
        goal_centre=(100.0, 39.0, math.pi), simplify=0.5,
        query_note="Query (ours): from an aisle of the west hall heading east, through the "
                   "door of the middle wall,\ninto the aisle between two rows of boxes "
                   "heading west (entered from its east end: a U-turn).",
        tests="U-turn (round a block of boxes into an aisle)"),
    MapScenario(
        name="parking3", title="Bench-MR parking3: from one slot to another",
        source="benchmr", path="bin/polygon_mazes/parking3.svg", kind="svg", scale=10.0,
        crop=(0, 0, 36.7, 26.7), start_centre=(28.5, 10.8, _D(90)),
        goal_centre=(13.8, 18.0, math.pi),
        query_note="Query (ours): out of a gap in the lower row of cars (nose up), west along "
                   "the lane, into a gap\nof the upper row heading west.",
        tests="slot to slot across a lane"),
    MapScenario(
        name="denver", title="MovingAI Denver_1_256 (via Bench-MR): a street crop",
        source="benchmr", path="bin/moving_ai_scenarios/Denver_1_256.map", kind="movingai",
        scale=5.0, crop=(150, 160, 246, 256), start_centre=(155, 246, _D(90)),
        goal_centre=(230, 176, 0.0), simplify=2.5,
        query_note="Query (ours): a 96 x 96 cell crop of the street map (5 cm per cell), from "
                   "its south-west corner\nto the north-east between building blocks.",
        tests="street map (grid cells, building blocks)"),
    MapScenario(
        name="freiburg", title="Bench-MR freiburg: from the corridor into a room",
        source="benchmr", path="bin/image_mazes/freiburg.png", kind="image", scale=1.5,
        crop=(380, 28, 780, 308), start_centre=(400, 195, 0.0),
        goal_centre=(660, 254.7, _D(-90)), simplify=1.5,
        query_note="Query (ours): a crop of the Freiburg occupancy image (1.5 cm per pixel): "
                   "from the west end of the\ncorridor through a door into a cluttered room, "
                   "heading south. Cells: grey <= 50% is occupied.",
        tests="indoor map from an occupancy image (noisy walls, door, clutter)"),
)
"""Held-out maps (``benchmarks/maps/holdout``): converted after the suite's planner work, from
source files the suite does not use, and never tuned against: a check on maps nobody drew."""

def _query_on(suite_map: str, **query) -> MapScenario:
    """The suite's map ``suite_map`` (its source file, crop, scale and simplification) with
    another query: the fields given (name, title, poses, notes)."""
    return dataclasses_replace(next(s for s in SPECS if s.name == suite_map), **query)


CFG_QUERIES: tuple[MapScenario, ...] = (
    _query_on(
        "bugtrap", name="bugtrap_dcar",
        title="OMPL.app BugTrap_dcar: the dynamic car's bug-trap query",
        start_centre=(6.0, 12.0, 0.0), goal_centre=(-39.0, 0.0, 0.0),
        query_note="Query: BugTrap_dcar.cfg's start (inside the trap, in its upper pocket, "
                   "facing the pocket's\nclosed end) and goal (outside, to the left), robot "
                   "centre -> the footprint's centre.",
        tests="bug trap (turn round inside the trap, then out through the channel)"),
    _query_on(
        "maze", name="maze_kcar", title="OMPL.app Maze_kcar: the kinematic car's maze query",
        start_centre=(0.01, -0.15, 0.0), goal_centre=(45.01, -0.15, 0.0),
        query_note="Query: Maze_kcar.cfg's start and goal, robot centre -> the footprint's "
                   "centre.",
        tests="maze"),
)
"""The sources' other queries (their ``.cfg`` files for car robots) on the suite's maps
(``benchmarks/maps/cfg``): public queries nobody here drew, measured once the planner work was
done (stop 31), never tuned against."""



def plot(spec_name: str, text: str, out: Path) -> None:
    """A picture of a converted scenario with the footprint at its start and goal (for review)."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415
    import yaml  # noqa: PLC0415

    d = yaml.safe_load(text)
    pl = d["planning"]
    fig, ax = plt.subplots(figsize=(7, 7))
    for o in pl["obstacles"]:
        o = np.asarray(o)
        ax.fill(o[:, 0], o[:, 1], color="0.2")
    (x0, y0), (x1, y1) = pl["workspace"]
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "k-")
    bodies = [np.asarray(d["pusher"]["polygon"])] + [np.asarray(p["polygon"]) for p in d["parts"]]
    for pose, col in ((pl["start"], "tab:green"), (pl["goal"], "tab:red")):
        c, s = math.cos(math.radians(pose[2])), math.sin(math.radians(pose[2]))
        for b in bodies:
            w = b @ np.array([[c, s], [-s, c]]) + np.array(pose[:2])
            ax.fill(w[:, 0], w[:, 1], color=col, alpha=0.7)
    ax.set_aspect("equal")
    ax.set_title(spec_name)
    fig.savefig(out, dpi=80)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--omplapp", type=Path, required=True, help="checkout of ompl/omplapp")
    ap.add_argument("--omplapp-commit", required=True)
    ap.add_argument("--benchmr", type=Path, required=True,
                    help="checkout of robot-motion/bench-mr")
    ap.add_argument("--benchmr-commit", required=True)
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent)
    ap.add_argument("--only", help="comma-separated scenario names")
    ap.add_argument("--plot", type=Path, help="also draw each scenario into this directory")
    args = ap.parse_args(argv)
    roots = {"omplapp": (args.omplapp, args.omplapp_commit),
             "benchmr": (args.benchmr, args.benchmr_commit)}
    only = set(args.only.split(",")) if args.only else None
    for spec in SPECS + HOLDOUT + CFG_QUERIES:
        if only and spec.name not in only:
            continue
        root, commit = roots[spec.source]
        text, info = convert(spec, root, commit)
        folder = (args.out / "holdout" if spec in HOLDOUT
                  else args.out / "cfg" if spec in CFG_QUERIES else args.out)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{spec.name}.yaml").write_text(text)
        if args.plot:
            args.plot.mkdir(parents=True, exist_ok=True)
            plot(spec.name, text, args.plot / f"{spec.name}.png")
        print(f"{spec.name}: {info['obstacles']} obstacles, {info['vertices']} vertices "
              f"(largest {info['max_vertices']}), workspace {info['workspace'][1]}, start "
              f"{info['start']}, goal {info['goal']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
