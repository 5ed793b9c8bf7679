"""The kernels' obstacle grid and small tiles (stop 33) against the scan over every obstacle
with tiles of 4 radii (the packing before): swept-motion checks and the lattice's first search.

For each map: the same batch of ``motion_free`` checks (every search primitive, held for two
propagation steps, from up to 1,500 random free poses; the faster of three passes) and one
lattice search from the map's start to its goal (``lattice.Search``, to its end or
``--seconds``), each packed both ways. The answers must be the same (the number of free motions
and the search's node count are printed for both); the script prints the times and their ratio
(old / new: above 1 is faster). Run it on a quiet machine::

    python benchmarks/bench_collision_grid.py [--maps intel_lab,berlin] [--seconds 8]
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
import yaml

from stable_transport.planners import collision, fastgeom, lattice
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.scenario import scenario_from_dict

MAPS = Path(__file__).resolve().parent / "maps"
OLD, NEW = (4.0, False), (collision.TILE, True)
"""(tile in radii, grid) of the packing before stop 33 and now."""


def _world(sc, tile: float, grid: bool) -> World:
    spec = sc.planning
    bodies = assembly_bodies(sc.assembly)
    real_tile, real_pack = collision.TILE, fastgeom.pack_world
    collision.TILE = tile
    fastgeom.pack_world = lambda *a, **k: real_pack(*a, grid=grid, **k)
    try:
        w = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * plan_mod._size(bodies))
        w.packed  # noqa: B018 - built inside the patch
    finally:
        collision.TILE, fastgeom.pack_world = real_tile, real_pack
    return w


def _checks(w: World, prims, step: float, poses) -> tuple[float, int]:
    g, b2 = w.packed, 2 * w.buffer
    free = [p for p in poses if not fastgeom.pose_hits(g, *p)][:1500]
    best, n_free = math.inf, 0
    for _ in range(3):
        t0 = time.perf_counter()
        n_free = sum(fastgeom.motion_free(g, b2, p[0], p[1], p[2], tw[0], tw[1], tw[2], 2 * step)
                     for p in free for tw in prims)
        best = min(best, time.perf_counter() - t0)
    return best, n_free


def _search(sc, w: World, cs, turns, pushes, step, dt, seconds):
    spec = sc.planning
    s = lattice.Search(*lattice._search_args(cs, w, turns, pushes), step=step, dt=dt,
                       start=spec.start, goal=spec.goal,
                       tol_position=spec.goal_tolerance_position,
                       tol_angle=spec.goal_tolerance_angle, size=plan_mod._size(w.bodies))
    t0 = time.perf_counter()
    r = s.run(deadline=t0 + seconds)
    return time.perf_counter() - t0, r


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", default="", help="comma-separated map names (default: all, "
                    "holdout included)")
    ap.add_argument("--seconds", type=float, default=8.0, help="cap of each lattice search")
    args = ap.parse_args(argv)
    files = sorted(MAPS.glob("*.yaml")) + sorted((MAPS / "holdout").glob("*.yaml"))
    if args.maps:
        files = [f for f in files if f.stem in args.maps.split(",")]
    lattice.warm_up()
    fastgeom.warm_up()
    print("| map | tiles old / new | checks old s | new s | ratio | lattice old s | new s | "
          "ratio | same answers |")
    print("|---|---|---|---|---|---|---|---|---|")
    for f in files:
        sc = scenario_from_dict(yaml.safe_load(f.read_text()), file=str(f))
        spec = sc.planning
        cs, _ = plan_mod._control_set_stage(sc)
        turns, pushes = plan_mod._turns_and_pushes(cs)
        prims = np.asarray(plan_mod.primitives(cs, turns, pushes), float)
        old, new = _world(sc, *OLD), _world(sc, *NEW)
        step = plan_mod.STEP_FRACTION * plan_mod._size(old.bodies) / (
            spec.speed_linear + spec.speed_angular * old.radius)
        dt = step / max(1, math.ceil(step / plan_mod.MAX_DT - 1e-9))
        rng = np.random.default_rng(0)
        (x0, y0), (x1, y1) = np.asarray(spec.workspace, float)
        poses = np.column_stack([rng.uniform(x0, x1, 4000), rng.uniform(y0, y1, 4000),
                                 rng.uniform(-math.pi, math.pi, 4000)])
        c_old, f_old = _checks(old, prims, step, poses)
        c_new, f_new = _checks(new, prims, step, poses)
        s_old, r_old = _search(sc, old, cs, turns, pushes, step, dt, args.seconds)
        s_new, r_new = _search(sc, new, cs, turns, pushes, step, dt, args.seconds)
        same = f_old == f_new and (r_old.nodes == r_new.nodes or "time" in (r_old.status,
                                                                            r_new.status))
        print(f"| {f.stem} | {int(old.packed[1])} / {int(new.packed[1])} | {c_old:.3f} | "
              f"{c_new:.3f} | {c_old / c_new:.2f} | {s_old:.3f} ({r_old.status}) | "
              f"{s_new:.3f} ({r_new.status}) | {s_old / s_new:.2f} | "
              f"{'yes' if same else 'NO'} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
