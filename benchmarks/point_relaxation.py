"""How much of a map's ratio is the footprint, and how much is turning? (issue 22, the bound gaps)

A diagnostic for lower-bound work. Every certificate of the bound prices the frame origin among
the obstacles grown by the inscribed radius (``bounds.inscribed_radius``); none sees more of the
footprint than that disc. This script plans each map twice with the same seed and limit: once
with the assembly, once with the footprint replaced by a regular octagon inscribed in that disc
(the certified control set, the speeds and the grid resolution unchanged). The relaxed plan is
a feasible motion of the relaxed problem, so its duration is an upper estimate of what a perfect
bound of the origin-and-disc kind could prove:

- ``relaxed / bound`` near the plan's ratio: the footprint costs little; the gap is the turning
  among the obstacles, which a sharper origin certificate could price;
- ``plan / relaxed`` well above 1: the footprint (or a route only the disc can take) makes the
  gap, and no certificate of the origin alone closes it.

It prints one row per map: both durations, the run's bound and the three ratios. Not a bound:
the relaxed plan is a plan, as good as the planner's search and shortening. The footprint is
swapped inside the planner (``plan.assembly_bodies``) for this process only.

    python benchmarks/point_relaxation.py [--maps random_polygons,warehouse_uturn]
        [--time-limit 30] [--seed 1]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from stable_transport.planners import bounds, collision
from stable_transport.planners import plan as plan_mod
from stable_transport.scenario import load_scenario

MAPS = Path(__file__).parent / "maps"


def _disc_footprint(assembly):
    """The octagon inscribed in the disc of the inscribed radius about the origin."""
    r = bounds.inscribed_radius(collision.assembly_bodies(assembly))
    a = 2 * math.pi * np.arange(8) / 8
    return (max(r, 1e-3) * np.column_stack([np.cos(a), np.sin(a)]),)


def _run(sc, *, relaxed: bool, time_limit: float, seed: int):
    real_bodies, real_size = plan_mod.assembly_bodies, plan_mod._size
    if relaxed:  # the disc's footprint; the size (grid, steps, clearance) of the assembly
        size = real_size(real_bodies(sc.assembly))
        plan_mod.assembly_bodies = _disc_footprint
        plan_mod._size = lambda _bodies: size
    try:
        return plan_mod.plan(sc, time_limit=time_limit, seed=seed)
    finally:
        plan_mod.assembly_bodies, plan_mod._size = real_bodies, real_size


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="random_polygons,warehouse_uturn")
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    print(f"{'map':18s} {'plan s':>8s} {'relaxed s':>9s} {'bound s':>8s} "
          f"{'plan/bound':>10s} {'relaxed/bound':>13s} {'plan/relaxed':>12s}")
    for name in args.maps.split(","):
        sc = load_scenario(MAPS / f"{name}.yaml")
        real = _run(sc, relaxed=False, time_limit=args.time_limit, seed=args.seed)
        disc = _run(sc, relaxed=True, time_limit=args.time_limit, seed=args.seed)
        d_real = float(real.trajectory.durations.sum())
        d_disc = float(disc.trajectory.durations.sum())
        lb = real.lower_bound.duration
        print(f"{name:18s} {d_real:8.2f} {d_disc:9.2f} {lb:8.2f} {d_real / lb:10.3f} "
              f"{d_disc / lb:13.3f} {d_real / d_disc:12.3f}", flush=True)


if __name__ == "__main__":
    main()
