"""Support friction wrench bounds for each part (Section IV), batched over twists.

For a COR at distance d > r from a part's CM (r: support radius), the paper bounds the
support wrench ``s`` a part applies to the plane by

1. ``f_max / sqrt(1 + (r/d)^2) <= |(s_x, s_y)| <= f_max``,
2. ``-r^2/d <= s_z / |(s_x, s_y)| <= 0`` (moment about the CM),
3. ``alpha_min <= atan2(s_y, s_x) <= pi - alpha_min``,

in a CM frame with the COR at (d, 0) and clockwise rotation. The 8 corners take the 2^3
extremes; the 4 with the upper magnitude are scaled by ``1/sin(alpha_min)`` so that their
convex hull (4) contains the non-convex region. The corners are rotated to the COR's
direction and negated for counter-clockwise rotation; :func:`cm_support_corners` keeps each
part's torque about its CM (the classifier's coordinates, divided by f_max and f_max r in
:func:`normalized_support_corners`), :func:`support_corners` moves it to the assembly frame's
origin (``tau_0 = tau_cm + c x f``).

The printed ``alpha_min`` (a PDF extraction) was checked against a brute-force sweep of the
dipod angle beta (tests/test_support_conservative.py): it is the minimum of phi(beta) to 1e-10.

CORs with ``d <= r`` lie outside the paper's bounds. There we use the box
``|s_x'|, |s_y'| <= f_max, |s_z - (c x f)| <= r f_max`` (x' towards the COR, so the bound
moves rigidly with the frame): every support distribution over a
region within r of the CM gives a force of magnitude at most f_max (the friction magnitudes
add up to f_max) and a moment about the CM at most r f_max. It is conservative, so labels
stay sound there (such CORs come out U or I; P only under force closure).
"""

from __future__ import annotations

import numpy as np

from ..model import Assembly
from ..twist import as_twists, twist_cor

# Corner order: k = 4*iF + 2*iRho + iTheta with F in (lower, upper/sin(alpha_min)),
# rho in (-r^2/d, 0), theta in (alpha_min, pi - alpha_min).
N_CORNERS = 8
DISK_MARGIN = 1e-9
"""CORs with d <= r (1 + DISK_MARGIN) use the conservative box bound."""


def alpha_min(r, d) -> np.ndarray:
    """Minimum support-force angle of bound (3) (Section IV-C), for d > r.

    ``beta* = acos(sqrt(r^2 + d^2) / (d sqrt 2))``;
    ``alpha_min = (atan2(d + r cos b*, -r sin b*) + atan2(d - r cos b*, r sin b*)) / 2``.

    >>> round(float(alpha_min(1.0, 2.0)), 6)
    1.444456
    """
    r = np.asarray(r, dtype=float)
    d = np.asarray(d, dtype=float)
    cb = np.clip(np.sqrt(r * r + d * d) / (d * np.sqrt(2.0)), -1.0, 1.0)
    sb = np.sqrt(np.clip(1.0 - cb * cb, 0.0, None))
    return 0.5 * (np.arctan2(d + r * cb, -r * sb) + np.arctan2(d - r * cb, r * sb))


def dipod_corners(r, d, f_max) -> np.ndarray:
    """The 8 corners s^k (Section IV-D) in the paper's frame: CM at the origin, COR at
    (d, 0), clockwise rotation. Broadcasts over r, d, f_max; returns (..., 3, 8)."""
    r, d, f_max = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (r, d, f_max)))
    a = alpha_min(r, d)
    mags = np.stack([f_max / np.sqrt(1.0 + (r / d) ** 2), f_max / np.sin(a)])  # (2, ...)
    rhos = np.stack([-(r * r) / d, np.zeros_like(d)])  # (2, ...)
    thetas = np.stack([a, np.pi - a])  # (2, ...)
    m = mags[:, None, None]
    rho = rhos[None, :, None]
    th = thetas[None, None, :]
    corners = np.stack(np.broadcast_arrays(m * np.cos(th), m * np.sin(th), m * rho))
    # corners: (3, 2, 2, 2, ...) -> (..., 3, 8)
    corners = corners.reshape((3, 8) + r.shape)
    return np.moveaxis(corners, (0, 1), (-2, -1))


def _box_corners(r, f_max) -> np.ndarray:
    """The conservative box for CORs inside the support disk, CM frame, (..., 3, 8)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]).T
    scale = np.stack([f_max, f_max, r * f_max], axis=-1)[..., :, None]  # (..., 3, 1)
    return scale * signs


def translation_support_wrenches(assembly: Assembly, directions) -> np.ndarray:
    """Support wrenches of translations (Section V-C): ``f_max [d_x, d_y, c x d]`` per part.

    ``directions``: (N, 2) velocity directions (normalized here). Returns (N, n, 3).
    """
    d = np.atleast_2d(np.asarray(directions, dtype=float))
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    c = assembly.cms
    f = assembly.f_max
    tz = c[None, :, 0] * d[:, None, 1] - c[None, :, 1] * d[:, None, 0]
    w = np.stack(np.broadcast_arrays(d[:, None, 0], d[:, None, 1], tz), axis=-1)
    return w * f[None, :, None]


def cm_support_corners(assembly: Assembly, twists) -> np.ndarray:
    """Corners of every part's support wrench polyhedron, (N, n, 3, 8): forces in the
    assembly frame, each part's torque about its own CM (no far origin involved).

    Translations give 8 equal corners ``f_max (d_x, d_y, 0)`` (the support wrench is then
    unique). The COR enters only through ``COR - c``, a difference of nearby points.
    """
    t = as_twists(twists)
    cor, sense = twist_cor(t)
    c = assembly.cms  # (n, 2)
    r = assembly.support_radii  # (n,)
    f = assembly.f_max  # (n,)
    N, n = len(t), assembly.n_parts
    out = np.empty((N, n, 3, N_CORNERS))

    trans = sense == 0
    if np.any(trans):
        d = t[trans, :2] / np.linalg.norm(t[trans, :2], axis=1, keepdims=True)
        w = np.zeros((len(d), n, 3))
        w[:, :, :2] = d[:, None, :] * f[None, :, None]
        out[trans] = w[..., None]

    rot = ~trans
    if np.any(rot):
        rel = cor[rot][:, None, :] - c[None, :, :]  # CM -> COR, (Nr, n, 2)
        d = np.linalg.norm(rel, axis=-1)
        psi = np.arctan2(rel[..., 1], rel[..., 0])
        rr = np.broadcast_to(r, d.shape)
        ff = np.broadcast_to(f, d.shape)
        inside = d <= rr * (1.0 + DISK_MARGIN)
        d_safe = np.where(inside, 2.0 * rr, d)
        # CM frame with the COR on +x: dipod corners, or the box inside the support disk
        local = np.where(inside[..., None, None], _box_corners(rr, ff),
                         dipod_corners(rr, d_safe, ff))  # (Nr, n, 3, 8)
        cs, sn = np.cos(psi)[..., None], np.sin(psi)[..., None]
        fx = cs * local[..., 0, :] - sn * local[..., 1, :]
        fy = sn * local[..., 0, :] + cs * local[..., 1, :]
        cm_frame = np.stack([fx, fy, local[..., 2, :]], axis=-2)
        out[rot] = cm_frame * (-sense[rot])[:, None, None, None]  # cw: +1; ccw: negate
    return out


def normalized_support_corners(assembly: Assembly, twists) -> np.ndarray:
    """:func:`cm_support_corners` in normalized units (the wrench cone's coordinates, cone.py):
    per part ``(f_x / f_max, f_y / f_max, tau_cm / (f_max r))``, (N, n, 3, 8)."""
    scale = np.column_stack([assembly.f_max, assembly.f_max,
                             assembly.f_max * assembly.support_radii])  # (n, 3)
    return cm_support_corners(assembly, twists) / scale[None, :, :, None]


def support_corners(assembly: Assembly, twists) -> np.ndarray:
    """Corners of every part's support wrench polyhedron, assembly frame, (N, n, 3, 8):
    :func:`cm_support_corners` with the torques moved to the frame's origin,
    ``tau_0 = tau_cm + c x f``.

    Translations give 8 equal corners (the support wrench is then unique).
    """
    out = cm_support_corners(assembly, twists)
    c = assembly.cms
    out[..., 2, :] += (c[None, :, 0, None] * out[..., 1, :]
                       - c[None, :, 1, None] * out[..., 0, :])
    return out


def inside_support_disk(assembly: Assembly, twists) -> np.ndarray:
    """(N, n) True where a rotation's COR is within a part's support radius (box bound)."""
    cor, sense = twist_cor(twists)
    d = np.linalg.norm(cor[:, None, :] - assembly.cms[None], axis=-1)
    return (sense[:, None] != 0) & (d <= assembly.support_radii * (1.0 + DISK_MARGIN))
