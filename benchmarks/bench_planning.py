"""Planning benchmark (issues 4 and 8): duration against a proven lower bound, beside baselines.

For each shipped planning scenario and the S-bend, over ``--seeds`` seeds at the scenarios'
own time limits (``--time-limit`` overrides), in the same run:

- **v2**: ``plan()`` as shipped (search rounds, exact-steering shortening);
- **SST alone**: the search only, for the whole limit, its path as found (the pre-issue-8
  behaviour: ``plan(..., shortening=False)``);
- **old** (with ``--old-root DIR``): the ``plan`` command of another checkout (e.g. the main
  branch before issue 8) in a subprocess, its summary's duration read back;
- **Dubins BIT***: OMPL's geometric BIT* on a Dubins state space with the certified
  heading-aligned turning radius (``ControlSet.heading_aligned_radius``), the same compiled
  collision check (the planner's grown obstacles, poses spaced so no body point moves more
  than twice the clearance buffer), the same goal pose; its duration is the path at
  ``speed.linear`` with turns slowed to ``speed.angular``.

Per scenario and method: success rate, median duration, the lower bound and the median ratio,
paths with a full loop, median time to the first solution, and propagation steps per
CPU-second of the search (``time.process_time``: robust to machine load). Also the control-set
build time on a cold cache. Timing figures live here, never in tests. Run:

    PYTHONPATH=. python benchmarks/bench_planning.py [--seeds 20] [--methods v2,sst,dubins]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from stable_transport import control_set as csm  # noqa: E402
from stable_transport.errors import PlanningFailed  # noqa: E402
from stable_transport.planners import fastgeom  # noqa: E402
from stable_transport.planners import plan as pp  # noqa: E402
from stable_transport.planners.collision import World, assembly_bodies  # noqa: E402
from stable_transport.scenario import load_scenario  # noqa: E402

SCENARIOS = {"open floor": "open_floor.yaml", "corridor": "corridor.yaml",
             "warehouse": "warehouse.yaml", "S-bend": "s_bend.yaml",
             "friction open floor": "friction_open_floor.yaml",
             "blocked goal": "blocked_goal.yaml"}
METHODS = ("v2", "sst", "dubins")


def _median(xs):
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return statistics.median(xs) if xs else float("nan")


def cold_build_time(sc) -> float:
    """The control set built on an empty cache (a fresh process would pay this once)."""
    spec = sc.planning
    with tempfile.TemporaryDirectory() as d:
        old = os.environ.get("STABLE_TRANSPORT_CACHE")
        os.environ["STABLE_TRANSPORT_CACHE"] = d
        csm._MEMO.clear()
        try:
            t0 = time.perf_counter()
            pp.cached_control_set(sc.assembly, spec.speed_linear, spec.speed_angular,
                                  sc.content_hash, min_margin=spec.min_margin)
            return time.perf_counter() - t0
        finally:
            if old is None:
                os.environ.pop("STABLE_TRANSPORT_CACHE", None)
            else:
                os.environ["STABLE_TRANSPORT_CACHE"] = old


def dubins_baseline(sc, seed: int, limit: float) -> dict:
    """Geometric BIT* on a Dubins space (module docstring); duration or None."""
    import ompl  # noqa: PLC0415

    if callable(getattr(ompl, "dll_loader", None)):
        ompl.dll_loader = lambda lib, path: None
    from ompl import base as ob  # noqa: PLC0415
    from ompl import geometric as og  # noqa: PLC0415
    from ompl import util as ou  # noqa: PLC0415

    spec = sc.planning
    cs = pp.cached_control_set(sc.assembly, spec.speed_linear, spec.speed_angular,
                               sc.content_hash, min_margin=spec.min_margin)
    radius, d = cs.heading_aligned_radius()
    alpha = math.atan2(d[1], d[0])  # the Dubins heading is the body direction d
    bodies = assembly_bodies(sc.assembly)
    size = pp._size(bodies)
    world = World(spec.workspace, tuple(spec.obstacles), bodies, pp.CLEARANCE_FRACTION * size)
    g = world.packed
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    space = ob.DubinsStateSpace(radius)
    b = ob.RealVectorBounds(2)
    for i in range(2):
        b.setLow(i, float(spec.workspace[0][i]))
        b.setHigh(i, float(spec.workspace[1][i]))
    space.setBounds(b)
    ss = og.SimpleSetup(space)

    def valid(s):
        return not fastgeom.pose_hits(g, s.getX(), s.getY(), s.getYaw() - alpha)

    ss.setStateValidityChecker(ob.StateValidityCheckerFn(valid))
    si = ss.getSpaceInformation()
    spacing = 2 * world.buffer / (1 + world.radius / radius)
    si.setStateValidityCheckingResolution(spacing / space.getMaximumExtent())

    def state(p):
        s = ob.State(space)
        s().setX(float(p[0]))
        s().setY(float(p[1]))
        s().setYaw(float(p[2]) + alpha)
        return s

    ss.setStartAndGoalStates(state(spec.start), state(spec.goal),
                             0.5 * spec.goal_tolerance_position)
    ss.setPlanner(og.BITstar(si))
    ss.setup()
    t0 = time.perf_counter()
    ss.solve(limit)
    wall = time.perf_counter() - t0
    if not ss.haveExactSolutionPath():
        return {"duration": None, "wall": wall}
    path = ss.getSolutionPath()
    path.interpolate(4000)
    pts = np.array([[path.getState(i).getX(), path.getState(i).getY(),
                     path.getState(i).getYaw()] for i in range(path.getStateCount())])
    ds = np.hypot(*np.diff(pts[:, :2], axis=0).T)
    dpsi = np.abs((np.diff(pts[:, 2]) + math.pi) % (2 * math.pi) - math.pi)
    dur = float(np.sum(np.maximum(ds / spec.speed_linear, dpsi / spec.speed_angular)))
    heading = np.concatenate([[0.0], np.cumsum((np.diff(pts[:, 2]) + math.pi)
                                               % (2 * math.pi) - math.pi)])
    loops = int(math.floor((heading.max() - heading.min() + math.radians(1)) / (2 * math.pi)))
    return {"duration": dur, "wall": wall, "loops": loops, "radius": radius}


def old_plan(root: str, scenario: Path, seed: int, limit: float | None) -> dict:
    """The ``plan`` command of the checkout at ``root`` (a subprocess); its duration."""
    import re  # noqa: PLC0415
    import subprocess  # noqa: PLC0415

    env = dict(os.environ, PYTHONPATH=root, PYTHONDONTWRITEBYTECODE="1")
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "stable_transport", "plan", str(scenario), "--out", d,
               "--seed", str(seed)]
        if limit is not None:
            cmd += ["--time-limit", str(limit)]
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=root)
        wall = time.perf_counter() - t0
        m = re.search(r"duration: ([0-9.]+) s", out.stdout)
        f = re.search(r"first solution after ([0-9.]+) s", out.stdout)
        if out.returncode != 0 or not m:
            return {"duration": None, "wall": wall}
        csv_path = Path(d) / "trajectory.csv"
        lines = csv_path.read_text().splitlines() if csv_path.exists() else []
    col = lines[0].split(",").index("theta") if lines else 0
    rows = [{"theta": ln.split(",")[col]} for ln in lines[1:]]
    th = np.array([float(r["theta"]) for r in rows]) if rows else np.zeros(1)
    un = np.concatenate([[0.0], np.cumsum((np.diff(th) + math.pi) % (2 * math.pi) - math.pi)])
    loops = int(math.floor((un.max() - un.min() + math.radians(1)) / (2 * math.pi)))
    return {"duration": float(m.group(1)), "wall": wall, "loops": loops,
            "first": float(f.group(1)) if f else None}


def run_method(sc, method: str, seed: int, limit: float | None, old_root=None) -> dict:
    t0 = time.perf_counter()
    if method == "old":
        return old_plan(old_root, sc.path, seed, limit)
    if method == "dubins":
        return dubins_baseline(sc, seed, limit or sc.planning.time_limit)
    try:
        r = pp.plan(sc, seed=seed, time_limit=limit, shortening=(method == "v2"))
    except PlanningFailed:
        return {"duration": None, "wall": time.perf_counter() - t0}
    return {"duration": r.duration, "wall": time.perf_counter() - t0, "loops": r.loops,
            "first": r.first_solution_time, "rate": r.propagations / max(r.search_cpu_time,
                                                                          1e-9),
            "planning": r.total_time, "bound": r.lower_bound.duration, "stopped": r.stopped_by}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--time-limit", type=float, default=None,
                    help="override every scenario's planning.time_limit")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--old-root", help="a checkout whose plan command is the 'old' method")
    args = ap.parse_args(argv)
    fastgeom.warm_up()
    load = os.getloadavg()[0]
    print(f"{args.seeds} seeds; time limits: "
          f"{'scenario defaults' if args.time_limit is None else f'{args.time_limit:g} s'}; "
          f"load average {load:.1f} on {os.cpu_count()} cores", flush=True)
    print(f"{'scenario':<13} {'method':<7} {'ok':>4} {'duration':>9} {'bound':>8} {'ratio':>6} "
          f"{'loops':>5} {'t_first':>8} {'steps/cpu-s':>11} {'wall':>6}", flush=True)
    for label in args.scenarios.split(","):
        sc = load_scenario(ROOT / "scenarios" / SCENARIOS[label])
        spec = sc.planning
        build = cold_build_time(sc)
        lb = pp.lower_bound(bodies=assembly_bodies(sc.assembly), obstacles=spec.obstacles,
                            start=spec.start, goal=spec.goal,
                            tol_position=spec.goal_tolerance_position,
                            tol_angle=spec.goal_tolerance_angle,
                            speed_linear=spec.speed_linear, speed_angular=spec.speed_angular,
                            workspace=spec.workspace)
        for method in args.methods.split(","):
            if method == "old" and not args.old_root:
                continue
            rows = [run_method(sc, method, seed, args.time_limit, args.old_root)
                    for seed in range(1, args.seeds + 1)]
            durs = [r["duration"] for r in rows if r["duration"] is not None]
            ok = len(durs)
            med = _median(durs)
            ratio = _median([d / lb.duration for d in durs]) if lb.duration > 0 else math.nan
            loops = sum(1 for r in rows if r.get("loops"))
            first = _median([r.get("first") for r in rows])
            rate = _median([r.get("rate") for r in rows])
            wall = _median([r["wall"] for r in rows])
            print(f"{label:<13} {method:<7} {ok:>4} {med:>8.2f}s {lb.duration:>7.2f}s "
                  f"{ratio:>6.3f} {loops:>5} {first:>7.2f}s {rate:>11.0f} {wall:>5.1f}s",
                  flush=True)
        print(f"{'':<13} control set cold build {build:.2f} s; lower bound: origin path "
              f"{lb.path_time:.2f} s, heading {lb.heading_time:.2f} s, gates "
              f"{lb.gate_time:.2f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
