"""Exact SE(2) kinematics of a body twist held constant (the planning state's motion).

A pose ``(x, y, theta)`` places the assembly frame on the floor. A body twist ``(vx, vy, w)``
(velocity of the frame's origin in the frame, angular velocity) held for time ``t`` moves it by
the closed-form exponential (:mod:`stable_transport.se2`); its scalar, compiled copy for
OMPL's per-step propagator is :func:`stable_transport.planners.fastgeom.se2_step`.
"""

from __future__ import annotations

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


def max_point_speed(twist, radius: float) -> np.ndarray:
    """Bound on the floor speed of any point within ``radius`` of the frame origin: |v| + |w| r."""
    v = np.atleast_2d(np.asarray(twist, dtype=float))
    return np.linalg.norm(v[:, :2], axis=1) + np.abs(v[:, 2]) * radius


wrap_angle = se2.wrap
