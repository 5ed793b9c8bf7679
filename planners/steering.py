"""Closed-form final approach to the goal pose with certified twists (turn, push, turn).

Sampling planners rarely land inside a small pose region, so the planners' goal is widened to
"a state from which this maneuver reaches the goal pose without collision". A word ``A S A``
turns about the COR ``q`` of a tightest-turn generator ``A`` (both turns of the same sense),
pushes straight along the cone's central translation ``S``, and turns about ``q`` again.
Turning about ``q`` keeps ``q``'s floor position fixed and the push moves it straight, so
with ``Q0``/``Qg`` the floor positions of ``q`` at start and goal: the push must carry ``Q0``
to ``Qg``, which fixes the first turn's angle (the heading that points the push at ``Qg``), the
push length ``|Qg - Q0|`` and the last turn (the remaining heading change), in closed form.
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


def word_durations(start, goal, turn, push) -> tuple[float, float, float] | None:
    """Exact durations ``(t1, t_push, t2)`` of the word turn-push-turn, or None."""
    vx, vy, w = turn
    if w == 0:
        return None
    q = np.array([-vy / w, vx / w])
    p0, pg = np.asarray(start, float), np.asarray(goal, float)

    def floor_q(p):
        c, s = math.cos(p[2]), math.sin(p[2])
        return p[:2] + np.array([c * q[0] - s * q[1], s * q[0] + c * q[1]])

    d = floor_q(pg) - floor_q(p0)
    dist = float(np.hypot(*d))
    speed = math.hypot(push[0], push[1])
    phi_c = math.atan2(push[1], push[0])
    sense = 1.0 if w > 0 else -1.0
    if dist < 1e-9:
        a1 = 0.0
    else:
        a1 = sense * ((sense * (math.atan2(d[1], d[0]) - phi_c - p0[2])) % TAU)
    a2 = sense * ((sense * (pg[2] - p0[2] - a1)) % TAU)
    return a1 / w, dist / speed, a2 / w


def make_connector(turns, push, dt: float, goal, tol_position: float, tol_angle: float,
                   motion_free: Callable) -> Callable:
    """``connect(x, y, theta) -> ((twist, duration), ...) | None`` (module docstring)."""
    goal = np.asarray(goal, float)
    push = np.asarray(push, float)
    turns = [np.asarray(t, float) for t in turns]

    def connect(x, y, th):
        start = np.array([x, y, th])
        best, best_t = None, math.inf
        for turn in turns:
            exact = word_durations(start, goal, turn, push)
            if exact is None:
                continue
            segs = []
            for tw, t in zip((turn, push, turn), exact, strict=True):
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
