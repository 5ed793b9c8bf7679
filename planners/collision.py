"""Collision checking of the moving assembly (pusher and parts) on the floor (shapely 2).

A pose is free when every body (pusher and parts, moved rigidly) lies inside the workspace
rectangle and off every obstacle. Swept motions do not tunnel: if no point of the bodies moves
more than ``2 * buffer`` between two checked poses (sub-steps bounded with
:func:`stable_transport.planners.kinematics.max_point_speed`), every intermediate point lies within
``buffer``
of its position at one of the two poses (the arc it travels is at most ``2 * buffer`` long).
So poses are checked against obstacles grown by ``buffer`` and a workspace shrunk by ``buffer``
(Minkowski sums: the same as growing the bodies), which makes checking poses at that spacing
conservative for the whole motion. The planner's checks (:meth:`World.motion_free`,
:meth:`World.pose_free`) run compiled scalar kernels (:mod:`stable_transport.planners.fastgeom`) on
the same grown
polygons; the shapely versions (:meth:`World.poses_free`, :meth:`World.motion_free_shapely`:
one prepared geometry, all moved polygons in one ``shapely.intersects`` call) are the reference
the kernels are tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import shapely

from stable_transport import se2
from stable_transport.model import Assembly

from . import fastgeom
from .kinematics import max_point_speed, se2_exp


def assembly_bodies(assembly: Assembly) -> tuple[np.ndarray, ...]:
    """The pusher's and the parts' polygons in the assembly frame."""
    return (np.asarray(assembly.pusher.polygon),) + tuple(np.asarray(p.polygon)
                                                        for p in assembly.parts)


TILE = 1.0
"""The kernels' copy of a large obstacle is cut into tiles of this many assembly radii (their
union is the obstacle, so every answer stays the same; the kernels' bounding-box test then
skips most edges: a maze drawn as one polygon of 150 vertices was checked edge by edge). With
the kernels' grid (:func:`.fastgeom.pack_world`) a query meets only the tiles near it, so
small tiles cost nothing: 1 radius instead of 4 made the intel-lab lattice search of a random
query 3.1-3.6 times as fast (2.32-2.68 s to 0.64-0.87 s, the same 15,614 nodes)."""
MIN_SPLIT_VERTICES = 16


def _pieces(poly, tile: float) -> list:
    """``poly`` cut by a grid of squares of side ``tile`` (the pieces cover it exactly; a piece's
    hole, if any, the kernels fill: only more conservative)."""
    x0, y0, x1, y1 = poly.bounds
    n_v = len(poly.exterior.coords) + sum(len(i.coords) for i in poly.interiors)
    if n_v <= MIN_SPLIT_VERTICES or max(x1 - x0, y1 - y0) <= tile:
        return [poly]
    out = []
    for i in range(int(math.ceil((x1 - x0) / tile))):
        for j in range(int(math.ceil((y1 - y0) / tile))):
            cell = shapely.box(x0 + i * tile, y0 + j * tile, x0 + (i + 1) * tile,
                               y0 + (j + 1) * tile)
            part = poly.intersection(cell)
            if part.is_empty:
                continue
            for q in getattr(part, "geoms", [part]):
                if isinstance(q, shapely.Polygon) and q.area > 0:
                    out.append(q)
    return out or [poly]


@dataclass(frozen=True)
class World:
    """Workspace rectangle ``[[xmin, ymin], [xmax, ymax]]``, obstacles and the moving bodies.

    ``buffer`` is the clearance added around obstacles and inside the workspace walls; motions
    are checked at sub-steps of at most ``2 * buffer`` point displacement (module docstring).
    """

    workspace: np.ndarray
    obstacles: tuple[np.ndarray, ...]
    bodies: tuple[np.ndarray, ...]
    buffer: float
    _grown: object = field(init=False, repr=False, compare=False)
    _radius: float = field(init=False, repr=False, compare=False)
    _outline: tuple = field(init=False, repr=False, compare=False)
    _inner: tuple = field(init=False, repr=False, compare=False)
    _no_obstacles: bool = field(init=False, repr=False, compare=False)
    _raw: object = field(init=False, repr=False, compare=False)
    _packed: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        ws = np.asarray(self.workspace, dtype=float)
        object.__setattr__(self, "workspace", ws)
        polys = [shapely.Polygon(o) for o in self.obstacles]
        # a buffer polygon's vertices sit on the circle; dividing by cos(pi / (4 quad_segs))
        # puts its edges outside it, so the grown obstacle holds every point within `buffer`
        out = self.buffer / math.cos(math.pi / 16)
        grown_each = [p.buffer(out, quad_segs=4) for p in polys]
        grown = shapely.union_all(grown_each) if polys else shapely.Polygon()
        shapely.prepare(grown)
        object.__setattr__(self, "_grown", grown)
        r = max(float(np.max(np.linalg.norm(b, axis=1))) for b in self.bodies)
        object.__setattr__(self, "_radius", r)
        # one outline for all bodies when they form a single polygon (they touch in contacts)
        union = shapely.union_all([shapely.Polygon(b) for b in self.bodies])
        if isinstance(union, shapely.Polygon) and not union.interiors:
            outline = (np.asarray(union.exterior.coords)[:-1],)
        else:
            outline = tuple(np.asarray(b, dtype=float) for b in self.bodies)
        object.__setattr__(self, "_outline", outline)
        object.__setattr__(self, "_inner", (tuple(ws[0] + self.buffer), tuple(ws[1] - self.buffer)))
        object.__setattr__(self, "_no_obstacles", bool(grown.is_empty))
        raw = shapely.union_all(polys) if polys else shapely.Polygon()
        shapely.prepare(raw)
        object.__setattr__(self, "_raw", raw)
        # the kernels' copy: each grown obstacle's exterior (a hole, if any, is filled)
        pieces = [q for gp in grown_each if not gp.is_empty for q in _pieces(gp, TILE * r)]
        packed = fastgeom.pack_world(outline, [np.asarray(q.exterior.coords)[:-1]
                                               for q in pieces],
                                     self._inner[0], self._inner[1], r)
        object.__setattr__(self, "_packed", packed)

    @property
    def grown(self):
        """The obstacles grown by ``buffer`` (one prepared shapely geometry)."""
        return self._grown

    @property
    def inner(self) -> np.ndarray:
        """The workspace shrunk by ``buffer``: ``[[xmin, ymin], [xmax, ymax]]``."""
        return np.array(self._inner, float)

    @property
    def radius(self) -> float:
        """Largest distance of a body vertex from the assembly frame's origin."""
        return self._radius

    def poses_free(self, poses) -> np.ndarray:
        """True where the (grown) check passes at each pose (N, 3) -> (N,)."""
        p = np.atleast_2d(np.asarray(poses, dtype=float))
        lo, hi = self.workspace[0] + self.buffer, self.workspace[1] - self.buffer
        ok = np.ones(len(p), bool)
        for body in self._outline:
            pts = se2.apply(p, body)
            ok &= np.all((pts >= lo) & (pts <= hi), axis=(1, 2))
            if not self._grown.is_empty and ok.any():
                idx = np.flatnonzero(ok)
                hit = shapely.intersects(self._grown, shapely.polygons(pts[idx]))
                ok[idx[hit]] = False
        return ok

    @property
    def packed(self) -> np.ndarray:
        """The geometry array of the compiled kernels
        (:func:`stable_transport.planners.fastgeom.pack_world`)."""
        return self._packed

    def pose_free(self, x: float, y: float, theta: float) -> bool:
        """One pose (compiled kernel; the same test as :meth:`poses_free`)."""
        return not fastgeom.pose_hits(self._packed, float(x), float(y), float(theta))

    def substep(self, twist) -> float:
        """Longest time step keeping every body point's displacement within ``2 * buffer``."""
        speed = float(max_point_speed(twist, self.radius)[0])
        return math.inf if speed == 0 else 2 * self.buffer / speed

    def motion_free(self, pose, twist, duration: float) -> bool:
        """The whole motion from ``pose`` under ``twist`` for ``duration`` is free (compiled
        kernel :func:`stable_transport.planners.fastgeom.motion_free`; the same test as
        :meth:`motion_free_shapely`)."""
        return bool(fastgeom.motion_free(self._packed, 2 * self.buffer, float(pose[0]),
                                         float(pose[1]), float(pose[2]), float(twist[0]),
                                         float(twist[1]), float(twist[2]), float(duration)))

    def motion_free_shapely(self, pose, twist, duration: float) -> bool:
        """The reference (shapely) version of :meth:`motion_free`.

        Fast path: every body point stays within ``radius + |v| duration`` of the start
        position of the frame origin (the origin moves at speed ``|v|``); when that disk is
        clear of the walls and the grown obstacles, the motion is free without sub-steps.
        """
        x, y = float(pose[0]), float(pose[1])
        reach = self._radius + math.hypot(float(twist[0]), float(twist[1])) * duration
        lo, hi = self._inner
        if (x - reach >= lo[0] and x + reach <= hi[0] and y - reach >= lo[1]
                and y + reach <= hi[1]) and (
                self._no_obstacles or not shapely.dwithin(self._grown, shapely.Point(x, y),
                                                          reach)):
            return True
        n = max(1, math.ceil(duration / self.substep(twist)))
        ts = np.linspace(0.0, duration, n + 1)
        return bool(np.all(self.poses_free(se2_exp(pose, twist, ts[1:]))))

    def motion_clear(self, pose, twist, duration: float, resolution: float = 0.1) -> bool:
        """The whole motion misses the true (ungrown) obstacles and walls: sampled so that no
        body point moves more than ``delta = resolution * buffer`` between samples, each
        sampled footprint keeping a clearance above ``delta / 2`` (so every point of the
        motion, within ``delta / 2`` of a sample, is clear). The path's final re-check."""
        delta = resolution * self.buffer
        speed = float(max_point_speed(twist, self.radius)[0])
        n = max(1, math.ceil(duration * speed / delta)) if speed > 0 else 1
        poses = se2_exp(pose, twist, np.linspace(0.0, duration, n + 1))
        lo, hi = self.workspace[0] + delta / 2, self.workspace[1] - delta / 2
        for body in self._outline:
            pts = se2.apply(poses, body)
            if not np.all((pts > lo) & (pts < hi)):
                return False
            if not self._raw.is_empty and np.any(
                    shapely.dwithin(self._raw, shapely.polygons(pts), delta / 2)):
                return False
        return True
