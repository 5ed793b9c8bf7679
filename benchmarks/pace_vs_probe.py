"""What the plan's reserve sees of the machine's load: the old probe against the pace.

Run it on a loaded machine (for instance beside ``python -c "while True: pass"`` x 3 on 2
cores). It prints two ratios to the work's CPU cost:

- the old reserve probe: the median of three one-step collision re-checks, timed with the wall
  clock (each takes a fraction of a millisecond, so it runs inside one scheduler time slice);
- the pace (:class:`stable_transport.planners.pace.Pace`): wall seconds per CPU second of this
  process over 3 s of busy work, which is what the end of a run is stretched by.

    python benchmarks/pace_vs_probe.py
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

import numpy as np

from stable_transport import control_set as csm
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.planners.pace import Pace
from stable_transport.scenario import load_scenario

MAP = Path(__file__).parent / "maps" / "parking.yaml"


def main() -> None:
    sc = load_scenario(MAP)
    spec = sc.planning
    cs = plan_mod.cached_control_set(sc.assembly, spec.speed_linear, spec.speed_angular)
    bodies = assembly_bodies(sc.assembly)
    size = plan_mod._size(bodies)
    world = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * size)
    step = plan_mod.STEP_FRACTION * size / (spec.speed_linear
                                            + spec.speed_angular * world.radius)
    tw = csm.scale_to_speed(cs.translations(1), cs.speed_linear, cs.speed_angular)[0]
    start = np.asarray(spec.start, float)

    def median_of_three() -> float:
        ts = []
        for _ in range(3):
            t0 = time.perf_counter()
            world.motion_clear(start, tw, step)
            ts.append(time.perf_counter() - t0)
        return sorted(ts)[1]

    for _ in range(50):  # warm
        median_of_three()
    n, c0 = 2000, time.process_time()
    for _ in range(n):
        world.motion_clear(start, tw, step)
    cpu_each = (time.process_time() - c0) / n
    pace, probes = Pace(0.5), []
    t_end = time.perf_counter() + 3.0
    while time.perf_counter() < t_end:
        probes.append(median_of_three() / cpu_each)
        x = 0
        for i in range(20_000):  # other work between the probes, as in a run
            x += i
    probes.sort()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs: old probe / CPU "
          f"cost median {statistics.median(probes):.2f} (90th percentile "
          f"{probes[int(0.9 * len(probes))]:.2f}); pace {pace():.2f}")


if __name__ == "__main__":
    main()
