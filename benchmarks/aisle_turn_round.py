"""Can the assembly turn round inside a warehouse aisle? (issue 22, the U-turn's bound gap)

The warehouse U-turn query (``maps/warehouse_uturn.yaml``) starts in a 41 cm aisle heading
down. Its lower bound's origin path runs *up* the aisle and over the shelf (278 cm), while every
plan goes down and round (64-66 s). This script asks the planner for the turn-round alone: the
same map and start, the goal a little *above* the start, heading up. A plan that ends there has
turned round inside the aisle, so the bound's route is not excluded by the turning radius and
the footprint; what it misses is what turning round costs. It prints the plan's duration,
length and loops, and the origin's displacement for comparison.

    python benchmarks/aisle_turn_round.py [--time-limit 60] [--seeds 1-2] [--out DIR]
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import yaml
from bench_public_maps import parse_seeds  # this directory's benchmark (run as a script)

from stable_transport.planners import plan as plan_mod
from stable_transport.scenario import scenario_from_dict

MAP = Path(__file__).parent / "maps" / "warehouse_uturn.yaml"
GOAL = [172.0, 340.0, 90.0]
"""In the start's aisle, 31 cm above the start, heading up (degrees, as typed in YAML)."""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--seeds", default="1-2")
    ap.add_argument("--out", type=Path, default=None, help="write each run's files here")
    args = ap.parse_args()
    data = yaml.safe_load(MAP.read_text())
    data["planning"]["goal"] = GOAL
    sc = scenario_from_dict(data, file=f"{MAP} (goal {GOAL})")
    start = np.asarray(sc.planning.start, float)
    shift = math.hypot(GOAL[0] - start[0], GOAL[1] - start[1])
    print(f"start {start[:2].round(2).tolist()} heading {math.degrees(start[2]):.0f} deg, "
          f"goal {GOAL[:2]} heading {GOAL[2]:.0f} deg: displacement {shift:.1f} cm")
    for seed in parse_seeds(args.seeds):
        out = args.out / f"seed{seed}" if args.out else None
        r = plan_mod.plan(sc, time_limit=args.time_limit, seed=seed, out_dir=out)
        t = r.trajectory
        print(f"seed {seed}: {r.planner}, duration {t.duration:.2f} s, length {t.length:.1f} cm, "
              f"loops {r.loops}, bound {r.lower_bound.duration:.2f} s, "
              f"timed part {r.planning_time:.2f} s")


if __name__ == "__main__":
    main()
