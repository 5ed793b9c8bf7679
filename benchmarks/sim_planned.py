"""Planned trajectories in MuJoCo (issue 5): plan every shipped planning scenario, then
execute the trajectory in simulation and report whether the assembly stayed together.

Run: ``python benchmarks/sim_planned.py [--seed 1] [--planner sst]`` (prints a table).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from planners.plan import plan  # noqa: E402
from stable_transport import simulation as sim  # noqa: E402
from stable_transport.errors import PlanningFailed  # noqa: E402
from stable_transport.scenario import load_scenario  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--planner", default=None)
    ap.add_argument("--time-limit", type=float, default=None)
    args = ap.parse_args(argv)
    print(f"{'scenario':28s} {'found':>5s} {'duration':>9s} {'min margin':>10s} "
          f"{'assembled':>9s} {'max drift':>10s} {'threshold':>9s}  failure")
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        sc = load_scenario(path)
        if sc.planning is None:
            continue
        with tempfile.TemporaryDirectory() as out:
            try:
                res = plan(sc, planner=args.planner, time_limit=args.time_limit, seed=args.seed,
                           out_dir=out)
            except PlanningFailed:
                print(f"{path.stem:28s} {'no':>5s}")
                continue
            times, poses, twists = sim.read_trajectory_csv(Path(out) / "trajectory.csv")
        t0 = time.perf_counter()
        sm = sim.build_model(sc.assembly, sc.units)
        outcome = sim.assess(sim.simulate(sm, sim.trajectory_motion(sm, times, poses, twists)),
                             sc.assembly)
        thr = sim.SimConfig().drift_ratio * sim.assembly_size(sc.assembly)
        unit = sc.units.get("length", "")
        print(f"{path.stem:28s} {'yes':>5s} {res.trajectory.duration:8.1f}s "
              f"{res.trajectory.min_margin:10.3f} {str(outcome.assembled):>9s} "
              f"{outcome.max_drift:7.3f} {unit:2s} {thr:6.3f} {unit:2s}  "
              f"{outcome.failure or '-'}  ({time.perf_counter() - t0:.1f} s simulated)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
