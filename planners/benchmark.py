"""``stable-transport benchmark``: OMPL planners on scenarios, recorded the way OMPL records them.

Each scenario is one experiment; each (planner, run) one
:class:`~stable_transport.planners.benchmark_db.RunRecord`
from one call of :func:`stable_transport.planners.plan.plan` with seed ``seed + run`` (every
planner sees the
same seeds, so runs pair up; with ``steps`` (``--steps``, else each scenario's ``planning.steps``)
the budget is counted in propagation steps, so a run repeats exactly apart from the measured
times; with a time limit alone a run depends on the machine's speed). Outputs (one set, through
:func:`stable_transport.outputs.output_set`):

- ``<experiment>.log``: OMPL's benchmark log, one per scenario (``ompl_benchmark_statistics.py
  *.log -d x.db`` turns them into a database, also merged with other OMPL benchmarks);
- ``benchmark.db``: the SQLite database Planner Arena opens
(:mod:`stable_transport.planners.benchmark_db`);
- ``summary.csv`` and ``benchmark.png``: per scenario and planner, for readers without
  Planner Arena (:mod:`stable_transport.planners.benchmark_report`).

Run properties: OMPL's (``time`` planning time in s, ``memory`` resident MB after the run,
``status``, ``solved``, ``approximate solution``, ``solution difference``, ``solution length``
(distance travelled by the assembly frame, scenario units), ``solution clearance`` (least
distance of the pusher and parts to an obstacle or wall at the trajectory's rows), ``solution
segments``, ``correct solution``, ``graph states``, ``graph motions``) and ours
(``duration`` travel time in s, ``lower bound``, ``certified``, ``min margin``, ``first solution
time``, ``propagations``, ``control switches``, ``random seed``, and with ``--simulate``
``simulated assembled`` and ``simulated max drift``). ``graph states`` and ``graph motions``
are the planner's graph size after the solve (OMPL's ``PlannerData``), when the planner
reports it (``PlanResult.graph_states`` / ``graph_motions``), NULL otherwise.

Progress: SST's anytime cost (the path duration) goes into the ``progress`` table as ``best
cost``, sampled at a fixed interval (``PROGRESS_INTERVAL``, OMPL's ``timeBetweenUpdates``)
from the start of planning to its end, NULL before the first solution (OMPL's ``inf``), as
``ompl::tools::Benchmark``'s sampling thread records it: Planner Arena's smoothed curve then
follows the step function (it never dips below the proven bound).

The scenario's numbers (parts, obstacles, workspace, tolerances, speeds, margin;
:func:`scenario_parameters`) are written into the experiment's ``setup`` text, not as
experiment parameters (extra ``experiments`` columns): Planner Arena 1.0's Progress tab
filters its progress rows on every experiment parameter it has not selected
(``ColumnNotFoundError``), so a database with parameters cannot show progress there.
"""

from __future__ import annotations

import math
import os
import platform
import re
import socket
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stable_transport.errors import PlanningFailed, ScenarioError, UsageError

from .benchmark_db import STATUS_VALUE, Experiment, RunRecord

OMPL_NAMES = {"sst": "control_SST", "rrt": "control_RRT", "kpiece1": "control_KPIECE1",
              "est": "control_EST"}
"""``"control_" + planner->getName()``: what ``ompl::tools::Benchmark`` calls these planners
(Planner Arena shows them without the prefix, next to OMPL's own runs of the same planners)."""

RUN_PROPERTIES = {
    # OMPL's (ompl::tools::Benchmark, control planners)
    "time": "REAL", "memory": "REAL", "status": "ENUM", "solved": "BOOLEAN",
    "approximate solution": "BOOLEAN", "solution difference": "REAL",
    "solution length": "REAL", "solution clearance": "REAL", "solution segments": "INTEGER",
    "correct solution": "BOOLEAN", "graph states": "INTEGER", "graph motions": "INTEGER",
    # ours
    "duration": "REAL", "lower bound": "REAL", "certified": "BOOLEAN", "min margin": "REAL",
    "first solution time": "REAL", "propagations": "INTEGER", "control switches": "INTEGER",
    "random seed": "INTEGER",
}
"""Run properties; no column name (spaces as underscores) repeats one of ``experiments``, so
SQL joins of ``runs`` and ``experiments`` need no qualified names."""
SIM_PROPERTIES = {"simulated assembled": "BOOLEAN", "simulated max drift": "REAL"}
PROGRESS_PROPERTIES = {"best cost": "REAL", "time": "REAL"}
"""SST's progress property in OMPL (``best cost REAL``; here the path duration) and the time."""
PROGRESS_INTERVAL = 0.05
"""Seconds between progress samples: ``ompl::tools::Benchmark::Request::timeBetweenUpdates``'s
default."""
ANYTIME = ("sst",)
"""Planners whose cost improves until the time limit: they get progress samples."""


@dataclass(frozen=True)
class BenchmarkCase:
    """One scenario to benchmark: its experiment name (one word), file and loaded scenario."""

    name: str
    path: str
    scenario: object


# --- values read from the planner's result ------------------------------------------------------

def result_lower_bound(result) -> float | None:
    """The proven lower bound on the duration of any path for the query
    (``PlanResult.lower_bound``, :mod:`stable_transport.planners.bounds`); None (NULL) when not
    finite."""
    lb = result.lower_bound
    return float(lb.duration) if lb is not None and math.isfinite(lb.duration) else None


def result_cost_progress(result) -> list[tuple[float, float]]:
    """The planner's anytime curve ``[(time s, best duration), ...]``
    (``PlanResult.cost_progress``: every improvement of the search rounds and the
    shortening), ending with the final duration at the end of planning."""
    v = [(float(t), float(c)) for t, c in result.cost_progress]
    end = (float(result.planning_time), float(result.trajectory.duration))
    if not v or v[-1][1] != end[1]:
        v.append(end)
    return v


def fixed_interval_progress(curve, end: float, interval: float = PROGRESS_INTERVAL,
                            ) -> list[tuple[float, float | None]]:
    """``[(t, best cost at t), ...]`` at ``t = interval, 2 interval, ...`` up to ``end`` and at
    ``end`` itself, from the improvements ``curve`` (``[(time, cost), ...]``, any order): the
    least cost found by then, None before the first (what OMPL's sampling thread reads from
    the planner's ``best cost`` property every ``timeBetweenUpdates``)."""
    pts = sorted((float(t), float(c)) for t, c in curve)
    end = float(end)
    n = int(math.floor(end / interval + 1e-9)) if end > 0 and math.isfinite(end) else 0
    times = [k * interval for k in range(1, n + 1)]
    if not times or end - times[-1] > 1e-9:
        times.append(max(end, 0.0))
    out, best, j = [], math.inf, 0
    for t in times:
        while j < len(pts) and pts[j][0] <= t + 1e-12:
            best = min(best, pts[j][1])
            j += 1
        out.append((t, best if math.isfinite(best) else None))
    return out


def result_progress(result) -> list[tuple[float, float | None]]:
    """The run's progress samples: the planner's own fixed-interval samples
    (``PlanResult.progress_samples``, ``(time, best duration or None)``) when it takes them,
    else :func:`fixed_interval_progress` of its improvements (:func:`result_cost_progress`)
    to the end of planning."""
    own = getattr(result, "progress_samples", None)
    end = float(result.planning_time)
    if own:  # the planner's samples (they may run past the timed part: the outputs), on the
        # grid of the run's own time, as OMPL's thread sees them
        curve = [(float(t), float(c)) for t, c in own
                 if c is not None and math.isfinite(float(c)) and float(t) <= end + 1e-12]
        return fixed_interval_progress(curve + result_cost_progress(result)[-1:], end)
    return fixed_interval_progress(result_cost_progress(result), end)


def _graph_size(result, name: str) -> int | None:
    """``PlanResult.graph_states`` / ``graph_motions`` (an int, or None: not reported)."""
    value = getattr(result, name, None)
    return None if value is None else int(value)


def failure_status(err: PlanningFailed) -> int:
    """OMPL status value of a failed run: the planner's own status ("Timeout", "Approximate
    solution", ...); a path our re-check refused (certificate, collision, goal) or a query
    without P motions is "Unknown status" (0)."""
    return STATUS_VALUE.get(str(err.status), 0)


def simulate_result(result, scenario, cache: dict) -> tuple[bool, float]:
    """Replay the planned trajectory in MuJoCo: ``(assembled, max drift)`` (the physics
    helper's simulator; one adapter so its new package layout is wired in one place)."""
    from stable_transport import simulation as sim  # noqa: PLC0415 (MuJoCo only with --simulate)

    key = (scenario.content_hash, repr(sorted(dict(scenario.units or {}).items())))
    sm = cache.get(key)
    if sm is None:
        sm = cache[key] = sim.build_model(scenario.assembly, dict(scenario.units or {}))
    rows = result.trajectory.sample()
    poses = np.column_stack([rows["x"], rows["y"], rows["theta"]])
    twists = np.column_stack([rows["vx"], rows["vy"], rows["w"]])
    outcome = sim.assess(sim.simulate(sm, sim.trajectory_motion(sm, rows["t"], poses, twists)),
                         scenario.assembly)
    return bool(outcome.assembled), float(outcome.max_drift)


def planner_settings(planner: str) -> dict[str, str]:
    """The planner's fixed settings (``plannerConfigs.settings``):
    :mod:`stable_transport.planners.plan`'s
    documented constants."""
    from . import plan as pp  # noqa: PLC0415

    names = {"goal_bias": "GOAL_BIAS", "control_attempts": "CONTROL_ATTEMPTS",
             "clearance_fraction": "CLEARANCE_FRACTION", "step_fraction": "STEP_FRACTION",
             "max_dt": "MAX_DT", "max_segment_fraction": "MAX_SEGMENT_FRACTION",
             "connect_radius": "CONNECT_RADIUS"}
    if planner == "sst":
        names.update(selection_radius_fraction="SST_SELECTION",
                     pruning_radius_fraction="SST_PRUNING")
    return {key: repr(getattr(pp, attr)) for key, attr in names.items()}


# --- geometry of a result -----------------------------------------------------------------------

def trajectory_clearance(trajectory, scenario) -> float:
    """Least distance of any body (pusher and parts) to the obstacles and the workspace walls
    over the trajectory's sampled rows (scenario units; one batched shapely call per body)."""
    import shapely  # noqa: PLC0415

    from stable_transport import se2  # noqa: PLC0415

    from .collision import assembly_bodies  # noqa: PLC0415

    spec = scenario.planning
    rows = trajectory.sample()
    poses = np.column_stack([rows["x"], rows["y"], rows["theta"]])
    ws = np.asarray(spec.workspace, float)
    obstacles = shapely.union_all([shapely.Polygon(o) for o in spec.obstacles]) \
        if len(spec.obstacles) else None
    best = math.inf
    for body in assembly_bodies(scenario.assembly):
        pts = se2.apply(poses, body)  # (N, k, 2)
        walls = np.minimum(pts - ws[0], ws[1] - pts).min()
        best = min(best, float(walls))
        if obstacles is not None:
            polys = shapely.polygons(pts)
            best = min(best, float(np.min(shapely.distance(polys, obstacles))))
    return best


# --- one run ----------------------------------------------------------------------------------

def _memory_mb() -> float | None:
    """Resident memory of this process in MB (OMPL's ``getProcessMemoryUsage``)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError, AttributeError):
        try:
            import resource  # noqa: PLC0415

            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
            return rss / 2**20 if sys.platform == "darwin" else rss / 2**10
        except (ImportError, OSError):
            return None


def run_once(case: BenchmarkCase, planner: str, *, time_limit: float | None, seed: int,
             steps: int | None = None, simulate: bool = False,
             sim_cache: dict | None = None) -> RunRecord:
    """Plan once and record it; a failed plan is a run too (``solved`` 0)."""
    from .plan import plan  # noqa: PLC0415

    t0 = time.perf_counter()
    try:
        result = plan(case.scenario, planner=planner, time_limit=time_limit, seed=seed,
                      steps=steps)
    except PlanningFailed as err:
        wall = time.perf_counter() - t0
        status = failure_status(err)
        props = {"time": wall, "memory": _memory_mb(), "status": status, "solved": False,
                 "approximate solution": status == STATUS_VALUE["Approximate solution"],
                 "certified": False if err.status == "certificate" else None,
                 "random seed": seed}
        progress = tuple({"time": t, "best cost": None} for t, _ in
                         fixed_interval_progress((), wall)) if planner in ANYTIME else ()
        return RunRecord(OMPL_NAMES[planner], props, progress)
    traj = result.trajectory
    props = {
        "time": result.planning_time, "memory": _memory_mb(),
        "status": STATUS_VALUE["Exact solution"], "solved": True,
        "approximate solution": False, "solution difference": 0.0,
        "solution length": traj.length,
        "solution clearance": trajectory_clearance(traj, case.scenario),
        "solution segments": traj.n_segments, "correct solution": True,
        "graph states": _graph_size(result, "graph_states"),
        "graph motions": _graph_size(result, "graph_motions"),
        "duration": traj.duration, "lower bound": result_lower_bound(result),
        "certified": traj.certified, "min margin": traj.min_margin,
        "first solution time": result.first_solution_time,
        "propagations": result.propagations, "control switches": traj.switches,
        "random seed": seed,
    }
    if simulate:
        ok, drift = simulate_result(result, case.scenario, {} if sim_cache is None
                                    else sim_cache)
        props.update({"simulated assembled": ok, "simulated max drift": drift})
    progress = tuple({"time": t, "best cost": c} for t, c in result_progress(result)) \
        if planner in ANYTIME else ()
    return RunRecord(OMPL_NAMES[planner], props, progress)


# --- the experiment ----------------------------------------------------------------------------

def experiment_name(path: str, taken: set[str]) -> str:
    """One word from the scenario's file name, unique among ``taken`` (which it joins)."""
    stem = re.sub(r"[^A-Za-z0-9_]", "_", Path(path).stem) or "scenario"
    if not stem[0].isalpha():
        stem = "s_" + stem
    name, k = stem, 2
    while name in taken:
        name, k = f"{stem}_{k}", k + 1
    taken.add(name)
    return name


_METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def scenario_parameters(scenario) -> dict[str, tuple[str, object]]:
    """The query's numbers, ``name -> (type, value)``: lines ``scenario parameter name = value``
    of the experiment's setup text (module docstring: not ``experiments`` columns)."""
    spec = scenario.planning
    ws = np.asarray(spec.workspace, float)
    start, goal = np.asarray(spec.start, float), np.asarray(spec.goal, float)
    out = {
        "n_parts": ("INTEGER", scenario.assembly.n_parts),
        "n_obstacles": ("INTEGER", len(spec.obstacles)),
        "workspace_width": ("REAL", float(ws[1, 0] - ws[0, 0])),
        "workspace_height": ("REAL", float(ws[1, 1] - ws[0, 1])),
        "start_goal_distance": ("REAL", float(np.hypot(*(goal[:2] - start[:2])))),
        "goal_tolerance": ("REAL", float(spec.goal_tolerance_position)),
        "goal_tolerance_deg": ("REAL", math.degrees(spec.goal_tolerance_angle)),
        "speed_linear": ("REAL", float(spec.speed_linear)),
        "speed_angular_deg": ("REAL", math.degrees(spec.speed_angular)),
        "required_margin": ("REAL", float(spec.min_margin)),
    }
    unit = (scenario.units or {}).get("length")
    if unit in _METRES:
        out["metres_per_unit"] = ("REAL", _METRES[unit])
    return out


def _cpuinfo() -> str:
    model = None
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return "\n".join([f"Platform: {platform.platform()}", f"Machine: {platform.machine()}",
                      f"CPU(s): {os.cpu_count()}", f"Model name: {model or platform.processor()}",
                      f"Python: {platform.python_implementation()} {platform.python_version()}"])


def _versions() -> tuple[str, str]:
    from importlib import metadata  # noqa: PLC0415

    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "0.0.0"

    return version("ompl"), version("stable-transport")


def _setup_text(case: BenchmarkCase, planners, runs, time_limit, seed, simulate,
                steps=None) -> str:
    from . import ompl_adapter as oa  # noqa: PLC0415

    sc = case.scenario
    ompl_version, ours = _versions()
    params = [f"scenario parameter {k} = {_param_text(v)}"
              for k, (_, v) in sorted(scenario_parameters(sc).items())]
    return "\n".join([
        f"stable-transport {ours} benchmark of {case.path}",
        f"scenario: {sc.name}",
        f"assembly content hash: {sc.content_hash}",
        f"units: {dict(sc.units or {})}",
        f"OMPL binding: {oa.BINDING} (ompl {ompl_version})",
        f"planners: {', '.join(OMPL_NAMES[p] for p in planners)}",
        f"runs per planner: {runs}; seeds {seed}..{seed + runs - 1}",
        f"time limit per run: {time_limit:g} s"
        + (f"; budget {steps} propagation steps (runs repeat)" if steps is not None
           else " (no step budget: runs depend on the machine's speed)"),
        f"simulated in MuJoCo: {'yes' if simulate else 'no'}",
        "cost: path duration (s); solution length: distance travelled by the assembly frame",
        *params,
    ])


def _param_text(value) -> str:
    return repr(float(value)) if isinstance(value, float) else str(value)


def run_benchmark(cases: Sequence[BenchmarkCase], planners: Sequence[str], *, runs: int,
                  time_limit: float | None, seed: int, steps: int | None = None,
                  simulate: bool = False,
                  progress: Callable[[int, int], None] | None = None) -> list[Experiment]:
    """Run every planner ``runs`` times on every case; one :class:`Experiment` per case.

    ``time_limit`` None: each scenario's ``planning.time_limit``; ``steps`` None: each
    scenario's ``planning.steps`` (none: time-limited runs). ``progress(done, total)``
    is called after every run.
    """
    ompl_version, _ = _versions()
    total, done = len(cases) * len(planners) * runs, 0
    host = socket.gethostname() or "UNKNOWN"
    host = re.sub(r"\s", "_", host)
    experiments = []
    sim_cache: dict = {}
    for case in cases:
        limit = float(case.scenario.planning.time_limit if time_limit is None else time_limit)
        budget = getattr(case.scenario.planning, "steps", None) if steps is None else steps
        date = time.strftime("%Y-%m-%d %H:%M:%S")
        t0 = time.perf_counter()
        records = []
        for planner in planners:
            for k in range(runs):
                records.append(run_once(case, planner, time_limit=limit, seed=seed + k,
                                        steps=budget, simulate=simulate, sim_cache=sim_cache))
                done += 1
                if progress is not None:
                    progress(done, total)
        props = dict(RUN_PROPERTIES, **(SIM_PROPERTIES if simulate else {}))
        experiments.append(Experiment(
            name=case.name, parameters={},
            run_properties=props, progress_properties=PROGRESS_PROPERTIES,
            planners={OMPL_NAMES[p]: planner_settings(p) for p in planners},
            runs=tuple(records), time_limit=limit, run_count=runs,
            total_time=time.perf_counter() - t0, seed=seed, host=host, date=date,
            setup=_setup_text(case, planners, runs, limit, seed, simulate, budget),
            cpuinfo=_cpuinfo(), version=f"OMPL {ompl_version}",
            extra={"scenario": case.scenario.name, "path": case.path}))
    return experiments


# --- the command ---------------------------------------------------------------------------------

def parse_planners(text: str | None) -> list[str]:
    """``"sst,rrt"`` -> ``["sst", "rrt"]``; None: every planner the OMPL binding can build."""
    from . import ompl_adapter as oa  # noqa: PLC0415

    if text is None:
        return list(oa.available_planners())
    names = [t.strip().lower() for t in text.split(",") if t.strip()]
    bad = [n for n in names if n not in OMPL_NAMES]
    if bad or not names:
        raise UsageError(f"unknown planner {bad[0] if bad else text!r}; give a comma-separated "
                         f"list of {', '.join(OMPL_NAMES)}", argument="--planners")
    missing = [n for n in names if n not in oa.available_planners()]
    if missing:
        raise UsageError(f"{missing[0]} needs ompl 1.7.x (installed: {oa.BINDING}); choose "
                         f"from {', '.join(oa.available_planners())}", argument="--planners")
    if len(set(names)) != len(names):
        raise UsageError("a planner is listed twice", argument="--planners")
    return names


def load_cases(paths: Sequence[str]) -> list[BenchmarkCase]:
    """Load every scenario first (a bad file fails before any run); each needs ``planning:``."""
    from stable_transport.scenario import load_scenario  # noqa: PLC0415

    taken: set[str] = set()
    cases = []
    for p in paths:
        sc = load_scenario(p)
        if sc.planning is None:
            raise ScenarioError("this scenario has no planning: section to benchmark",
                                file=str(p), key="planning")
        cases.append(BenchmarkCase(experiment_name(str(p), taken), str(p), sc))
    return cases


def previous_logs(out) -> tuple[str, ...]:
    """The ``<experiment>.log`` files of the benchmark set already in ``out``: the experiments
    its ``benchmark.db`` lists, whose log is there and starts as OMPL's does (``OMPL version``).
    They belong to that run's set: a new set replaces them (``ompl_benchmark_statistics.py
    *.log`` must not merge a stale one), and nothing else is touched."""
    import sqlite3  # noqa: PLC0415

    db = Path(out) / "benchmark.db"
    if not db.is_file():
        return ()
    try:
        conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            names = [r[0] for r in conn.execute("SELECT name FROM experiments")]
        finally:
            conn.close()
    except sqlite3.Error:
        return ()
    logs = []
    for name in names:
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name):
            continue
        log = Path(out) / f"{name}.log"
        try:
            with open(log, "rb") as fh:
                if log.is_file() and not log.is_symlink() and \
                        fh.read(13) == b"OMPL version ":
                    logs.append(log.name)
        except OSError:
            continue
    return tuple(sorted(set(logs)))


def write_outputs(experiments: Sequence[Experiment], out) -> dict[str, Path]:
    """The logs, database, summary and figure, moved into ``out`` as one set (replacing the
    previous set there, its logs included: :func:`previous_logs`)."""
    from stable_transport.outputs import output_set  # noqa: PLC0415

    from .benchmark_db import write_database, write_log  # noqa: PLC0415
    from .benchmark_report import plot_benchmark, write_summary_csv  # noqa: PLC0415

    names = ("benchmark.db", "summary.csv", "benchmark.png") + tuple(
        f"{e.name}.log" for e in experiments)
    stale = tuple(n for n in previous_logs(out) if n not in names)
    with output_set(out, names + stale) as stage:
        for e in experiments:
            write_log(e, stage / f"{e.name}.log")
        write_database(experiments, stage / "benchmark.db")
        write_summary_csv(experiments, stage / "summary.csv")
        plot_benchmark(experiments, stage / "benchmark.png")
    return {n: Path(out) / n for n in names}


def run_benchmark_cli(args) -> int:
    """``stable-transport benchmark SCENARIO... --out DIR [--planners] [--runs] [--time-limit]
    [--seed] [--steps] [--simulate]``: prints a table per scenario and planner, writes the set."""
    from tqdm import tqdm  # noqa: PLC0415

    from stable_transport.outputs import prepare_output_dir  # noqa: PLC0415

    from .benchmark_report import summary_rows  # noqa: PLC0415

    runs = int(args.runs)
    if runs < 1:
        raise UsageError(f"must be at least 1, got {runs}", argument="--runs")
    planners = parse_planners(args.planners)
    out = prepare_output_dir(args.out)  # a bad --out fails before the work
    cases = load_cases(args.scenarios)
    with tqdm(total=len(cases) * len(planners) * runs, unit="run", desc="benchmark",
              disable=None, delay=1.0, file=sys.stderr, leave=False) as bar:
        experiments = run_benchmark(
            cases, planners, runs=runs, time_limit=args.time_limit, seed=int(args.seed),
            steps=getattr(args, "steps", None),
            simulate=bool(args.simulate), progress=lambda d, t: bar.update(d - bar.n))
    files = write_outputs(experiments, out)
    print(f"{'experiment':<16} {'planner':<16} {'solved':>7} {'time med':>9} "
          f"{'duration med':>13} {'best':>8} {'bound':>8} {'ratio':>6} {'min margin':>10}"
          + (f" {'sim ok':>7}" if args.simulate else ""))
    def num(x: float, width: int, fmt: str, unit: str = "") -> str:
        return f"{'-':>{width + len(unit)}}" if math.isnan(x) else f"{x:>{width}{fmt}}{unit}"

    for row in summary_rows(experiments):
        line = (f"{row['experiment']:<16} {row['planner']:<16} "
                f"{row['solved']:>3}/{row['runs']:<3} {num(row['time_median'], 8, '.3g', 's')} "
                f"{num(row['duration_median'], 12, '.4g', 's')} "
                f"{num(row['duration_best'], 7, '.4g', 's')} "
                f"{num(row['lower_bound'], 7, '.4g', 's')} {num(row['ratio_median'], 6, '.3f')} "
                f"{num(row['min_margin_min'], 10, '.3g')}")
        if args.simulate:
            line += f" {row['simulated_assembled']:>3}/{row['solved']:<3}"
        print(line)
    print("wrote " + ", ".join(str(p) for p in files.values()))
    return 0


__all__ = ["OMPL_NAMES", "PROGRESS_INTERVAL", "PROGRESS_PROPERTIES", "RUN_PROPERTIES",
           "BenchmarkCase", "fixed_interval_progress", "load_cases", "parse_planners",
           "run_benchmark", "run_benchmark_cli", "run_once", "scenario_parameters",
           "trajectory_clearance", "write_outputs"]
