"""Support models compared: paper (Section IV), footprint over the disk, footprint over the
part polygon (docs/derivations.md, Section 4).

For each scenario and model: the COR map's P/U/I sample counts per sense (the scenario's
``map`` region and resolution, else the map's defaults) and its warm labelling time, the P
share of the velocity sphere (sweep metric ``sphere_coverage``), the stable translation
width, the certified control set's least turning radii and certified margin, and the planned
duration for the scenario's planning query (its seed, a budget of ``--steps`` propagation
steps: reproducible). Also where U remains: U samples binned by the COR's distance to the
nearest part, the same for every model.

    nice .venv/bin/python benchmarks/bench_support_models.py [--steps 6000] [--no-plan]
         [--scenarios paper_fig9 paper_fig11 ...] [--json out.json] [--inner 150]

``--inner N``: N random U samples of the footprint+polygon map are labelled with an inner
polytope of the exact sets (real support wrenches): where even that is U, the U is inherent
(no sound model can remove it), which bounds what any tighter bound could gain.

Timings depend on the machine's load (``uptime`` is printed beside them).
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import time
from pathlib import Path

import numpy as np
import shapely

from stable_transport.scenario import load_scenario, scenario_from_dict
from stable_transport.sweep.metrics import compute_metrics
from stable_transport.twist_map import cor_map

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ("paper_fig9", "paper_fig11", "block_frictionless", "blocked_goal", "corridor",
           "friction_open_floor", "open_floor", "s_bend", "warehouse")
MODELS = {"paper": None, "footprint+disk": "disk", "footprint+polygon": "polygon"}
BINS = (0.0, 1e-9, 50.0, 150.0, 400.0, 1000.0, math.inf)


def variant(raw: dict, model: str, file: str):
    data = copy.deepcopy(raw)
    area = MODELS[model]
    if area is not None:
        data["support_model"] = "footprint"
        if area == "disk":
            for p in data["parts"]:
                p["support_area"] = "disk"
    return scenario_from_dict(data, file=file)


def map_stats(sc) -> dict:
    spec = sc.map
    kw = {} if spec is None else {"region": spec.region, "resolution": spec.resolution}
    cor_map(sc.assembly, **kw)  # warm: kernels, facets
    t0 = time.perf_counter()
    m = cor_map(sc.assembly, **kw)
    dt = time.perf_counter() - t0
    polys = [shapely.Polygon(p.polygon) for p in sc.assembly.parts]
    u = m.label == "U"
    pts = shapely.points(m.cor_x[u], m.cor_y[u])
    dist = np.min([shapely.distance(pts, p) for p in polys], axis=0) if u.any() else np.zeros(0)
    hist = np.histogram(dist, bins=BINS)[0].tolist()
    return {"counts": {("cw" if s < 0 else "ccw"): v for s, v in m.counts().items()},
            "map_seconds": round(dt, 3), "u_by_distance": hist}


def inner_check(sc, count: int, seed: int = 0) -> dict:
    """Is the U of the footprint map inherent? For ``count`` random U samples, an INNER
    polytope of each part's exact set (the wrenches of the dense-LP optimal distributions in
    30 directions: real support wrenches) is labelled: where even it is U (not inside K,
    not separated from K), no tighter sound bound can make the sample P or I."""
    from scipy.optimize import linprog

    from stable_transport.cone import wrench_cone
    from stable_transport.labels import TOL, facet_values
    from stable_transport.lp import gap_lps

    a = sc.assembly
    spec = sc.map
    kw = {} if spec is None else {"region": spec.region, "resolution": spec.resolution}
    m = cor_map(a, **kw)
    rng = np.random.default_rng(seed)
    U = np.flatnonzero(m.label == "U")
    sel = rng.choice(U, min(count, len(U)), replace=False)
    s = m.sense[sel]
    t = np.column_stack([s * m.cor_y[sel], -s * m.cor_x[sel], s])
    dirs = np.vstack([np.eye(3), -np.eye(3), _signs(), rng.normal(size=(16, 3))])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    inner = np.zeros((len(t), a.n_parts, 3, len(dirs)))
    for i, p in enumerate(a.parts):
        lo, hi = p.polygon.min(0), p.polygon.max(0)
        nx, ny = (max(5, int(x / 20) + 1) for x in hi - lo)
        g = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], nx), np.linspace(lo[1], hi[1], ny)),
                     -1).reshape(-1, 2)
        g = g[shapely.contains_xy(shapely.Polygon(p.polygon).buffer(1e-9), g[:, 0], g[:, 1])]
        A_eq = np.vstack([np.ones(len(g)), (g - p.cm).T])
        for j, tw in enumerate(t):
            V = np.column_stack([tw[0] - tw[2] * g[:, 1], tw[1] + tw[2] * g[:, 0]])
            nv = np.linalg.norm(V, axis=1, keepdims=True)
            u = np.where(nv > 0, V / np.where(nv > 0, nv, 1), 0)
            xi = g - p.cm
            W = np.column_stack([u, (xi[:, 0] * u[:, 1] - xi[:, 1] * u[:, 0]) / p.support_radius])
            for k, d in enumerate(dirs):
                res = linprog(-(W @ d), A_eq=A_eq, b_eq=[1, 0, 0], bounds=(0, None),
                              method="highs")
                inner[j, i, :, k] = res.x @ W
    cone = wrench_cone(a)
    fv = facet_values(cone, inner)
    p_ = fv.margin > TOL
    i_ = ~p_ & (fv.certificate > TOL)
    rest = np.flatnonzero(~p_ & ~i_)
    i_[rest] = gap_lps(inner[rest], cone.G).gap > TOL
    return {"samples": len(t), "inner_P": int(p_.sum()), "inner_I": int(i_.sum()),
            "inherent_U": int(len(t) - p_.sum() - i_.sum())}


def _signs():
    return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="*", default=list(DEFAULT))
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--no-plan", action="store_true")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--inner", type=int, default=0,
                    help="U samples of the footprint+polygon map checked for being inherent")
    args = ap.parse_args(argv)
    print(f"load: {os.getloadavg()}")
    print("U by COR distance to the nearest part, bins", BINS)
    rows = []
    for name in args.scenarios:
        path = ROOT / "scenarios" / f"{name}.yaml"
        base = load_scenario(path)
        for model in MODELS:
            sc = variant(base.raw, model, str(path))
            row = {"scenario": name, "model": model, **map_stats(sc)}
            metrics = ["translation_width", "sphere_coverage", "turning_radius"]
            if sc.planning is not None and not args.no_plan:
                metrics.append("plan_duration")
            try:
                row.update(compute_metrics(sc, metrics, plan_steps=args.steps))
            except Exception as exc:  # noqa: BLE001 - report and go on
                row["error"] = f"{type(exc).__name__}: {exc}"
            if sc.planning is not None:
                row["seed"], row["steps"] = sc.planning.seed, args.steps
            if args.inner and model == "footprint+polygon":
                row["inner_check"] = inner_check(sc, args.inner)
                print(f"  inner check of U samples: {row['inner_check']}", flush=True)
            rows.append(row)
            c = row["counts"]
            print(f"{name:20s} {model:18s} cw P {c['cw']['P']:4d} U {c['cw']['U']:4d} "
                  f"I {c['cw']['I']:4d} | ccw P {c['ccw']['P']:4d} U {c['ccw']['U']:4d} "
                  f"I {c['ccw']['I']:4d} | map {row['map_seconds']:.2f}s | sphere P "
                  f"{row.get('sphere_coverage')} | radii {row.get('turning_radius_cw')} "
                  f"{row.get('turning_radius_ccw')} | margin {row.get('min_margin')} | "
                  f"plan {row.get('plan_duration')} | U-dist {row['u_by_distance']}"
                  + (f" | {row['error']}" if "error" in row else ""), flush=True)
    print(f"load: {os.getloadavg()}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
