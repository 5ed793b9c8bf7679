"""Exact SE(2) kinematics of a body twist held constant (the planning state's motion).

A pose ``(x, y, theta)`` places the assembly frame on the floor. A body twist ``(vx, vy, w)``
(velocity of the frame's origin in the frame, angular velocity) held for time ``t`` moves it by
the closed-form exponential (:mod:`stable_transport.se2`); ``se2_exp1`` is its scalar copy for
OMPL's per-step propagator, where numpy's call overhead would dominate.
"""

from __future__ import annotations

import math

import numpy as np

from stable_transport import se2


def se2_exp(pose, twist, t) -> np.ndarray:
    """Poses after holding body twists for times ``t`` (broadcast over N): (N, 3)."""
    p = np.atleast_2d(np.asarray(pose, dtype=float))
    v = np.atleast_2d(np.asarray(twist, dtype=float))
    t = np.asarray(t, dtype=float).reshape(-1)
    n = max(len(p), len(v), len(t))
    p, v = np.broadcast_to(p, (n, 3)), np.broadcast_to(v, (n, 3))
    return se2.compose(p, se2.exp(v, np.broadcast_to(t, (n,))))


def se2_exp1(x: float, y: float, th: float, vx: float, vy: float, w: float,
             t: float) -> tuple[float, float, float]:
    """Scalar :func:`se2_exp` for the planner's propagator (no numpy overhead)."""
    phi = w * t
    if abs(phi) < 1e-9:
        s, c = 1.0 - phi * phi / 6.0, phi / 2.0
    else:
        s, c = math.sin(phi) / phi, (1.0 - math.cos(phi)) / phi
    dx = t * (s * vx - c * vy)
    dy = t * (c * vx + s * vy)
    ct, st = math.cos(th), math.sin(th)
    return x + ct * dx - st * dy, y + st * dx + ct * dy, th + phi


def sample_motion(pose, twist, duration: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Times ``0, dt, ..., duration`` (last one exact) and the poses there: (M,), (M, 3)."""
    n = max(1, math.ceil(duration / dt - 1e-9))
    ts = np.minimum(np.arange(n + 1) * dt, duration)
    return ts, se2_exp(pose, twist, ts)


def max_point_speed(twist, radius: float) -> np.ndarray:
    """Bound on the floor speed of any point within ``radius`` of the frame origin: |v| + |w| r."""
    v = np.atleast_2d(np.asarray(twist, dtype=float))
    return np.linalg.norm(v[:, :2], axis=1) + np.abs(v[:, 2]) * radius


wrap_angle = se2.wrap
