"""Perturbation robustness on the paper's Fig. 9 and Fig. 11 and the stacked pair (Section VIII,
Fig. 15; issue 18): for a P translation of each, N seeded perturbations of two sizes (2 % of the
assembly size and 2 deg; 5 % and 5 deg), pushed 2 assembly sizes; fractions returned to the
nominal placement / displaced but assembled / broken, and the settling distance.

    PYTHONPATH=. nice python benchmarks/sim_perturb.py --n 20 --seed 0
"""

from __future__ import annotations

import argparse
import math
import os
import time

from stable_transport import simulation as sim
from stable_transport.labels import classify, margin
from stable_transport.scenario import load_scenario
from stable_transport.simulation.perturb import MotionSpec, perturbation_study
from stable_transport.twist import translation_twist

CASES = (("paper_fig9", 40.0), ("paper_fig11", 45.0), ("stacked_pair_friction", 55.0),
         ("stacked_pair_friction", 90.0))
"""(scenario, translation angle in degrees): the largest-margin P translation of each (5 deg
grid), and the stacked pair pushed straight at its fence (P, but nothing pushes it along)."""
SIZES = ((0.02, 2.0), (0.05, 5.0))
"""(displacement / assembly size, rotation in degrees)."""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args(argv)
    root = os.path.join(os.path.dirname(__file__), "..", "scenarios")
    print(f"{'scenario':<24} {'deg':>4} {'label':>5} {'margin':>6} {'size':>11} "
          f"{'nominal':>8} {'returned':>8} {'displaced':>9} {'broken':>6} "
          f"{'settle med/max (sizes)':>22} {'wall s':>7} workers")
    for name, deg in CASES:
        sc = load_scenario(os.path.join(root, f"{name}.yaml"))
        tw = translation_twist(math.radians(deg))
        lab, m = classify(sc.assembly, tw)[0], float(margin(sc.assembly, tw)[0])
        size = sim.assembly_size(sc.assembly)
        sm = sim.build_model(sc.assembly, sc.units)
        nominal = sim.push(sm, tw[0])[0].verdict
        for ratio, adeg in SIZES:
            t0 = time.perf_counter()
            st = perturbation_study(sc.assembly, sc.units, MotionSpec(twist=tuple(tw[0])), a.n,
                                    ratio * size, math.radians(adeg), seed=a.seed,
                                    workers=a.workers)
            s = st.summary()
            med, mx = s["settling_distance_median"], s["settling_distance_max"]
            settle = (f"{med / size:.3f}/{mx / size:.3f}" if med is not None else "-")
            tag = f"{100 * ratio:g}%,{adeg:g}deg"
            print(f"{name:<24} {deg:>4.0f} {lab:>5} {m:>6.3f} {tag:>11} "
                  f"{nominal:>8} {s['returned_count']:>8} {s['displaced_count']:>9} "
                  f"{s['broken_count']:>6} {settle:>22} {time.perf_counter() - t0:>7.1f} "
                  f"{st.workers}", flush=True)
    print(f"(n = {a.n} perturbations per row, seed {a.seed}; load {os.getloadavg()[0]:.1f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
