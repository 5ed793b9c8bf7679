"""Pushing contacts: friction-cone edge wrenches in the common frame (Section III).

A point contact at ``x`` with unit normal ``n`` into part i and friction coefficient mu has
the unit edge forces ``cos(g) n +- sin(g) t`` with ``g = atan(mu)`` and ``t = (-n_y, n_x)``
(one edge, ``n``, when frictionless). The edge wrench is ``(f_x, f_y, x_x f_y - x_y f_x)``,
torque about the assembly frame's origin. It acts on part i with a weight ``b >= 0`` and on
the other part j with ``-b`` (equal and opposite); a pusher contact acts on part i only.
"""

from __future__ import annotations

import numpy as np

from .model import PUSHER, Assembly


def edge_wrenches(point, normal, mu) -> np.ndarray:
    """Unit friction-cone edge wrenches of one contact, (3, 1) or (3, 2)."""
    x = np.asarray(point, dtype=float)
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    if mu == 0:
        forces = n[:, None]
    else:
        g = np.arctan(mu)
        t = np.array([-n[1], n[0]])
        forces = np.column_stack([np.cos(g) * n + np.sin(g) * t, np.cos(g) * n - np.sin(g) * t])
    torque = x[0] * forces[1] - x[1] * forces[0]
    return np.vstack([forces, torque])


def pushing_generators(assembly: Assembly) -> np.ndarray:
    """Generators G (3n, M) of the cone of stacked pushing wrenches {G b : b >= 0}.

    Column j holds edge wrench p^j in part i's block and -p^j in part j's block
    (Section V: b^{i,j} = -b^{k,j}); this is the paper's P b with the b_0, b_+, b_-
    constraints eliminated.
    """
    n = assembly.n_parts
    cols = []
    for c in assembly.contacts:
        e = edge_wrenches(c.point, c.normal, c.mu)
        for k in range(e.shape[1]):
            col = np.zeros(3 * n)
            col[3 * c.part:3 * c.part + 3] = e[:, k]
            if c.other != PUSHER:
                col[3 * c.other:3 * c.other + 3] = -e[:, k]
            cols.append(col)
    if not cols:
        return np.zeros((3 * n, 0))
    return np.column_stack(cols)
