"""Planned trajectories in MuJoCo (issues 5 and 9): plan every shipped planning scenario, then
execute the trajectory in simulation with both support models (``coulomb``, the default, and
the former ``contact`` floor) and report whether the assembly stayed together. Target (issue 9):
every planned trajectory of a *frictional* planning scenario (``friction_open_floor.yaml``)
stays assembled.

Run: ``python benchmarks/sim_planned.py [--seeds 1 2 3] [--planner sst]`` (prints a table).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stable_transport import simulation as sim  # noqa: E402
from stable_transport.errors import PlanningFailed  # noqa: E402
from stable_transport.planners.plan import plan  # noqa: E402
from stable_transport.scenario import load_scenario  # noqa: E402
from stable_transport.trajectory import read_trajectory  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--planner", default=None)
    ap.add_argument("--time-limit", type=float, default=None)
    args = ap.parse_args(argv)
    models = {"coulomb": sim.DEFAULT_CONFIG, "contact": sim.CONTACT_FLOOR}
    print(f"{'scenario':26s} {'mu':>4s} {'seed':>4s} {'found':>5s} {'duration':>9s} "
          f"{'min margin':>10s} " + " ".join(f"{m + ' drift/thr':>18s}" for m in models)
          + "  failures")
    frictional = []
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        sc = load_scenario(path)
        if sc.planning is None:
            continue
        mu = max((c.mu for c in sc.assembly.contacts), default=0.0)
        for seed in args.seeds:
            with tempfile.TemporaryDirectory() as out:
                try:
                    res = plan(sc, planner=args.planner, time_limit=args.time_limit, seed=seed,
                               out_dir=out)
                except PlanningFailed:
                    print(f"{path.stem:26s} {mu:4.2g} {seed:4d} {'no':>5s}")
                    continue
                tf = read_trajectory(Path(out) / "trajectory.csv", assembly=sc.assembly,
                                     units=sc.units)
            cells, fails = [], []
            t0 = time.process_time()
            for name, cfg in models.items():
                sm = sim.build_model(sc.assembly, sc.units, cfg)
                o = sim.assess(sim.simulate(sm, sim.trajectory_motion(sm, tf.times, tf.poses,
                                                                      tf.twists)),
                               sc.assembly, cfg)
                state = "ok" if o.assembled else "BROKE"
                cells.append(f"{o.max_drift / o.drift_threshold:11.3f} {state:>6s}")
                fails.append(o.failure or "-")
                if name == "coulomb" and mu > 0:
                    frictional.append(o.assembled)
            print(f"{path.stem:26s} {mu:4.2g} {seed:4d} {'yes':>5s} "
                  f"{res.trajectory.duration:8.1f}s {res.trajectory.min_margin:10.3f} "
                  + " ".join(cells)
                  + f"  {', '.join(fails)}  ({time.process_time() - t0:.1f} s CPU)")
    if frictional:
        print(f"frictional planning scenarios, coulomb model: {sum(frictional)}/{len(frictional)} "
              f"planned trajectories stayed assembled "
              f"({'met' if all(frictional) else 'MISSED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
