"""Exact steering between two poses with certified twists (closed-form words, issue 8).

A word is a short sequence of constant twists of the certified control set that carries the
assembly frame exactly from one pose to another; :class:`Steering` solves every word of these
families in one batched numpy evaluation, ranks them by duration and returns the fastest one
whose every segment passes the swept collision check:

- **turn - push - turn** (``A S B``): turn about the COR of a turning twist ``A``, translate along
  a translation ``S`` of the cone, turn about the COR of ``B`` (Dubins' LSL/LSR/RSL/RSR with
  any certified turning centres and any translation direction of the stable arc, not only
  straight ahead); the push length and both turn angles follow in closed form
  (:func:`word_durations`, both roots of its quadratic);
- **push - turn - push** (``S A S'``): two translations along different certified directions
  around one turn; the turn angle is the heading change, the two push lengths solve a 2x2
  linear system (a sideways move without turning twice);
- **one twist**: the constant twist ``log(start^-1 goal)`` when the control set contains it.

:meth:`Steering.into` aims one certified twist at the goal *region* instead of the goal pose
(``log(start^-1 g)`` for end poses ``g`` spread over the position disc and the heading window):
a short manoeuvre whose exact goal no single twist reaches (the twist it needs points just
outside the cone) is often one arc to a pose a little off the goal, inside its tolerances.

Durations are rounded up to the trajectory's time step and each twist slowed by the same
factor (a positive multiple of a certified twist is the same motion, so still P, and within
the speed limits), so the end pose stays exact. Turning twists run at the fastest speed the
limits allow about their COR; pushes at ``speed.linear``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from stable_transport.se2 import sc
from stable_transport.trajectory import pose_error

from .kinematics import se2_exp

TAU = 2 * math.pi
MAX_CHECKS = 24
"""Fastest candidate words collision-checked per steering call."""
INTO_HEADINGS = 21
"""End headings sampled across the goal's angle window by :meth:`Steering.into`."""
INTO_RINGS = (0.0, 0.25, 0.5, 0.75, 0.97)
INTO_SPOKES = 16
"""End positions of :meth:`Steering.into`: rings at these fractions of the position tolerance,
``INTO_SPOKES`` points on each (the centre once)."""
INTO_MARGIN = 1e-6
"""A twist of :meth:`Steering.into` lies this far inside the cone's chart (``contains`` with a
negative tolerance): never on its boundary."""


def _cor(turn) -> np.ndarray:
    vx, vy, w = turn
    return np.array([-vy / w, vx / w])


def _floor(p, q) -> np.ndarray:
    """Floor position of the body point q when the frame is at pose p."""
    c, s = math.cos(p[2]), math.sin(p[2])
    return p[:2] + np.array([c * q[0] - s * q[1], s * q[0] + c * q[1]])


def word_durations(start, goal, turn, push, turn2=None) -> tuple[float, float, float] | None:
    """Exact durations ``(t1, t_push, t2)`` of the word turn-push-turn2, or None.

    Turn 1 keeps its COR ``q1`` fixed on the floor (at ``Q1``), the push translates along the
    body direction u, turn 2 keeps ``q2`` fixed (at its goal position ``Q2g``). With the heading
    ``h`` after turn 1: ``Q2g - Q1 = R(h) ((q2 - q1) + L u)``, so the push length L solves
    ``|(q2 - q1) + L u| = |Q2g - Q1|`` (L >= 0) and h follows from the angles; each turn runs
    forward in its own sense. ``turn2`` defaults to ``turn`` (the same-sense word A S A).
    """
    turn2 = turn if turn2 is None else turn2
    if turn[2] == 0 or turn2[2] == 0:
        return None
    q1, q2 = _cor(turn), _cor(turn2)
    p0, pg = np.asarray(start, float), np.asarray(goal, float)
    D = _floor(pg, q2) - _floor(p0, q1)
    speed = math.hypot(push[0], push[1])
    u = np.array(push[:2]) / speed
    e = q2 - q1
    b = float(e @ u)
    disc = b * b - float(e @ e) + float(D @ D)
    if disc < 0:
        return None
    L = -b + math.sqrt(disc)
    if L < 0:
        return None
    v = e + L * u
    h = math.atan2(D[1], D[0]) - math.atan2(v[1], v[0])  # heading after turn 1
    s1 = 1.0 if turn[2] > 0 else -1.0
    s2 = 1.0 if turn2[2] > 0 else -1.0
    a1 = s1 * ((s1 * (h - p0[2])) % TAU)
    a2 = s2 * ((s2 * (pg[2] - h)) % TAU)
    return a1 / turn[2], L / speed, a2 / turn2[2]


def _rot(th):
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, -s], [s, c]])


def _log(start, goal) -> np.ndarray:
    """The body twist held for unit time that moves ``start`` to ``goal`` (shortest angle)."""
    p0, pg = np.asarray(start, float), np.asarray(goal, float)
    d = _rot(p0[2]).T @ (pg[:2] - p0[:2])
    phi = float((pg[2] - p0[2] + math.pi) % TAU - math.pi)
    a, b = (float(v) for v in sc(phi))
    k = a * a + b * b
    return np.array([(a * d[0] + b * d[1]) / k, (-b * d[0] + a * d[1]) / k, phi])


class Steering:
    """Closed-form words between poses (module docstring).

    ``turns`` (A, 3): turning twists at full speed (COR ``(-vy/w, vx/w)``, both senses);
    ``pushes`` (J, 3): translations at full speed; ``dt``: the time grid; ``motion_free(pose,
    twist, duration)``: the swept collision check; ``contains(twists)``: membership in the
    certified control set (for the one-twist word); ``scale(twists)``: full-speed scaling.

    With ``world`` (a :class:`stable_transport.planners.collision.World`) and ``control_set``
    given, :meth:`steer`
    runs the compiled kernel :func:`stable_transport.planners.fastgeom.steer` (same words, same
    checks, one
    call); otherwise the numpy version below (the reference of the tests).
    """

    def __init__(self, turns, pushes, dt: float, motion_free: Callable | None = None,
                 contains: Callable | None = None, scale: Callable | None = None, *,
                 world=None, control_set=None):
        self.turns = np.atleast_2d(np.asarray(turns, float)).reshape(-1, 3)
        self.pushes = np.atleast_2d(np.asarray(pushes, float)).reshape(-1, 3)
        self.dt = float(dt)
        self.motion_free = motion_free if motion_free is not None else (
            world.motion_free if world is not None else None)
        self.contains, self.scale = contains, scale
        self._kernel = None
        if world is not None and control_set is not None:
            cs = control_set
            # writable C copies: a read-only array (a cached control set is frozen) is another
            # numba type, which would compile a second kernel inside the timed search
            self._kernel = (world.packed, 2 * world.buffer, np.array(self.turns, order="C"),
                            np.array(self.pushes, order="C"),
                            np.array(cs.polygon, dtype=float, order="C"),
                            np.array(cs.basis, dtype=float, order="C"), float(cs.length_scale),
                            bool(cs.reverse and cs.kind == "cone"), float(cs.speed_linear),
                            float(cs.speed_angular))
        w = self.turns[:, 2]
        self._q = np.column_stack([-self.turns[:, 1] / w, self.turns[:, 0] / w])  # (A, 2)
        self._w = w
        sp = np.hypot(self.pushes[:, 0], self.pushes[:, 1])
        self._u = self.pushes[:, :2] / sp[:, None]  # (J, 2)
        self._sp = sp
        self.calls = 0

    def _quantize(self, t):
        """Durations rounded up to the grid (0 for vanishing segments)."""
        return np.where(t > 1e-9, np.ceil(t / self.dt - 1e-9) * self.dt, 0.0)

    def candidates(self, start, goal, max_time: float = math.inf, limit: int = MAX_CHECKS):
        """The ``limit`` fastest solvable words shorter than ``max_time``, fastest first:
        ``[(rounded total, ((twist, exact duration), ...)), ...]``."""
        p0, pg = np.asarray(start, float), np.asarray(goal, float)
        A, J = len(self._w), len(self._sp)
        q, w, u, sp = self._q, self._w, self._u, self._sp
        R0, Rg = _rot(p0[2]), _rot(pg[2])
        fams = []  # (totals (flat), decode(flat index) -> word)
        if A and J:
            # turn - push - turn, indices (root, i, j, k)
            Qs = p0[:2] + q @ R0.T  # (A, 2)
            Qg = pg[:2] + q @ Rg.T
            D = Qg[None, :, :] - Qs[:, None, :]  # (A, A, 2) [i, k]
            e = q[None, :, :] - q[:, None, :]
            b = np.einsum("ikc,jc->ijk", e, u)  # (A, J, A)
            disc = b * b - np.sum(e * e, axis=-1)[:, None, :] + np.sum(D * D, axis=-1)[:, None, :]
            ok = disc >= 0
            sq = np.sqrt(np.where(ok, disc, 0.0))
            L = np.stack([-b + sq, -b - sq])  # (2, A, J, A)
            good = ok[None] & (L >= 0)
            v = e[None, :, None, :, :] + L[..., None] * u[None, None, :, None, :]
            h = np.arctan2(D[..., 1], D[..., 0])[None, :, None, :] - np.arctan2(v[..., 1],
                                                                                 v[..., 0])
            sg = np.sign(w)
            t1 = np.mod(sg[None, :, None, None] * (h - p0[2]), TAU) / np.abs(w)[None, :, None,
                                                                                 None]
            tp = L / sp[None, None, :, None]
            t2 = np.mod(sg[None, None, None, :] * (pg[2] - h), TAU) / np.abs(w)[None, None, None,
                                                                                 :]
            tot = np.where(good, self._quantize(t1) + self._quantize(tp) + self._quantize(t2),
                           np.inf)

            def tpt(n, t1=t1, tp=tp, t2=t2, shape=tot.shape):
                r, i, j, k = np.unravel_index(n, shape)
                return ((self.turns[i], float(t1[r, i, j, k])),
                        (self.pushes[j], float(tp[r, i, j, k])),
                        (self.turns[k], float(t2[r, i, j, k])))

            fams.append((tot.ravel(), tpt))
            # push - turn - push, indices (j1, i, j2)
            tt = np.mod(sg * (pg[2] - p0[2]), TAU) / np.abs(w)  # (A,)
            r_ = (pg[:2] - p0[:2])[None, :] - q @ R0.T + q @ Rg.T  # (A, 2)
            a = u @ R0.T  # (J, 2) floor directions of push 1
            c = u @ Rg.T
            det = a[:, None, 0] * c[None, :, 1] - a[:, None, 1] * c[None, :, 0]  # (J1, J2)
            with np.errstate(divide="ignore", invalid="ignore"):
                L1 = (r_[None, :, None, 0] * c[None, None, :, 1]
                      - r_[None, :, None, 1] * c[None, None, :, 0]) / det[:, None, :]
                L2 = (a[:, None, None, 0] * r_[None, :, None, 1]
                      - a[:, None, None, 1] * r_[None, :, None, 0]) / det[:, None, :]
            good = (np.abs(det) > 1e-9)[:, None, :] & (L1 >= 0) & (L2 >= 0)
            u1 = L1 / sp[:, None, None]
            u2 = L2 / sp[None, None, :]
            with np.errstate(invalid="ignore"):
                tot = np.where(good, self._quantize(np.where(good, u1, 0))
                               + self._quantize(tt)[None, :, None]
                               + self._quantize(np.where(good, u2, 0)), np.inf)

            def ptp(n, u1=u1, u2=u2, tt=tt, shape=tot.shape):
                j1, i, j2 = np.unravel_index(n, shape)
                return ((self.pushes[j1], float(u1[j1, i, j2])), (self.turns[i], float(tt[i])),
                        (self.pushes[j2], float(u2[j1, i, j2])))

            fams.append((tot.ravel(), ptp))
        if self.contains is not None and self.scale is not None:
            xi = _log(p0, pg)
            if np.any(xi != 0) and bool(self.contains(xi[None])[0]):
                full = self.scale(xi[None])[0]
                t = float(np.linalg.norm(xi) / np.linalg.norm(full))
                fams.append((np.array([float(self._quantize(np.array(t)))]),
                             lambda n, full=full, t=t: ((full, t),)))
        if not fams:
            return []
        allt = np.concatenate([f[0] for f in fams])
        idx = np.flatnonzero(allt < max_time)
        if len(idx) > limit:
            idx = idx[np.argpartition(allt[idx], limit - 1)[:limit]]
        idx = idx[np.argsort(allt[idx], kind="stable")]
        offs = np.cumsum([0] + [len(f[0]) for f in fams])
        out = []
        for n in idx:
            f = int(np.searchsorted(offs, n, side="right") - 1)
            out.append((float(allt[n]), fams[f][1](int(n - offs[f]))))
        return out

    def into(self, start, goal, tol_position: float, tol_angle: float, *,
             max_time: float = math.inf, max_checks: int = MAX_CHECKS):
        """The fastest collision-free single certified twist from ``start`` to a pose inside
        the goal region (position within ``tol_position`` of the goal's, heading within
        ``tol_angle``), on the time grid and shorter than ``max_time``: ``((twist, duration),)``
        or None. End poses ``g`` (0.999 of the tolerances at most, so a written trajectory's
        rounding stays inside): ``INTO_HEADINGS`` x the ``INTO_RINGS`` points; the twist held
        for unit time is ``log(start^-1 g)`` (``exp`` of ``(v, a)``: body displacement
        ``[[S, -C], [C, S]] v`` with ``S = sin(a)/a``, ``C = (1 - cos a)/a``), kept when the
        control set holds it ``INTO_MARGIN`` inside; held for ``t = max(|v| / speed_linear,
        |a| / speed_angular)`` rounded up to the grid (slowed to match, so the end is exact)."""
        if self.contains is None or self.scale is None or self.motion_free is None:
            return None
        p0, pg = np.asarray(start, float), np.asarray(goal, float)
        phi = float((pg[2] - p0[2] + math.pi) % TAU - math.pi)
        shrink = 0.999  # a part in a thousand inside, as the backward search's goal seeds
        a = phi + np.linspace(-1.0, 1.0, INTO_HEADINGS) * min(tol_angle, math.pi) * shrink
        rings = [np.zeros((1, 2))] + [  # every other ring turned by half a spoke
            r * np.column_stack([np.cos(q), np.sin(q)])
            for k, r in enumerate(INTO_RINGS) if r > 0
            for q in [2 * math.pi * (np.arange(INTO_SPOKES) + 0.5 * (k % 2)) / INTO_SPOKES]]
        ends = pg[:2] + np.vstack(rings) * tol_position * shrink  # (P, 2)
        d = (ends - p0[:2]) @ _rot(p0[2])  # body-frame displacements (P, 2)
        S, C = sc(a)  # (H,)
        k = (S * S + C * C)[:, None]
        vx = (S[:, None] * d[None, :, 0] + C[:, None] * d[None, :, 1]) / k
        vy = (-C[:, None] * d[None, :, 0] + S[:, None] * d[None, :, 1]) / k
        xi = np.stack([vx, vy, np.broadcast_to(a[:, None], vx.shape)], axis=-1).reshape(-1, 3)
        keep = np.flatnonzero(np.any(np.abs(xi) > 0, axis=1))
        if not len(keep):
            return None
        xi = xi[keep]
        xi = xi[self.contains(xi, tol=0.0)]
        xi = xi[self.contains(xi, tol=-INTO_MARGIN)] if len(xi) else xi
        if not len(xi):
            return None
        full = self.scale(xi)
        t = self._quantize(np.linalg.norm(xi, axis=1) / np.linalg.norm(full, axis=1))
        order = np.argsort(t, kind="stable")
        order = order[(t[order] > 0) & (t[order] < max_time)][:max_checks]
        for n in order:
            tw = xi[n] / t[n]
            if self.motion_free(p0, tw, float(t[n])):
                end = se2_exp(p0, tw, float(t[n]))[0]
                ep, ea = pose_error(end, pg)
                if ep <= tol_position and ea <= tol_angle:
                    return ((tuple(map(float, tw)), float(t[n])),)
        return None

    def steer(self, start, goal, *, max_time: float = math.inf, tol: float | None = None):
        """The fastest collision-free word from ``start`` to ``goal`` (exact, on the time grid)
        shorter than ``max_time``: ``((twist, duration), ...)`` or None."""
        self.calls += 1
        p0, pg = np.array(start, float), np.array(goal, float)  # writable: one kernel type
        scale = 1.0 + float(np.max(np.abs(p0[:2]))) + float(np.max(np.abs(pg[:2])))
        tol = 1e-6 * scale if tol is None else tol
        if self._kernel is not None:
            from .fastgeom import steer  # noqa: PLC0415

            g, b2, turns, pushes, poly, basis, ell, rev, v, om = self._kernel
            k, segs = steer(g, b2, turns, pushes, poly, basis, ell, rev, v, om, self.dt, p0, pg,
                            float(max_time), MAX_CHECKS, float(tol))
            if k == 0:
                return None
            return tuple(((float(r[0]), float(r[1]), float(r[2])), float(r[3]))
                         for r in segs[:k])
        for _total, word in self.candidates(p0, pg, max_time):
            segs = []
            for tw, t in word:
                if t <= 1e-9:
                    continue
                tq = math.ceil(t / self.dt - 1e-9) * self.dt
                segs.append((np.asarray(tw, float) * (t / tq), tq))
            pose, ok = p0, True
            for tw, t in segs:
                if not self.motion_free(pose, tw, t):
                    ok = False
                    break
                pose = se2_exp(pose, tw, t)[0]
            if not ok:
                continue
            ep, ea = pose_error(pose, pg)
            if ep <= tol and ea <= 1e-7:
                return tuple((tuple(map(float, tw)), float(t)) for tw, t in segs)
        return None


def make_connector(turns, push, dt: float, goal, tol_position: float, tol_angle: float,
                   motion_free: Callable, pushes=None, **kw) -> Callable:
    """``connect(x, y, theta) -> ((twist, duration), ...) | None``: the fastest collision-free
    word (:class:`Steering`) to the goal pose itself (well inside the goal region)."""
    pushes = np.atleast_2d(push) if pushes is None else pushes
    st = Steering(turns, pushes, dt, motion_free, **kw)
    goal = np.asarray(goal, float)

    def connect(x, y, th):
        return st.steer((x, y, th), goal)

    connect.steering = st
    return connect
