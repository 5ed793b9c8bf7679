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
         [--scenarios paper_fig9 paper_fig11 ...] [--json out.json]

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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", nargs="*", default=list(DEFAULT))
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--no-plan", action="store_true")
    ap.add_argument("--json", type=Path)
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
