"""Planning benchmark (issue 4): success rate, time to first solution, path duration.

For each shipped planning scenario and planner, over ``--seeds`` seeds: success rate, median
time to the first solution, median path duration after the time limit, and the best duration
of one long SST run (``--long`` times the time limit) as reference. Prints a table; timing
figures live here, never in tests. Run:

    PYTHONPATH=. python benchmarks/bench_planning.py [--seeds 20] [--time-limit 10]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planners import ompl_adapter as oa  # noqa: E402
from planners import plan as pp  # noqa: E402
from stable_transport.errors import PlanningFailed  # noqa: E402
from stable_transport.scenario import load_scenario  # noqa: E402

SCENARIOS = {"open floor": "open_floor.yaml", "corridor": "corridor.yaml",
             "warehouse": "warehouse.yaml", "blocked goal": "blocked_goal.yaml"}


def _median(xs):
    return statistics.median(xs) if xs else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--long", type=float, default=6.0, help="long SST run: this x time limit")
    ap.add_argument("--planners", default=",".join(oa.available_planners()))
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    args = ap.parse_args(argv)
    print(f"binding: {oa.BINDING}; time limit {args.time_limit:g} s "
          f"(= {int(args.time_limit * pp.NOMINAL_RATE)} propagation steps); "
          f"{args.seeds} seeds", flush=True)
    print(f"{'scenario':<13} {'planner':<8} {'success':>8} {'t_first med':>12} "
          f"{'t_plan med':>11} {'duration med':>13} {'best':>8} {'long SST':>9}", flush=True)
    for label in args.scenarios.split(","):
        sc = load_scenario(ROOT / "scenarios" / SCENARIOS[label])
        ref = float("nan")
        if "sst" in args.planners.split(",") and "sst" in oa.available_planners():
            try:
                r = pp.plan(sc, planner="sst", time_limit=args.long * args.time_limit, seed=1)
                ref = r.trajectory.duration
            except PlanningFailed:
                pass
        for name in args.planners.split(","):
            ok, first, total, dur = 0, [], [], []
            for seed in range(1, args.seeds + 1):
                t0 = time.perf_counter()
                try:
                    r = pp.plan(sc, planner=name, time_limit=args.time_limit, seed=seed)
                except PlanningFailed:
                    total.append(time.perf_counter() - t0)
                    continue
                ok += 1
                first.append(r.first_solution_time if r.first_solution_time is not None
                             else r.planning_time)
                total.append(r.planning_time)
                dur.append(r.trajectory.duration)
            best = min(dur) if dur else float("nan")
            print(f"{label:<13} {name:<8} {100 * ok / args.seeds:>7.0f}% "
                  f"{_median(first):>11.2f}s {_median(total):>10.2f}s {_median(dur):>12.1f}s "
                  f"{best:>7.1f}s {ref:>8.1f}s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
