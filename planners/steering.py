"""Closed-form final approach to the goal pose with certified twists (turn, push, turn).

Sampling planners rarely land inside a small pose region, so the planners' goal is widened to
"a state from which this maneuver reaches the goal pose without collision". A word ``A S B``
turns about the COR of a tightest-turn generator ``A``, pushes straight along the cone's
central translation ``S`` and turns about the COR of ``B`` (Dubins' words: same sense, or
opposite senses like LSR and RSL); the push length and both turn angles follow in closed form
(:func:`word_durations`), and the fastest collision-free word wins.
Each duration is rounded up to the trajectory's time step and its twist slowed by the same
factor (a positive multiple of a certified twist is the same motion, so still P, and within the
speed limits), so the end pose stays exact; every segment is collision-checked like the
planner's own steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .kinematics import se2_exp
from .trajectory import pose_error

TAU = 2 * math.pi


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


def make_connector(turns, push, dt: float, goal, tol_position: float, tol_angle: float,
                   motion_free: Callable) -> Callable:
    """``connect(x, y, theta) -> ((twist, duration), ...) | None`` (module docstring)."""
    goal = np.asarray(goal, float)
    push = np.asarray(push, float)
    turns = [np.asarray(t, float) for t in turns]

    def connect(x, y, th):
        start = np.array([x, y, th])
        best, best_t = None, math.inf
        for turn, turn2 in ((a, b) for a in turns for b in turns):
            exact = word_durations(start, goal, turn, push, turn2)
            if exact is None:
                continue
            segs = []
            for tw, t in zip((turn, push, turn2), exact, strict=True):
                if t <= 1e-9:
                    continue
                tq = math.ceil(t / dt - 1e-9) * dt  # on the time grid, twist slowed to match
                segs.append((tw * (t / tq), tq))
            total = sum(t for _, t in segs)
            if total >= best_t:
                continue
            pose, poses = start, [start]
            for tw, t in segs:
                pose = se2_exp(pose, tw, t)[0]
                poses.append(pose)
            ep, ea = pose_error(pose, goal)
            if ep <= 0.5 * tol_position and ea <= 0.5 * tol_angle and all(
                    motion_free(poses[i], tw, t) for i, (tw, t) in enumerate(segs)):
                best, best_t = tuple((tuple(map(float, tw)), float(t)) for tw, t in segs), total
        return best

    return connect
