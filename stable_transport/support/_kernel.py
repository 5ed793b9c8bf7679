"""Compiled bound kernel of the footprint model (numba ``njit``, ``cache=True``): the same
arithmetic as :func:`stable_transport.support.footprint._bounds_numpy`, one twist at a time
inside the compiled loop (no Python loop over twists, no large temporaries)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def cav_bound(G, xi, b, maxit):  # pragma: no cover
    """An upper bound of max_v (G_v - lambda . xi_v) minimized over lambda, i.e. of the
    concave envelope of the points (xi_v, G_v) at 0: the dual simplex method on
    ``max sum p_v G_v, sum p_v = 1, sum p_v xi_v = 0, p >= 0`` from the triangle
    ``b`` (which contains 0; updated in place to the last basis, which still contains 0:
    a warm start for the next call), at most ``maxit`` pivots. The value returned is
    ``max_v (G_v - lambda . xi_v)`` for the last lambda: sound whatever lambda is."""
    V = G.shape[0]
    lam0 = 0.0
    lam1 = 0.0
    p = np.empty(3)
    for it in range(maxit + 1):
        # basis rows (1, xi_x, xi_y); solve t + lam . xi_k = G_k and sum p_k (1, xi_k) = e1
        a00, a01, a02 = 1.0, xi[b[0], 0], xi[b[0], 1]
        a10, a11, a12 = 1.0, xi[b[1], 0], xi[b[1], 1]
        a20, a21, a22 = 1.0, xi[b[2], 0], xi[b[2], 1]
        c00 = a11 * a22 - a12 * a21
        c01 = a12 * a20 - a10 * a22
        c02 = a10 * a21 - a11 * a20
        c10 = a02 * a21 - a01 * a22
        c11 = a00 * a22 - a02 * a20
        c12 = a01 * a20 - a00 * a21
        c20 = a01 * a12 - a02 * a11
        c21 = a02 * a10 - a00 * a12
        c22 = a00 * a11 - a01 * a10
        det = a00 * c00 + a01 * c01 + a02 * c02
        if det == 0.0:
            break
        g0, g1, g2 = G[b[0]], G[b[1]], G[b[2]]
        # inverse = adj / det with adj[i][j] = c[j][i]
        lam0 = (c01 * g0 + c11 * g1 + c21 * g2) / det
        lam1 = (c02 * g0 + c12 * g1 + c22 * g2) / det
        t = (c00 * g0 + c10 * g1 + c20 * g2) / det
        # p solves A^T p = (1, 0, 0): p = inv(A^T) e1 = first column of inv(A)^T
        p[0] = c00 / det
        p[1] = c10 / det
        p[2] = c20 / det
        if it == maxit:
            break
        best = 0.0
        enter = -1
        scale = 0.0
        for v in range(V):
            r = G[v] - t - lam0 * xi[v, 0] - lam1 * xi[v, 1]
            scale = max(scale, abs(G[v]))
            if r > best:
                best = r
                enter = v
        if enter < 0 or best <= 1e-13 * (1.0 + scale):
            break
        # d solves A^T d = (1, xi_enter): d = inv(A)^T (1, x, y)
        ex_, ey_ = xi[enter, 0], xi[enter, 1]
        d0 = (c00 + c01 * ex_ + c02 * ey_) / det
        d1 = (c10 + c11 * ex_ + c12 * ey_) / det
        d2 = (c20 + c21 * ex_ + c22 * ey_) / det
        theta = np.inf
        leave = -1
        for k, dk in enumerate((d0, d1, d2)):
            if dk > 1e-12:
                q = max(p[k], 0.0) / dk
                if q < theta:
                    theta = q
                    leave = k
        if leave < 0:
            break
        b[leave] = enter
    out = -np.inf
    for v in range(V):
        out = max(out, G[v] - lam0 * xi[v, 0] - lam1 * xi[v, 1])
    return out


@nb.njit(cache=True)
def footprint_bounds(sp, w, e1, verts, centers, reach, factor, vertex_cells, h, r, near_cells,
                     basis0, maxit, signs, floor, out_m, out_D, out_eta):  # pragma: no cover
    B = sp.shape[0]
    V = verts.shape[0]
    C = centers.shape[0]
    P = np.empty(C)
    Q = np.empty(C)
    nearc = np.empty(C, dtype=np.bool_)
    base = np.empty((V, 3))
    Pv = np.empty(V)
    Qv = np.empty(V)
    far = np.empty(V, dtype=np.bool_)
    near = np.empty(V, dtype=np.bool_)
    xl = np.empty((V, 2))
    G = np.empty(V)
    bases = np.empty((14, 3), dtype=np.int64)
    for k in range(14):
        bases[k] = basis0
    for b in range(B):
        _vertex_terms(b, sp, w, e1, verts, centers, reach, factor, vertex_cells, h, r,
                      near_cells, P, Q, nearc, base, Pv, Qv, far, near, xl)
        # stage 1: the six axes a = +-e_j
        hb = np.empty(6)
        for jj in range(6):
            j = jj % 3
            sg = 1.0 if jj < 3 else -1.0
            for v in range(V):
                val = -np.inf
                if far[v]:
                    val = sg * base[v, j] + (Pv[v] if j < 2 else Qv[v])
                if near[v]:
                    if j == 0:
                        fb = 1.0
                    elif j == 1:
                        fb = 1.0 - sg
                    else:
                        fb = math.sqrt(xl[v, 0] ** 2 + xl[v, 1] ** 2) / r
                    val = max(val, fb)
                G[v] = val
            hb[jj] = cav_bound(G, xl, bases[jj], maxit)
        m = np.empty(3)
        D = np.empty(3)
        for j in range(3):
            hp = hb[j] + 1e-12 * (1.0 + abs(hb[j]))
            hm = hb[j + 3] + 1e-12 * (1.0 + abs(hb[j + 3]))
            m[j] = 0.5 * (hp - hm)
            D[j] = max(0.5 * (hp + hm), floor)
            out_m[b, j] = m[j]
            out_D[b, j] = D[j]
        # stage 2: the eight diagonals a = s / D
        alpha = math.sqrt(1.0 / D[0] ** 2 + 1.0 / D[1] ** 2)
        beta = 1.0 / D[2]
        for k in range(8):
            a0 = signs[k, 0] / D[0]
            a1 = signs[k, 1] / D[1]
            a2 = signs[k, 2] / D[2]
            for v in range(V):
                val = -np.inf
                if far[v]:
                    val = (a0 * base[v, 0] + a1 * base[v, 1] + a2 * base[v, 2]
                           + alpha * Pv[v] + beta * Qv[v])
                if near[v]:
                    fx = a0 - a2 * xl[v, 1] / r
                    fy = a1 + a2 * xl[v, 0] / r
                    val = max(val, math.sqrt(fx * fx + fy * fy) - a1)
                G[v] = val
            best = cav_bound(G, xl, bases[6 + k], maxit)
            best += 1e-12 * (1.0 + abs(best))
            out_eta[b, k] = best - (a0 * m[0] + a1 * m[1] + a2 * m[2])


@nb.njit(cache=True)
def _vertex_terms(b, sp, w, e1, verts, centers, reach, factor, vertex_cells, h, r,
                  near_cells, P, Q, nearc, base, Pv, Qv, far, near, xl):  # pragma: no cover
    """Per-vertex data of twist b (see footprint_bounds): w(x) - (0, 1, 0) in the local
    frame, curvature terms h^2 P, h^2 Q, near/far flags, local coordinates."""
    V = verts.shape[0]
    C = centers.shape[0]
    ey0, ey1 = e1[b, 0], e1[b, 1]
    ex0, ex1 = ey1, -ey0
    wb = w[b]
    s = sp[b]
    qx = -s * ey1 / wb
    qy = s * ey0 / wb
    for k in range(C):
        dx = max(abs(qx - centers[k, 0]) - h, 0.0)
        dy = max(abs(qy - centers[k, 1]) - h, 0.0)
        rho = math.sqrt(dx * dx + dy * dy)
        if rho < near_cells * h:
            nearc[k] = True
            P[k] = 0.0
            Q[k] = 0.0
        else:
            nearc[k] = False
            P[k] = factor[k] * 3.0 / (rho * rho)
            Q[k] = factor[k] * (2.0 / rho + 3.0 * reach[k] / (rho * rho)) / r
    for v in range(V):
        x0 = ex0 * verts[v, 0] + ex1 * verts[v, 1]
        x1 = ey0 * verts[v, 0] + ey1 * verts[v, 1]
        xl[v, 0] = x0
        xl[v, 1] = x1
        vx = -wb * x1
        vy = s + wb * x0
        nv = math.sqrt(vx * vx + vy * vy)
        if nv > 0:
            ux = vx / nv
            uy = vy / nv
            if uy > 0:
                dyy = -(ux * ux) / (1.0 + uy)
            else:
                dyy = uy - 1.0
        else:
            ux = 0.0
            uy = 0.0
            dyy = -1.0
        base[v, 0] = ux
        base[v, 1] = dyy
        base[v, 2] = (x0 * uy - x1 * ux) / r
        pm = 0.0
        qm = 0.0
        fa = False
        ne = False
        for j in range(vertex_cells.shape[1]):
            k = vertex_cells[v, j]
            if k >= C:
                continue
            if nearc[k]:
                ne = True
            else:
                fa = True
                pm = max(pm, P[k])
                qm = max(qm, Q[k])
        Pv[v] = pm
        Qv[v] = qm
        far[v] = fa
        near[v] = ne


@nb.njit(cache=True)
def footprint_support(sp, w, e1, verts, centers, reach, factor, vertex_cells, h, r,
                      near_cells, basis0, maxit, U, out):  # pragma: no cover
    """Upper bounds out[b, k] of the support function of the normalized support wrench set
    in the directions U[k] (assembly frame), twist by twist."""
    B = sp.shape[0]
    V = verts.shape[0]
    C = centers.shape[0]
    R = U.shape[0]
    P = np.empty(C)
    Q = np.empty(C)
    nearc = np.empty(C, dtype=np.bool_)
    base = np.empty((V, 3))
    Pv = np.empty(V)
    Qv = np.empty(V)
    far = np.empty(V, dtype=np.bool_)
    near = np.empty(V, dtype=np.bool_)
    xl = np.empty((V, 2))
    G = np.empty(V)
    bases = np.empty((R, 3), dtype=np.int64)
    for k in range(R):
        bases[k] = basis0
    for b in range(B):
        _vertex_terms(b, sp, w, e1, verts, centers, reach, factor, vertex_cells, h, r,
                      near_cells, P, Q, nearc, base, Pv, Qv, far, near, xl)
        ey0, ey1 = e1[b, 0], e1[b, 1]
        ex0, ex1 = ey1, -ey0
        for k in range(R):
            a0 = U[k, 0] * ex0 + U[k, 1] * ex1
            a1 = U[k, 0] * ey0 + U[k, 1] * ey1
            a2 = U[k, 2]
            alpha = math.sqrt(a0 * a0 + a1 * a1)
            beta = abs(a2)
            for v in range(V):
                val = -np.inf
                if far[v]:
                    val = (a0 * base[v, 0] + a1 * base[v, 1] + a2 * base[v, 2]
                           + alpha * Pv[v] + beta * Qv[v])
                if near[v]:
                    fx = a0 - a2 * xl[v, 1] / r
                    fy = a1 + a2 * xl[v, 0] / r
                    val = max(val, math.sqrt(fx * fx + fy * fy) - a1)
                G[v] = val
            best = cav_bound(G, xl, bases[k], maxit) + a1
            out[b, k] = best + 1e-12 * (1.0 + abs(best))
