"""Where the footprint model's U remains on a COR map, and why (issue 17): one reason per U
sample, counts per reason, and a figure of the COR plane coloured by reason.

For every U sample of the map with ``support_model: footprint`` (part polygons), each part's
EXACT support wrench set W is replaced by an INNER polytope: the wrenches of the optimal
pressure distributions (an LP over a ~20-unit grid of points of the part, weights >= 0,
sum 1, first moment at the CM) in the directions the facet test uses (every distinct facet
block of that part, both signs) and 30 more (axes, diagonals, 16 seeded random). Its corners
are real support wrenches, and in each facet direction its support value is the dense-LP
value of h_W. Labelled with the same tests (facet margin > TOL: P; facet certificate or
slack LP gap > TOL: I):

* ``inherent``: still U. No sound model can make it P or I: the corners are wrenches of real
  pressure distributions, so W reaches outside K (not P) and is not separated from it (not I).
* ``near COR``: P or I with real wrenches, and the COR lies within ``NEAR_CELLS`` half-cells
  of a part (footprint.py bounds those squares by the convex |v| bound, the loosest term).
* ``error term -> P``: P with the dense-LP support values, U with the certified direct bounds:
  the certified error term (curvature x h^2, the grid, an unconverged dual simplex) loses it.
* ``outer polytope -> I``: I with real wrenches, U with the bounds: the I tests use the
  24-corner polytope (box cut by 8 diagonal planes), looser than W.

    nice .venv/bin/python benchmarks/footprint_u_reasons.py [--scenario paper_fig9]
        [--png docs/figures/fig9_footprint_u.png] [--json out.json]

Deterministic (seed 0 for the random directions). Prints the counts, ``uptime`` load and
the time.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import time
from pathlib import Path

import numpy as np
import shapely

from stable_transport.cone import wrench_cone
from stable_transport.labels import TOL, facet_values
from stable_transport.lp import gap_lps
from stable_transport.scenario import load_scenario, scenario_from_dict
from stable_transport.support.footprint import NEAR_CELLS, part_cover
from stable_transport.twist_map import cor_map

ROOT = Path(__file__).resolve().parent.parent
REASONS = ("inherent", "near COR", "error term -> P", "outer polytope -> I")
COLOURS = {"inherent": "#d62728", "near COR": "#9467bd", "error term -> P": "#ff7f0e",
           "outer polytope -> I": "#1f77b4"}


def footprint_scenario(name: str):
    path = ROOT / "scenarios" / f"{name}.yaml"
    data = copy.deepcopy(load_scenario(path).raw)
    data["support_model"] = "footprint"
    return scenario_from_dict(data, file=str(path))


class InnerSet:
    """Dense-LP support wrenches of one part (highspy, one model, costs changed per
    direction: warm-started dual simplex)."""

    def __init__(self, part, spacing: float = 20.0):
        import highspy

        lo, hi = part.polygon.min(0), part.polygon.max(0)
        nx, ny = (max(5, int(x / spacing) + 1) for x in hi - lo)
        g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], nx), np.linspace(lo[1], hi[1], ny)),
                     -1).reshape(-1, 2)
        poly = shapely.Polygon(part.polygon).buffer(1e-9)
        self.g = g[shapely.contains_xy(poly, g[:, 0], g[:, 1])]
        self.xi = self.g - part.cm
        self.r = part.support_radius
        k = len(self.g)
        h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = k, 3
        lp.col_cost_ = np.zeros(k)
        lp.col_lower_, lp.col_upper_ = np.zeros(k), np.full(k, highspy.kHighsInf)
        lp.row_lower_ = lp.row_upper_ = np.array([1.0, 0.0, 0.0])
        A = np.vstack([np.ones(k), self.xi.T])
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = np.arange(0, 3 * k + 1, 3)
        lp.a_matrix_.index_ = np.tile(np.arange(3), k)
        lp.a_matrix_.value_ = A.T.ravel()
        lp.sense_ = highspy.ObjSense.kMaximize
        h.passModel(lp)
        self.h, self.k, self.idx = h, k, np.arange(k, dtype=np.int32)

    def wrenches(self, twist: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(3, len(dirs)): normalized support wrenches maximizing each direction."""
        V = np.column_stack([twist[0] - twist[2] * self.g[:, 1],
                             twist[1] + twist[2] * self.g[:, 0]])
        nv = np.linalg.norm(V, axis=1, keepdims=True)
        u = np.where(nv > 0, V / np.where(nv > 0, nv, 1), 0)
        W = np.column_stack([u, (self.xi[:, 0] * u[:, 1] - self.xi[:, 1] * u[:, 0]) / self.r])
        out = np.empty((3, len(dirs)))
        for j, d in enumerate(dirs):
            self.h.changeColsCost(self.k, self.idx, W @ d)
            self.h.run()
            x = np.maximum(np.asarray(self.h.getSolution().col_value), 0.0)
            out[:, j] = (x / x.sum()) @ W
        return out


def reasons(sc, seed: int = 0, limit: int | None = None):
    a = sc.assembly
    spec = sc.map
    m = cor_map(a, region=spec.region, resolution=spec.resolution)
    U = np.flatnonzero(m.label == "U")
    rng = np.random.default_rng(seed)
    if limit is not None and limit < len(U):
        U = np.sort(rng.choice(U, limit, replace=False))
    s = m.sense[U]
    t = np.column_stack([s * m.cor_y[U], -s * m.cor_x[U], s])
    cone = wrench_cone(a)
    plan = cone.facet_plan
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    generic = np.vstack([np.eye(3), -np.eye(3), signs, rng.normal(size=(16, 3))])
    generic /= np.linalg.norm(generic, axis=1, keepdims=True)
    dirs = [np.vstack([plan.dirs[i], -plan.dirs[i], generic]) for i in range(a.n_parts)]
    K = max(len(d) for d in dirs)
    inner = np.empty((len(t), a.n_parts, 3, K))
    sets = [InnerSet(p) for p in a.parts]
    for i, (S, d) in enumerate(zip(sets, dirs, strict=True)):
        for j, tw in enumerate(t):
            w = S.wrenches(tw, d)
            inner[j, i, :, :w.shape[1]] = w
            inner[j, i, :, w.shape[1]:] = w[:, :1]  # pad: a repeated corner
    fv = facet_values(cone, inner)
    p_ = fv.margin > TOL
    i_ = ~p_ & (fv.certificate > TOL)
    rest = np.flatnonzero(~p_ & ~i_)
    if len(rest):
        i_[rest] = gap_lps(inner[rest], cone.G).gap > TOL
    pts = shapely.points(m.cor_x[U], m.cor_y[U])
    near = np.zeros(len(U), dtype=bool)
    for i, p in enumerate(a.parts):
        h = part_cover(a, i).h
        near |= shapely.distance(pts, shapely.Polygon(p.polygon)) < NEAR_CELLS * h
    why = np.where(~p_ & ~i_, "inherent",
                   np.where(near, "near COR", np.where(p_, "error term -> P",
                                                       "outer polytope -> I")))
    return m, U, why, near, len(dirs[0])


def plot(sc, m, U, why, path: Path, counts: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = sc.assembly
    fig, axes = plt.subplots(1, 2, figsize=(10, 5.2), sharey=True)
    for ax, sense, name in ((axes[0], -1, "cw"), (axes[1], 1, "ccw")):
        on = m.sense == sense
        for lab, col in (("P", "#2ca02c"), ("I", "#cccccc")):
            k = on & (m.label == lab)
            ax.scatter(m.cor_x[k], m.cor_y[k], s=2, c=col, marker="s", linewidths=0,
                       label=f"{lab} ({int(k.sum())})")
        us = m.sense[U] == sense
        for r in REASONS:
            k = us & (why == r)
            ax.scatter(m.cor_x[U][k], m.cor_y[U][k], s=5, c=COLOURS[r], marker="s",
                       linewidths=0, label=f"U: {r} ({int(k.sum())})")
        for p in a.parts:
            ax.fill(*np.vstack([p.polygon, p.polygon[:1]]).T, fc="none", ec="k", lw=0.8)
        ax.fill(*np.vstack([a.pusher.polygon, a.pusher.polygon[:1]]).T, fc="k", ec="k")
        ax.set_title(f"{name}: U {counts[name]['U']} of {int(on.sum())} samples")
        ax.set_aspect("equal")
        ax.set_xlim(*np.asarray(sc.map.region)[:, 0])
        ax.set_ylim(*np.asarray(sc.map.region)[:, 1])
        ax.legend(fontsize=6.5, loc="lower left", markerscale=2.5, framealpha=0.85)
        ax.tick_params(labelsize=7)
    fig.suptitle(f"{sc.name}, support_model footprint: why each U COR is U", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=72)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper_fig9")
    ap.add_argument("--png", type=Path, default=ROOT / "docs" / "figures" / "fig9_footprint_u.png")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--limit", type=int, help="a seeded subset of the U samples (quick look)")
    args = ap.parse_args(argv)
    print(f"load: {os.getloadavg()}", flush=True)
    t0 = time.perf_counter()
    sc = footprint_scenario(args.scenario)
    m, U, why, near, ndirs = reasons(sc, limit=args.limit)
    counts = {("cw" if s < 0 else "ccw"): v for s, v in m.counts().items()}
    out = {"scenario": args.scenario, "u_samples": int(len(U)), "directions_per_part": ndirs,
           "map_counts": counts}
    for name, sense in (("cw", -1), ("ccw", 1)):
        k = m.sense[U] == sense
        out[name] = {r: int((why[k] == r).sum()) for r in REASONS}
    out["all"] = {r: int((why == r).sum()) for r in REASONS}
    out["inherent_near_cor"] = int(((why == "inherent") & near).sum())
    out["seconds"] = round(time.perf_counter() - t0, 1)
    out["load_after"] = os.getloadavg()
    print(json.dumps(out, indent=1))
    plot(sc, m, U, why, args.png, counts)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
