"""Random queries on the public maps: starts and goals nobody drew (issue 22).

The suite's queries (``benchmarks/maps/*.yaml``) were chosen by people. This script keeps each
map and its assembly and draws ``--queries`` start and goal poses per map at random
(``--seed``), uniform over the workspace and the heading, keeping only poses at which the
independent checker (``benchmarks/check_trajectory.py``) finds the assembly free. Each query is
planned in this process (``planners.plan.plan``, ``--time-limit``, plan seed 1), so the table
measures the planner's answers, not start-up. A plan found is checked by the independent
checker (swept polygons, certified twists).

Answers: **found** (ratio to the bound, timed part, loops, checker), **no plan, proof**
(``unreachable``: the free-space proof or a walled-in goal), **no plan, resolution-limited**
(``exhausted``: the lattice of certified motions, searched from the start or backwards from
the goal region and confirmed twice as fine, reaches no goal pose), or **nothing found** by the
end of the limit. ``--recheck SECONDS`` plans every query that did not end in a plan again with
``--planner sst`` for that long: a path it finds for a query answered "no plan" is a false no.
``--write DIR`` also writes each query as a scenario, ``DIR/<map>_q<k>.yaml``, to plan again
from the command line (``stable-transport plan DIR/intel_lab_q0.yaml``); with ``--draw-only``
nothing is planned. The draw depends on the maps drawn and their order (one generator).

    python benchmarks/random_queries.py --queries 4 --time-limit 5 --seed 12345
    python benchmarks/random_queries.py --maps parking,maze --recheck 30 --runs q.jsonl
    python benchmarks/random_queries.py --report q.jsonl
    python benchmarks/random_queries.py --queries 1 --seed 44 --write /tmp/q44
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
MAPS = ROOT / "benchmarks" / "maps"
sys.path.insert(0, str(ROOT / "benchmarks"))

import check_trajectory as ct  # noqa: E402

from stable_transport.errors import PlanningFailed  # noqa: E402
from stable_transport.planners import plan as plan_mod  # noqa: E402
from stable_transport.planners.collision import World, assembly_bodies  # noqa: E402
from stable_transport.scenario import scenario_from_dict  # noqa: E402


def free_poses(scenario, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` poses (x, y, theta) uniform over the workspace and the heading at which the
    assembly is free (the independent checker) and keeps the planner's clearance (``plan``
    refuses a start or goal closer than that: bad input, not a query)."""
    spec = scenario.planning
    bodies = assembly_bodies(scenario.assembly)
    world = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * plan_mod._size(bodies))
    (x0, y0), (x1, y1) = np.asarray(spec.workspace, float)
    out: list = []
    while len(out) < n:
        p = np.column_stack([rng.uniform(x0, x1, 256), rng.uniform(y0, y1, 256),
                             rng.uniform(-math.pi, math.pi, 256)])
        p = p[~ct.colliding(scenario, p)]
        out += [q for q in p if world.pose_free(*q)]
    return np.array(out[:n])


def query(data: dict, path: Path, start, goal):
    """The map's scenario with ``start`` and ``goal`` (radians) in place of its own."""
    d = json.loads(json.dumps(data))
    d["planning"]["start"] = [float(start[0]), float(start[1]), math.degrees(start[2])]
    d["planning"]["goal"] = [float(goal[0]), float(goal[1]), math.degrees(goal[2])]
    return scenario_from_dict(d, file=f"{path} (random query)"), d["planning"]


def write_query(target: Path, path: Path, data: dict, spec: dict, seed: int, q: int) -> None:
    """The query as a scenario file: the map's scenario with the drawn start and goal
    (degrees, as a person types them), under a line naming the draw and the map file's own
    header (its source and commit)."""
    d = json.loads(json.dumps(data))
    d["planning"]["start"], d["planning"]["goal"] = spec["start"], spec["goal"]
    lines = path.read_text().splitlines()
    header = "".join(f"{ln}\n" for ln in lines[:next(
        (i for i, ln in enumerate(lines) if not ln.startswith("#")), len(lines))])
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(f"# random_queries.py --seed {seed}: query {q} drawn on {path.name} (below: "
                      f"that file's header, which describes its own query)\n"
                      + header + yaml.safe_dump(d, sort_keys=False))


def run_one(scenario, limit: float, planner: str | None = None) -> dict:
    rec: dict = {}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="random-queries-") as tmp:
        out = Path(tmp) / "out"
        try:
            r = plan_mod.plan(scenario, time_limit=limit, seed=1, planner=planner,
                              out_dir=out)
            rec.update(answer="found", duration=r.trajectory.duration,
                       bound=r.lower_bound.duration, timed=r.planning_time, loops=r.loops,
                       first=r.first_solution_time)
            rec["ratio"] = r.trajectory.duration / r.lower_bound.duration \
                if r.lower_bound.duration > 0 else None
            csv = out / "trajectory.csv"
            rec["check_ok"] = ct.check(scenario, ct.read_rows(csv)).ok if csv.exists() else True
        except PlanningFailed as err:
            status = str(err.status)
            rec["answer"] = {"unreachable": "proof", "exhausted": "resolution-limited"}.get(
                status, "nothing found")
            rec.update(status=status, message=str(err),
                       timed=getattr(err, "planning_time", None))  # the timed part (s)
    rec["seconds"] = time.perf_counter() - t0
    return rec


def _most(values) -> str:
    """The largest of the known values (a run file of older code has no timed part), or –."""
    known = [v for v in values if v is not None]
    return f"{max(known):.2f}" if known else "–"


def table(records: list[dict]) -> str:
    head = ("| map | queries | found | no plan, proof | no plan, resolution-limited | nothing "
            "found | median ratio | timed / limit, max (every answer) | no-plan answer, max s "
            "(timed part / whole call, start-up included) "
            "| loops | checker failures | false no (SST found a path) |")
    lines = [head, "|" + "---|" * 12]
    for name in sorted({r["map"] for r in records}):
        rs = [r for r in records if r["map"] == name]
        found = [r for r in rs if r["answer"] == "found"]
        no = [r for r in rs if r["answer"] in ("proof", "resolution-limited")]
        ratios = [r["ratio"] for r in found if r.get("ratio")]
        timed = [r["timed"] / r["limit"] for r in rs if r.get("timed") is not None]
        lines.append(
            f"| {name} | {len(rs)} | {len(found)} | "
            f"{sum(r['answer'] == 'proof' for r in rs)} | "
            f"{sum(r['answer'] == 'resolution-limited' for r in rs)} | "
            f"{sum(r['answer'] == 'nothing found' for r in rs)} | "
            + (f"{statistics.median(ratios):.3f}" if ratios else "–") + " | "
            + (f"{max(timed):.2f}" if timed else "–") + " | "
            + (f"{_most(r.get('timed') for r in no)} / "
               f"{max(r['seconds'] for r in no):.2f}" if no else "–") + " | "
            f"{sum(r.get('loops', 0) for r in found)} | "
            f"{sum(not r.get('check_ok', True) for r in found)} | "
            f"{sum(r.get('recheck') == 'found' for r in no)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="", help="comma-separated map names (default: all "
                    "solvable maps of benchmarks/maps)")
    ap.add_argument("--dir", type=Path, default=MAPS,
                    help="folder of map scenarios (default benchmarks/maps)")
    ap.add_argument("--queries", type=int, default=4, help="queries per map")
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=12345, help="the queries' random seed")
    ap.add_argument("--recheck", type=float, default=0.0,
                    help="plan every query without a plan again with SST for this many s")
    ap.add_argument("--runs", type=Path, default=None, help="append each query (JSON lines)")
    ap.add_argument("--out", type=Path, default=None, help="write the table here")
    ap.add_argument("--report", type=Path, default=None,
                    help="print the table of a --runs file; run nothing")
    ap.add_argument("--write", type=Path, default=None, metavar="DIR",
                    help="write each query as a scenario DIR/<map>_q<k>.yaml")
    ap.add_argument("--draw-only", action="store_true",
                    help="with --write: write the queries, plan none")
    args = ap.parse_args(argv)
    if args.draw_only and not args.write:
        ap.error("--draw-only needs --write DIR")
    if args.report:
        print(table([json.loads(ln) for ln in args.report.read_text().splitlines() if ln]))
        return 0
    names = [n for n in args.maps.split(",") if n] or sorted(
        p.stem for p in args.dir.glob("*.yaml") if "no_plan" not in p.stem)
    rng = np.random.default_rng(args.seed)
    records = []
    print(f"load average at start {os.getloadavg()[0]:.2f}", flush=True)
    for name in names:
        path = args.dir / f"{name}.yaml"
        data = yaml.safe_load(path.read_text())
        poses = free_poses(scenario_from_dict(data, file=str(path)), rng, 2 * args.queries)
        for q in range(args.queries):
            sc, spec = query(data, path, poses[2 * q], poses[2 * q + 1])
            if args.write:
                write_query(args.write / f"{name}_q{q}.yaml", path, data, spec, args.seed,
                            q)
            if args.draw_only:
                continue
            rec = {"map": name, "query": q, "start": spec["start"], "goal": spec["goal"],
                   "limit": args.time_limit, **run_one(sc, args.time_limit)}
            if args.recheck > 0 and rec["answer"] != "found":
                rec["recheck"] = run_one(sc, args.recheck, planner="sst")["answer"]
            rec["load"] = os.getloadavg()[0]
            records.append(rec)
            print(f"{name} {q}: {rec['answer']}"
                  + (f" ratio {rec['ratio']:.3f}" if rec.get("ratio") else "")
                  + f" in {rec['seconds']:.2f} s"
                  + (f" (SST recheck: {rec['recheck']})" if "recheck" in rec else ""),
                  flush=True)
            if args.runs:
                with args.runs.open("a") as f:
                    f.write(json.dumps(rec) + "\n")
    if args.draw_only:
        print(f"wrote {len(names) * args.queries} queries to {args.write}")
        return 0
    text = (f"seed {args.seed}, {args.queries} queries per map, --time-limit "
            f"{args.time_limit:g}, load average at end {os.getloadavg()[0]:.2f}\n\n"
            + table(records))
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
