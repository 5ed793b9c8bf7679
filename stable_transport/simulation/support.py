"""Support friction as the paper models it (Section II): Coulomb friction over a pressure
distribution whose centre is the part's CM, applied each engine step from the part's velocity.

A part's support is a set of points q_k (in the part's body frame, which is the assembly frame
at the nominal placement) with weights w_k >= 0, sum w_k = 1, sum w_k q_k = CM. At engine time
the point moves at ``v_k = (vx - w (R q_k)_y, vy + w (R q_k)_x)`` and the plane pushes back with
the smooth Coulomb force

    f_k = - mu_s m g w_k v_k / sqrt(|v_k|^2 + eps^2),

``eps`` the regularisation speed (``SimConfig.regularization_ratio`` x the push speed).
An explicit force like this is stiff (d f / d v ~ mu_s m g / eps), so each step applies its
linearisation about the velocity v0 at the start of the step (one Newton step of backward Euler):

    f(v) ~ -f_k |v0|^2 v0 / s0^3  -  c_par (u . v) u  -  c_perp (n . v) n,
    s0 = sqrt(|v0|^2 + eps^2),  u = v0 / |v0|,  n = u rotated by 90 degrees,
    c_par = f_k eps^2 / s0^3,  c_perp = f_k / s0.

The constant part goes into ``qfrc_applied``; the two damping terms are two MuJoCo actuators per
support point (site transmission, gear along u and n in the body frame, force ``-ctrl x
velocity``), which MuJoCo's ``implicit`` integrator treats implicitly. So the step is stable for
any eps and time step, a sliding point gets exactly Coulomb's force magnitude and a sticking one
strong damping; and a force can never exceed Coulomb's by the lag of a frozen coefficient (with
``c = f_k / s0`` alone, a block at rest held the pusher off for 40 ms: 0.2 mm of penetration).

Pressure distributions (all inside the part's polygon, centre at its CM, so all admissible for
Section IV's bounds, which assume only a support within r of the CM):

* ``uniform``: area-weighted cells of a grid over the polygon (centre = area centroid; tilted
  linearly when the scenario's CM is elsewhere);
* ``dipod``: two feet, mg/2 each, on a line through the CM at a seeded random angle, as far out
  as the polygon allows (Section IV's dipods);
* ``tripod``: three feet, mg/3 each, an equilateral triangle about the CM at a seeded angle;
* ``random``: seeded random weights on the uniform grid, moved to the nearest (L1) weights with
  the centre at the CM (an LP).

``SimConfig.support_on = "model"`` places all of them on the area each part's support model
certifies instead (the disk of radius r about the CM for ``paper``, the footprint's polygon for
``footprint``): ``benchmarks/sim_agreement.py --support random`` tests each model's labels on
its own set of admissible distributions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, Polygon

from ..model import Assembly, Part
from .config import SUPPORT_ON, SUPPORTS


@dataclass(frozen=True)
class PressureDistribution:
    """Per part: support points (K_i, 2) in scenario units (assembly frame) and weights (K_i,)
    summing to 1 with their centre at the part's CM."""

    kind: str
    points: tuple[np.ndarray, ...]
    weights: tuple[np.ndarray, ...]

    def centres(self) -> np.ndarray:
        """(n, 2) centres of pressure (equal to the CMs)."""
        return np.array([w @ p for p, w in zip(self.points, self.weights, strict=True)])


def _grid(poly: Polygon, cells: int) -> tuple[np.ndarray, np.ndarray]:
    """Centroids and areas of the pieces of a square grid (about cells^2 inside) cut by poly."""
    x0, y0, x1, y1 = poly.bounds
    h = np.sqrt(poly.area) / cells
    nx, ny = max(1, int(np.ceil((x1 - x0) / h))), max(1, int(np.ceil((y1 - y0) / h)))
    xs, ys = np.linspace(x0, x1, nx + 1), np.linspace(y0, y1, ny + 1)
    boxes = [shapely.box(xs[i], ys[j], xs[i + 1], ys[j + 1]) for i in range(nx) for j in range(ny)]
    pieces = shapely.intersection(np.array(boxes, dtype=object), poly)
    area = shapely.area(pieces)
    keep = area > 1e-12 * poly.area
    cent = shapely.centroid(pieces[keep])
    return np.column_stack([shapely.get_x(cent), shapely.get_y(cent)]), area[keep]


def _recentre(points: np.ndarray, weights: np.ndarray, cm: np.ndarray) -> np.ndarray:
    """Nearest (L1) weights >= 0 summing to 1 with centre ``cm`` (HiGHS via scipy)."""
    from scipy.optimize import linprog

    K = len(weights)
    # variables w (K), t (K): min sum t, t >= |w - w0|
    eye = np.eye(K)
    a_ub = np.block([[eye, -eye], [-eye, -eye]])
    b_ub = np.concatenate([weights, -weights])
    a_eq = np.block([[np.ones((1, K)), np.zeros((1, K))],
                     [(points - cm).T, np.zeros((2, K))]])
    b_eq = np.array([1.0, 0.0, 0.0])
    res = linprog(np.concatenate([np.zeros(K), np.ones(K)]), A_ub=a_ub, b_ub=b_ub, A_eq=a_eq,
                  b_eq=b_eq, bounds=[(0, None)] * (2 * K), method="highs")
    if res.status != 0:
        raise ValueError("no pressure distribution over the part has its centre at the CM")
    w = np.maximum(res.x[:K], 0.0)
    return w / w.sum()


def _area(part: Part, on: str = "part") -> Polygon:
    """Where a part's pressure may be. ``on="part"`` (default): its ``support_area`` polygon
    (e.g. a crate's feet) when it has one, else the part's polygon (also for ``support_area:
    disk``: pressure is only under the part). ``on="model"``: the area the part's support model
    certifies its labels for, so a random distribution explores exactly that set: the disk of
    radius ``support_radius`` about the CM for ``paper`` (Section IV) and for ``footprint``
    with ``support_area: disk``, else the footprint's polygon (its ``support_area`` or the
    part). The disk is a 64-gon inscribed in the circle (every point within r)."""
    area = part.support_area
    if on == "model" and (part.support_model == "paper" or
                          (isinstance(area, str) and area == "disk")):
        return Point(*part.cm).buffer(part.support_radius, quad_segs=16)
    return Polygon(area if isinstance(area, np.ndarray) else part.polygon)


def _uniform(part: Part, cells: int, on: str = "part") -> tuple[np.ndarray, np.ndarray]:
    poly = _area(part, on)
    pts, area = _grid(poly, cells)
    w = area / area.sum()
    cm = np.asarray(part.cm)
    if np.linalg.norm(w @ pts - cm) > 1e-9 * np.sqrt(poly.area):
        w = _recentre(pts, w, cm)
    return pts, w


def _reach(poly: Polygon, cm: np.ndarray, dirs: np.ndarray) -> float:
    """Largest s with cm + s d inside poly (closed) for every unit d of dirs (bisection)."""
    lo, hi = 0.0, float(np.sqrt(poly.area) + poly.length)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if all(poly.covers(Point(*(cm + mid * d))) for d in dirs):
            lo = mid
        else:
            hi = mid
    return lo * (1 - 1e-9)


def _feet(part: Part, k: int, angle: float, on: str = "part") -> tuple[np.ndarray, np.ndarray]:
    """k feet of equal weight at angles angle + 2 pi j / k about the CM, as far out as fits."""
    cm = np.asarray(part.cm)
    a = angle + 2 * np.pi * np.arange(k) / k
    dirs = np.column_stack([np.cos(a), np.sin(a)])
    s = _reach(_area(part, on), cm, dirs)
    return cm + s * dirs, np.full(k, 1.0 / k)


def pressure_distribution(assembly: Assembly, kind: str = "uniform", *, seed: int = 0,
                          cells: int = 6, on: str = "part") -> PressureDistribution:
    """The support points and weights of every part (module docstring); seeded. ``on``:
    ``"part"`` (pressure under the part or its ``support_area``) or ``"model"`` (the area
    each part's support model certifies: the disk of radius r for ``paper``), see ``_area``."""
    if kind not in SUPPORTS:
        raise ValueError(f"support must be one of {', '.join(SUPPORTS)}, got {kind!r}")
    if on not in SUPPORT_ON:
        raise ValueError(f"support area must be one of {', '.join(SUPPORT_ON)}, got {on!r}")
    rng = np.random.default_rng(seed)
    pts, wts = [], []
    for part in assembly.parts:
        if kind == "uniform":
            p, w = _uniform(part, cells, on)
        elif kind in ("dipod", "tripod"):
            p, w = _feet(part, 2 if kind == "dipod" else 3, float(rng.uniform(0, 2 * np.pi)),
                         on)
        else:
            p, w0 = _uniform(part, cells, on)
            w = _recentre(p, rng.dirichlet(np.ones(len(w0))), np.asarray(part.cm))
            keep = w > 1e-12
            p, w = p[keep], w[keep] / w[keep].sum()
        pts.append(np.asarray(p, dtype=float))
        wts.append(np.asarray(w, dtype=float))
    return PressureDistribution(kind=kind, points=tuple(pts), weights=tuple(wts))


@dataclass(frozen=True)
class SupportFriction:
    """Engine-side support friction of all parts (SI units): flattened over support points.

    ``part`` (K,) owning part, ``q`` (K, 2) points in the body frame (m), ``f`` (K,) Coulomb
    magnitudes mu_s m g w_k (N), ``eps`` the regularisation speed (m/s).
    """

    part: np.ndarray
    q: np.ndarray
    f: np.ndarray
    eps: float

    def point_velocities(self, poses: np.ndarray, vels: np.ndarray) -> np.ndarray:
        """World velocities (K, 2) of the support points for part poses and joint velocities
        (n, 3) (x, y, theta; x', y', theta')."""
        th = poses[self.part, 2]
        c, s = np.cos(th), np.sin(th)
        rx = c * self.q[:, 0] - s * self.q[:, 1]
        ry = s * self.q[:, 0] + c * self.q[:, 1]
        v = vels[self.part]
        return np.column_stack([v[:, 0] - v[:, 2] * ry, v[:, 1] + v[:, 2] * rx])

    def linearized(self, poses: np.ndarray, vels: np.ndarray):
        """The step's linearisation (module docstring): ``c_par``, ``c_perp`` (K,), the unit
        slip direction ``u`` in each body frame (K, 2), and the constant point forces (K, 2) in
        world axes."""
        v = self.point_velocities(poses, vels)
        sp2 = np.einsum("ij,ij->i", v, v)
        s = np.sqrt(sp2 + self.eps ** 2)
        speed = np.sqrt(sp2)
        u = np.where(speed[:, None] > 0, v / np.where(speed > 0, speed, 1.0)[:, None],
                     np.array([1.0, 0.0]))
        th = poses[self.part, 2]
        c, sn = np.cos(th), np.sin(th)
        u_body = np.column_stack([c * u[:, 0] + sn * u[:, 1], -sn * u[:, 0] + c * u[:, 1]])
        c_par = self.f * self.eps ** 2 / s ** 3
        c_perp = self.f / s
        f0 = -(self.f * sp2 / s ** 3)[:, None] * v
        return c_par, c_perp, u_body, f0

    def joint_forces(self, poses: np.ndarray, point_forces: np.ndarray, n: int) -> np.ndarray:
        """Planar joint forces (fx, fy, torque about the body origin) of point forces (K, 2)
        in world axes, summed per part: (n, 3)."""
        th = poses[self.part, 2]
        cs, sn = np.cos(th), np.sin(th)
        rx = cs * self.q[:, 0] - sn * self.q[:, 1]
        ry = sn * self.q[:, 0] + cs * self.q[:, 1]
        fk = point_forces
        out = np.zeros((n, 3))
        np.add.at(out, self.part, np.column_stack([fk[:, 0], fk[:, 1],
                                                   rx * fk[:, 1] - ry * fk[:, 0]]))
        return out

    def wrenches(self, poses: np.ndarray, vels: np.ndarray, n: int) -> np.ndarray:
        """Smooth Coulomb wrench (fx, fy, torque about the body origin) the plane applies to
        each part, (n, 3), world axes (for checks and reports)."""
        v = self.point_velocities(poses, vels)
        c = self.f / np.sqrt(np.einsum("ij,ij->i", v, v) + self.eps ** 2)
        return self.joint_forces(poses, -c[:, None] * v, n)
