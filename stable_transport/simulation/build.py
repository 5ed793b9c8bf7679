"""MuJoCo model of an assembly: prisms of the polygons, the kinematic pusher, contact pairs,
and the support (the ``coulomb`` floor's support-friction actuators or the ``contact`` floor).

Every part is a thin prism of its polygon (convex pieces: boxes for rectangles, convex meshes
otherwise, from :func:`convex_pieces`) on a planar body (slide x, slide y, hinge z through the
assembly-frame origin, so the body frame is the assembly frame at the nominal placement).

* ``floor="coulomb"`` (default): no floor geometry. Each support point of the pressure
  distribution (support.py) is a site carrying two actuators along the site's x and y axes with
  force ``-ctrl x velocity`` (affine gain); the stepping loop sets ``ctrl`` to the smooth Coulomb
  coefficient every step and the ``implicit`` integrator makes it backward Euler.
* ``floor="contact"`` (the former model, kept to show what it got wrong): the planar body is a
  light *slider* (0.1 % of the mass) carrying the side faces, with a *foot* hanging from it
  (slide z, tilts about x and y through a floor point under the CM; 99.9 % of the mass) whose
  bottom face rests on a MuJoCo floor with friction ``mu_support``. MuJoCo's soft contacts need
  normal motion to slide, so the sliding foot hops (floor load 9.8 +- 5 N at 100 Hz for a 1 kg
  block) and a fence contact near its cone edge ratchets along.

The pusher is a *kinematic* body (slide x, slide y, hinge z) whose joint positions and
velocities are prescribed every step (a mocap body would give its contacts zero relative
velocity). All contacts are explicit ``<pair>`` elements: part--part and part--pusher with the
scenario contacts' ``mu`` between those bodies (their largest; the scenario's largest ``mu`` for
bodies without a listed contact; ``SimConfig.mu_override`` replaces them), ``condim`` 1 when
frictionless, elliptic cones. Solver: Newton, tolerance 1e-12, 200 iterations (1e-10 was too
loose at the cone edge); no ``noslip_iterations`` (they do nothing on planar slide-slide-hinge
bodies).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import shapely
from shapely.geometry import Polygon

from ..model import PUSHER, Assembly, polygon_area
from .config import DEFAULT_CONFIG, GRAVITY_SI, SimConfig, assembly_size, engine_scales
from .support import PressureDistribution, SupportFriction, pressure_distribution

SLIDER_MASS_FRACTION = 1e-3
"""``contact`` floor: share of a part's mass in its planar "slider" body."""


def is_convex(polygon: np.ndarray, tol: float = 1e-9) -> bool:
    """True when the counter-clockwise polygon has no reflex vertex."""
    d1 = np.roll(polygon, -1, axis=0) - polygon
    d2 = np.roll(d1, -1, axis=0)
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    scale = np.max(np.linalg.norm(d1, axis=1)) ** 2
    return bool(np.all(cross >= -tol * scale))


def _ring(poly: Polygon) -> np.ndarray:
    poly = shapely.normalize(poly.simplify(0))
    xy = np.asarray(poly.exterior.coords)[:-1]
    return xy if polygon_area(xy) > 0 else xy[::-1].copy()


def convex_pieces(polygon: np.ndarray) -> list[np.ndarray]:
    """Convex decomposition of a simple polygon (counter-clockwise rings).

    Constrained Delaunay triangles (shapely), then Hertel--Mehlhorn style greedy merging of
    neighbours whose union stays convex. A convex polygon is returned as is.
    """
    polygon = np.asarray(polygon, dtype=float)
    if is_convex(polygon):
        return [polygon]
    tris = shapely.constrained_delaunay_triangles(Polygon(polygon))
    pieces = [g for g in tris.geoms if g.area > 0]
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                a, b = pieces[i], pieces[j]
                if a.intersection(b).length <= 0:  # must share an edge, not just a vertex
                    continue
                u = a.union(b)
                if u.geom_type == "Polygon" and abs(u.convex_hull.area - u.area) <= 1e-9 * u.area:
                    pieces[i] = u
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    whole = Polygon(polygon)
    grown = [_maximal(p, whole) for p in pieces]
    kept = [g for i, g in enumerate(grown)  # a piece inside another grown piece adds nothing
            if not any(j != i and h.buffer(1e-9 * math.sqrt(whole.area)).covers(g)
                       and (h.area > g.area or j < i) for j, h in enumerate(grown))]
    return [_ring(p) for p in kept]


def _maximal(piece, whole):
    """``piece`` grown into the polygon ``whole`` as far as it stays convex: the polygon cut by
    the half-planes of the piece's edges that lie on the polygon's boundary (its internal cuts
    dropped). Pieces then overlap instead of meeting along internal faces, which a contact
    engine would otherwise see as real faces: a cut ending at a reflex corner gives a part's
    corner there a contact normal along the cut, which no face of the real polygon has. The
    piece itself when the grown one is not convex."""
    ring = np.asarray(piece.exterior.coords)[:-1]
    if not shapely.is_ccw(piece.exterior):
        ring = ring[::-1]
    tol = 1e-9 * math.sqrt(whole.area)
    edge = whole.boundary
    lo, hi = np.asarray(whole.bounds[:2]), np.asarray(whole.bounds[2:])
    span = float(np.max(hi - lo)) * 4 + 1.0
    cut = shapely.box(*(lo - span), *(hi + span))
    for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        pts = shapely.points([a, b, (a + b) / 2])
        if np.all(shapely.distance(edge, pts) <= tol):  # an edge on the polygon's boundary
            d = (b - a) / np.linalg.norm(b - a)
            n = np.array([-d[1], d[0]])  # inward normal of a counter-clockwise ring
            far = span * 4
            cut = cut.intersection(Polygon([a - far * d, b + far * d, b + far * d + far * n,
                                            a - far * d + far * n]))
    out = whole.intersection(cut)
    if (out.geom_type == "Polygon" and out.area >= piece.area
            and abs(out.convex_hull.area - out.area) <= 1e-9 * out.area):
        return shapely.simplify(out, 0.0)
    return piece


def _rectangle(piece: np.ndarray, tol: float = 1e-9):
    """(centre, half sizes, angle) when ``piece`` is a rectangle, else None."""
    if len(piece) != 4:
        return None
    e = np.roll(piece, -1, axis=0) - piece
    lengths = np.linalg.norm(e, axis=1)
    dots = np.abs(np.sum(e * np.roll(e, -1, axis=0), axis=1))
    if np.any(dots > tol * lengths.max() ** 2):
        return None
    return piece.mean(axis=0), lengths[:2] / 2, math.atan2(e[0, 1], e[0, 0])


def _area_moments(poly: np.ndarray, about: np.ndarray) -> tuple[float, float, float, float]:
    """Area A and second moments (int x^2, int y^2, int xy) dA about ``about`` (shoelace)."""
    p = poly - about
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    c = x * yn - xn * y
    a = c.sum() / 2
    ixx = (c * (x * x + x * xn + xn * xn)).sum() / 12
    iyy = (c * (y * y + y * yn + yn * yn)).sum() / 12
    ixy = (c * (x * yn + 2 * x * y + 2 * xn * yn + xn * y)).sum() / 24
    return a, ixx, iyy, ixy


@dataclass(frozen=True, eq=False)
class SimModel:
    """A compiled MuJoCo model of an assembly and the indices to read it."""

    model: mujoco.MjModel
    xml: str
    assembly: Assembly
    config: SimConfig
    length_scale: float
    """Metres per scenario length unit."""
    mass_scale: float
    size: float
    """Assembly size in metres."""
    thickness: float
    part_qpos: np.ndarray
    """(n,) qpos address of each part's x joint (y, theta follow)."""
    part_dof: np.ndarray
    pusher_qpos: np.ndarray
    """(3,) qpos addresses of the pusher's x, y, theta joints."""
    pusher_dof: np.ndarray
    geom_owner: np.ndarray
    """(ngeom,) part index of each geom, PUSHER for the pusher, -2 for the floor."""
    polygons_si: tuple[np.ndarray, ...]
    pressure: PressureDistribution | None
    """``coulomb`` floor: the support points (scenario units); None for ``contact``."""
    friction: SupportFriction | None
    """``coulomb`` floor: the engine-side support friction (its ``eps`` set for the push speed)."""

    @property
    def push_speed(self) -> float:
        """Speed of the fastest assembly point during a push (m/s)."""
        return self.config.speed_ratio * self.size


def _fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def _pair_mu(assembly: Assembly, a: int, b: int, default: float) -> float:
    mus = [c.mu for c in assembly.contacts if {c.part, c.other} == {a, b}]
    return max(mus) if mus else default


def build_model(assembly: Assembly, units: dict | None = None,
                config: SimConfig = DEFAULT_CONFIG) -> SimModel:
    """Compile the MuJoCo model of ``assembly`` (units: ``{'length': 'mm', 'mass': 'kg'}``)."""
    ls, ms = engine_scales(assembly, units)
    size = assembly_size(assembly) * ls
    h = config.thickness_ratio * size
    polys = tuple(np.asarray(p.polygon) * ls for p in assembly.parts)
    pusher_poly = np.asarray(assembly.pusher.polygon) * ls
    contact_mus = [c.mu for c in assembly.contacts]
    default_mu = max(contact_mus) if contact_mus else 0.0
    margin = config.contact_margin_ratio * size
    coulomb = config.floor == "coulomb"

    meshes: list[str] = []
    names: dict[str, list[str]] = {}

    def geoms(owner: str, poly: np.ndarray, z0: float, z1: float, extra: str) -> str:
        out = []
        names[owner] = []
        for k, piece in enumerate(convex_pieces(poly)):
            name = f"{owner}_g{k}"
            names[owner].append(name)
            zc, hz = (z0 + z1) / 2, (z1 - z0) / 2
            rect = _rectangle(piece)
            if rect is not None:
                c, half, ang = rect
                out.append(f'<geom name="{name}" type="box" size="{_fmt([*half, hz])}" '
                           f'pos="{_fmt([*c, zc])}" euler="0 0 {ang:.12g}" {extra}/>')
            else:
                c = piece.mean(axis=0)
                v = piece - c
                verts = np.vstack([np.c_[v, np.full(len(v), -hz)], np.c_[v, np.full(len(v), hz)]])
                meshes.append(f'<mesh name="{name}_m" vertex="{_fmt(verts)}"/>')
                out.append(f'<geom name="{name}" type="mesh" mesh="{name}_m" '
                           f'pos="{_fmt([*c, zc])}" {extra}/>')
        return "\n      ".join(out)

    pressure = (pressure_distribution(assembly, config.support, seed=config.support_seed,
                                      cells=config.support_grid, on=config.support_on)
                if coulomb else None)
    bodies, actuators = [], []
    floor_mu: list[float] = []
    total_mass = 0.0
    for i, (part, poly) in enumerate(zip(assembly.parts, polys, strict=True)):
        m = part.mass * ms
        total_mass += m
        cm = np.asarray(part.cm) * ls
        a, jx, jy, jxy = _area_moments(poly, cm)
        ixx, iyy = m * jy / a + m * h * h / 12, m * jx / a + m * h * h / 12
        izz, ixy = m * (jx + jy) / a, -m * jxy / a
        tensor = np.array([ixx, iyy, izz, ixy, 0, 0])
        g = geoms(f"part{i}", poly, -h / 2, h / 2,
                  'contype="0" conaffinity="0" rgba="0.3 0.5 0.8 1"')
        joints = (f'      <joint name="part{i}_x" type="slide" axis="1 0 0"/>\n'
                  f'      <joint name="part{i}_y" type="slide" axis="0 1 0"/>\n'
                  f'      <joint name="part{i}_theta" type="hinge" axis="0 0 1"/>\n')
        if coulomb:
            sites = []
            for k, q in enumerate(pressure.points[i] * ls):
                s = f"sup{i}_{k}"
                sites.append(f'<site name="{s}" pos="{_fmt([*q, -h / 2])}" size="{0.01 * h:.6g}"/>')
                for axis in ("1 0 0 0 0 0", "0 1 0 0 0 0"):
                    actuators.append(f'<general site="{s}" gear="{axis}" gaintype="affine" '
                                     'gainprm="0 0 -1" biastype="none" ctrllimited="false" '
                                     'forcelimited="false"/>')
            bodies.append(
                f'<body name="part{i}" pos="0 0 {h / 2:.9g}">\n{joints}'
                f'      <inertial pos="{_fmt([*cm, 0])}" mass="{m:.9g}" '
                f'fullinertia="{_fmt(tensor)}"/>\n      {g}\n      '
                + "\n      ".join(sites) + '\n    </body>')
            continue
        gf = geoms(f"foot{i}", poly, -h / 2, h / 2,
                   'contype="0" conaffinity="0" rgba="0.3 0.5 0.8 0.2"')
        e = SLIDER_MASS_FRACTION
        floor_mu.append(part.mu_support / (1 - e))  # the slider's weight rests on its joints
        pivot = _fmt([*cm, -h / 2])  # tilt axes on the floor under the CM
        bodies.append(
            f'<body name="part{i}" pos="0 0 {h / 2:.9g}">\n{joints}'
            f'      <inertial pos="{_fmt([*cm, 0])}" mass="{e * m:.9g}" '
            f'fullinertia="{_fmt(e * tensor)}"/>\n'
            f'      {g}\n'
            f'      <body name="foot{i}">\n'
            f'        <joint name="foot{i}_z" type="slide" axis="0 0 1"/>\n'
            f'        <joint name="foot{i}_rx" type="hinge" axis="1 0 0" pos="{pivot}"/>\n'
            f'        <joint name="foot{i}_ry" type="hinge" axis="0 1 0" pos="{pivot}"/>\n'
            f'        <inertial pos="{_fmt([*cm, 0])}" mass="{(1 - e) * m:.9g}" '
            f'fullinertia="{_fmt((1 - e) * tensor)}"/>\n'
            f'        {gf}\n      </body>\n    </body>')
    pm = config.pusher_mass_ratio * total_mass
    pg = geoms("pusher", pusher_poly, 0.1 * h, 1.3 * h,
               'contype="0" conaffinity="0" rgba="0.8 0.4 0.2 1"')
    pusher = (
        f'<body name="pusher" pos="0 0 0">\n'
        f'      <joint name="pusher_x" type="slide" axis="1 0 0"/>\n'
        f'      <joint name="pusher_y" type="slide" axis="0 1 0"/>\n'
        f'      <joint name="pusher_theta" type="hinge" axis="0 0 1"/>\n'
        f'      <inertial pos="0 0 {0.7 * h:.9g}" mass="{pm:.9g}" '
        f'diaginertia="{_fmt([pm * size**2] * 3)}"/>\n      {pg}\n    </body>')

    solref = f'solref="{config.timeconst:.9g} {config.dampratio:.9g}"'
    solimp = f'solimp="{_fmt(config.solimp)}"'

    def pair(g1: str, g2: str, mu: float) -> str:
        if mu > 0:
            fr = f'condim="3" friction="{_fmt([mu, mu, 1e-4, 1e-4, 1e-4])}"'
        else:
            fr = 'condim="1"'
        if mu > 0 and config.friction_solref is not None:
            fr += f' solreffriction="{_fmt(config.friction_solref)}"'
        return (f'<pair geom1="{g1}" geom2="{g2}" {fr} {solref} {solimp} '
                f'margin="{margin:.9g}"/>')

    pairs = []
    n = assembly.n_parts
    for i in range(n):
        if not coulomb:
            pairs += [pair("floor", g, floor_mu[i]) for g in names[f"foot{i}"]]
        mu_p = (config.mu_override if config.mu_override is not None
                else _pair_mu(assembly, i, PUSHER, default_mu))
        pairs += [pair(gp, g, mu_p) for gp in names["pusher"] for g in names[f"part{i}"]]
        for j in range(i + 1, n):
            mu_ij = (config.mu_override if config.mu_override is not None
                     else _pair_mu(assembly, i, j, default_mu))
            pairs += [pair(g1, g2, mu_ij) for g1 in names[f"part{i}"] for g2 in names[f"part{j}"]]

    nl = "\n    "
    floor_geom = ('<geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="0"/>'
                  if not coulomb else "")
    integrator = "implicit" if coulomb else "implicitfast"
    noslip = 0 if coulomb else 10
    xml = f"""<mujoco model="stable_transport">
  <compiler angle="radian"/>
  <option timestep="{config.timestep:.9g}" gravity="0 0 {-GRAVITY_SI}" integrator="{integrator}"
          cone="{config.cone}" impratio="{config.impratio:.9g}" solver="Newton"
          iterations="{config.iterations}" tolerance="{config.tolerance:.3g}"
          noslip_iterations="{noslip}"/>
  <asset>
    {nl.join(meshes)}
  </asset>
  <worldbody>
    {floor_geom}
    {pusher}
    {nl.join(bodies)}
  </worldbody>
  <contact>
    {nl.join(pairs)}
  </contact>
  <actuator>
    {nl.join(actuators)}
  </actuator>
</mujoco>
"""
    model = mujoco.MjModel.from_xml_string(xml)
    part_qpos = np.array([model.jnt_qposadr[model.joint(f"part{i}_x").id] for i in range(n)])
    part_dof = np.array([model.jnt_dofadr[model.joint(f"part{i}_x").id] for i in range(n)])
    pj = [model.joint(f"pusher_{a}").id for a in ("x", "y", "theta")]
    owner = np.full(model.ngeom, -2, dtype=int)
    for g in names["pusher"]:
        owner[model.geom(g).id] = PUSHER
    for i in range(n):
        for g in names[f"part{i}"] + names.get(f"foot{i}", []):
            owner[model.geom(g).id] = i
    friction = None
    if coulomb:
        idx = np.concatenate([np.full(len(p), i) for i, p in enumerate(pressure.points)])
        q = np.vstack(pressure.points) * ls
        fk = np.concatenate([p.mu_support * p.mass * ms * GRAVITY_SI * w
                             for p, w in zip(assembly.parts, pressure.weights, strict=True)])
        eps = config.regularization_ratio * config.speed_ratio * size
        friction = SupportFriction(part=idx, q=q, f=fk, eps=eps)
    return SimModel(model=model, xml=xml, assembly=assembly, config=config, length_scale=ls,
                    mass_scale=ms, size=size, thickness=h, part_qpos=part_qpos, part_dof=part_dof,
                    pusher_qpos=model.jnt_qposadr[pj], pusher_dof=model.jnt_dofadr[pj],
                    geom_owner=owner, polygons_si=polys, pressure=pressure, friction=friction)

