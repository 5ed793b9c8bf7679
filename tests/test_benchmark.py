"""``stable-transport benchmark``: the Planner Arena database and OMPL's benchmark log format.

One tiny benchmark (2 scenarios x 2 planners x 2 runs x 0.3 s; the walled-in goal of
``blocked_goal`` makes every run of that scenario fail) feeds every test. The database is read
with the queries Planner Arena and ``ompl_benchmark_statistics.py`` issue; the logs are parsed
by a strict parser written from the grammar in OMPL's ``doc/markdown/benchmark.md``, which must
also accept a log written by OMPL's own ``ompl::tools::Benchmark`` (1.7.0 wheel), and must
rebuild the database's rows.
"""

from __future__ import annotations

import csv
import re
import sqlite3
from pathlib import Path

import pytest

from stable_transport.cli import main

ROOT = Path(__file__).resolve().parents[1]
PLANNERS = ("control_SST", "control_RRT")
OMPL_EXPERIMENT_COLUMNS = ["id", "name", "totaltime", "timelimit", "memorylimit", "runcount",
                           "version", "hostname", "cpuinfo", "date", "seed", "setup"]


def shipped_path(name: str) -> Path:
    return ROOT / "scenarios" / f"{name}.yaml"


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    status = main(["benchmark", str(shipped_path("open_floor")), str(shipped_path("blocked_goal")),
                   "--out", str(out), "--planners", "sst,rrt", "--runs", "2",
                   "--time-limit", "60", "--seed", "1", "--steps", "1000"])
    assert status == 0
    return out


@pytest.fixture(scope="module")
def db(bench):
    conn = sqlite3.connect(bench / "benchmark.db")
    yield conn
    conn.close()


def _columns(db, table):
    return [r[1] for r in db.execute(f"PRAGMA table_info({table})")]


# --- the database as Planner Arena reads it ---------------------------------------------------

def test_outputs_are_one_set(bench):
    assert sorted(p.name for p in bench.iterdir()) == [
        "benchmark.db", "benchmark.png", "blocked_goal.log", "open_floor.log", "summary.csv"]
    assert (bench / "benchmark.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_schema_has_ompl_columns_first(db):
    cols = _columns(db, "experiments")
    # Planner Arena: experiments.columns[12:] are the problem parameters, on which its Progress
    # tab filters rows that lack them: none here; the scenario's numbers are in the setup text
    assert cols == OMPL_EXPERIMENT_COLUMNS
    (setup,) = db.execute("SELECT setup FROM experiments WHERE name='open_floor'").fetchone()
    for key in ("n_parts", "n_obstacles", "workspace_width", "goal_tolerance"):
        assert re.search(rf"^scenario parameter {key} = \S+$", setup, re.M), key
    runs = _columns(db, "runs")
    assert runs[:3] == ["id", "experimentid", "plannerid"]  # attributes = runs.columns[3:]
    for name in ("time", "memory", "status", "solved", "approximate_solution",
                 "solution_length", "solution_clearance", "graph_states", "duration",
                 "lower_bound", "certified", "min_margin"):
        assert name in runs[3:]
    types = {r[1]: r[2] for r in db.execute("PRAGMA table_info(runs)")}
    assert types["solved"] == types["certified"] == "BOOLEAN"
    assert types["status"] == "ENUM" and types["time"] == "REAL"
    assert _columns(db, "progress")[:2] == ["runid", "time"]
    assert set(runs) & set(cols) == {"id"}  # joins of runs and experiments stay unambiguous
    assert _columns(db, "plannerConfigs") == ["id", "name", "settings"]
    assert _columns(db, "enums") == ["name", "value", "description"]


def test_planner_arena_performance_query(db):
    # load_database(): runs joined with plannerConfigs and experiments, "control_" stripped
    rows = db.execute(
        "SELECT experiments.name, experiments.version, plannerConfigs.name, runs.time, "
        "runs.solved, runs.status, enums.description, runs.duration, runs.certified, "
        "runs.min_margin, runs.solution_clearance FROM runs "
        "INNER JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
        "INNER JOIN experiments ON experiments.id = runs.experimentid "
        "INNER JOIN enums ON enums.name = 'status' AND enums.value = runs.status").fetchall()
    assert len(rows) == 2 * 2 * 2
    assert {re.sub("geometric_|control_", "", r[2]) for r in rows} == {"SST", "RRT"}
    assert {r[1] for r in rows} == {"OMPL 1.7.0"}
    by_exp = {}
    for exp, _, _, t, solved, _, desc, dur, cert, margin, clearance in rows:
        by_exp.setdefault(exp, []).append(solved)
        assert t > 0
        if solved:
            assert desc == "Exact solution" and cert == 1 and margin > 0 and dur > 0
            assert clearance >= 0
        else:
            assert desc in ("Timeout", "Approximate solution", "Unknown status")
            assert dur is None
    assert all(by_exp["open_floor"])  # the open floor is solved by every run
    assert not any(by_exp["blocked_goal"])  # the walled-in goal is never reached


def test_best_planner_views_match_summary(db, bench):
    with open(bench / "summary.csv", newline="") as fh:
        summary = {(r["experiment"], r["planner"]): r for r in csv.DictReader(fh)}
    rows = db.execute(
        "SELECT experiments.name, plannerConfigs.name, avg_solved, avg_total_time "
        "FROM bestPlannerConfigsPerExperiment "
        "INNER JOIN plannerConfigs ON plannerConfigs.id = plannerid "
        "INNER JOIN experiments ON experiments.id = experimentid").fetchall()
    assert len(rows) == 4
    for exp, planner, solved, t in rows:
        s = summary[(exp, planner)]
        assert solved == pytest.approx(float(s["success_rate"]))
        assert int(s["solved"]) == round(solved * int(s["runs"]))
        assert t > 0
    per_exp = {}
    for exp, _, solved, t in rows:  # the view's order: success first, then time
        per_exp.setdefault(exp, []).append((-solved, t))
    assert all(v == sorted(v) for v in per_exp.values())
    best = db.execute("SELECT plannerConfigs.name, avg_solved FROM bestPlannerConfigs "
                      "INNER JOIN plannerConfigs ON plannerConfigs.id = plannerid").fetchall()
    assert {name for name, _ in best} <= set(PLANNERS)
    assert [s for _, s in best] == sorted((s for _, s in best), reverse=True)


def test_progress_query(db):
    # Planner Arena's progress view: progress joined with the runs of one experiment/version
    rows = db.execute(
        "SELECT plannerConfigs.name, progress.time, progress.best_cost, runs.duration, "
        "runs.time FROM progress INNER JOIN runs ON progress.runid = runs.id "
        "INNER JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
        "INNER JOIN experiments ON experiments.id = runs.experimentid "
        "WHERE experiments.name = ? AND experiments.version = ?",
        ("open_floor", "OMPL 1.7.0")).fetchall()
    assert len(rows) >= 2 and {r[0] for r in rows} == {"control_SST"}  # SST is the anytime one
    for _, t, cost, duration, run_time in rows:
        assert 0 <= t <= run_time + 1e-9 and (cost is None or cost >= duration - 1e-9)
    assert _columns(db, "progress")[2:] == ["best_cost"]  # Planner Arena's progress attributes


def test_progress_is_sampled_at_a_fixed_interval_to_the_end_of_each_run(db):
    """OMPL samples progress every timeBetweenUpdates (0.05 s) from the start of the run to
    its end, NULL (inf) before the first solution; never below the proven lower bound."""
    from stable_transport.planners.benchmark import PROGRESS_INTERVAL

    runs = db.execute("SELECT runs.id, runs.time, runs.duration, runs.lower_bound, "
                      "runs.solved FROM runs INNER JOIN plannerConfigs ON "
                      "plannerConfigs.id = runs.plannerid WHERE plannerConfigs.name = "
                      "'control_SST'").fetchall()
    assert len(runs) == 4
    for rid, run_time, duration, bound, solved in runs:
        samples = db.execute("SELECT time, best_cost FROM progress WHERE runid=? ORDER BY time",
                             (rid,)).fetchall()
        times = [t for t, _ in samples]
        grid = [k * PROGRESS_INTERVAL for k in range(1, len(times))]
        assert times[:-1] == pytest.approx(grid, abs=1e-9)
        assert times[-1] == pytest.approx(run_time, rel=1e-9)  # to the end of the run
        assert len(times) == int(run_time / PROGRESS_INTERVAL + 1e-9) + (
            0 if (run_time / PROGRESS_INTERVAL + 1e-9) % 1 < 2e-9 else 1)
        costs = [c for _, c in samples]
        if not solved:
            assert costs == [None] * len(costs)
            continue
        seen = [c for c in costs if c is not None]
        assert costs[len(costs) - len(seen):] == seen  # NULL only before the first solution
        assert seen == sorted(seen, reverse=True) and seen[-1] == pytest.approx(duration)
        assert all(c >= bound - 1e-9 for c in seen)  # the curve never dips below the bound


def test_fixed_interval_progress_reads_the_best_cost_known_at_each_sample():
    from stable_transport.planners.benchmark import fixed_interval_progress

    curve = [(0.12, 9.0), (0.26, 7.0), (0.2, 8.0)]
    assert fixed_interval_progress(curve, 0.33, interval=0.1) == [
        (0.1, None), (0.2, 8.0), (3 * 0.1, 7.0), (0.33, 7.0)]
    assert fixed_interval_progress((), 0.2, interval=0.1) == [(0.1, None), (0.2, None)]
    assert fixed_interval_progress([(0.0, 3.0)], 0.0) == [(0.0, 3.0)]


def test_graph_size_and_planner_samples_are_written_when_the_planner_reports_them(
        monkeypatch):
    """The planner's graph size (OMPL's PlannerData after the solve) and its own
    fixed-interval progress samples go into runs/progress when reported, NULL otherwise."""
    import dataclasses

    from stable_transport.planners import benchmark as bm
    from stable_transport.planners import plan as pp
    from stable_transport.scenario import load_scenario

    real = pp.plan
    sc = load_scenario(shipped_path("open_floor"))
    case = bm.BenchmarkCase("open_floor", str(shipped_path("open_floor")), sc)
    base = real(sc, planner="sst", time_limit=60, seed=1, steps=300)

    class Reported:  # what the plan result carries when the planner reports its graph
        def __init__(self, result, **extra):
            self._result, self._extra = result, extra

        def __getattr__(self, name):
            return self._extra[name] if name in self._extra else getattr(self._result, name)

    cases = {"reported": Reported(base, graph_states=822, graph_motions=820,
                                  progress_samples=((0.05, None), (0.1, 5.0))),
             "none": Reported(base, graph_states=None, graph_motions=None),
             "absent": dataclasses.replace(base, graph_states=None, graph_motions=None,
                                           progress_samples=())}
    got = {}
    for key, result in cases.items():
        monkeypatch.setattr(pp, "plan", lambda *a, _r=result, **k: _r)
        got[key] = bm.run_once(case, "sst", time_limit=60, seed=1, steps=300)
    rep = got["reported"]
    assert (rep.properties["graph states"], rep.properties["graph motions"]) == (822, 820)
    grid = [(s["time"], s["best cost"]) for s in rep.progress]
    assert grid[:2] == [(0.05, None), (0.1, 5.0)]  # the planner's own samples, on the grid
    for key in ("none", "absent"):
        props = got[key].properties
        assert props["graph states"] is None and props["graph motions"] is None
        assert got[key].progress[-1]["best cost"] == pytest.approx(base.trajectory.duration)


def test_runs_repeat_with_the_same_seed(db):
    # a seed makes the planner's budget a count of propagation steps: same paths per seed
    rows = db.execute("SELECT plannerConfigs.name, random_seed, duration FROM runs "
                      "INNER JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid "
                      "INNER JOIN experiments ON experiments.id = runs.experimentid "
                      "WHERE experiments.name = 'open_floor' ORDER BY runs.id").fetchall()
    assert [r[1] for r in rows] == [1, 2, 1, 2]
    from stable_transport.planners.plan import plan
    from stable_transport.scenario import load_scenario

    res = plan(load_scenario(shipped_path("open_floor")), planner="rrt", time_limit=60, seed=2,
               steps=1000)
    assert res.trajectory.duration == pytest.approx(rows[3][2], rel=1e-12)


def test_bad_planner_list_is_exit_2(tmp_path, capsys):
    assert main(["benchmark", str(shipped_path("open_floor")), "--out", str(tmp_path),
                 "--planners", "sst,prm"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("stable-transport benchmark: --planners:")
    assert "prm" in err and "\n" not in err
    assert main(["benchmark", str(shipped_path("paper_fig9")), "--out", str(tmp_path),
                 "--runs", "1"]) == 2
    assert "planning" in capsys.readouterr().err


# --- the log, parsed from OMPL's grammar --------------------------------------------------------

_NUM = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|nan|inf)"
_TYPES = ("BOOLEAN", "INTEGER", "REAL", "ENUM")


class _Lines:
    def __init__(self, text: str):
        assert text.endswith("\n")
        self.lines = text[:-1].split("\n")
        self.i = 0

    def peek(self) -> str | None:
        return self.lines[self.i] if self.i < len(self.lines) else None

    def take(self, pattern: str, optional: bool = False):
        line = self.peek()
        m = re.fullmatch(pattern, line) if line is not None else None
        if m is None:
            assert optional, f"line {self.i + 1}: {line!r} does not match {pattern!r}"
            return None
        self.i += 1
        return m

    def block(self, optional: bool = False) -> str | None:
        if not self.take(r"<<<\|", optional):
            return None
        out = []
        while self.peek() != "|>>>":
            assert self.peek() is not None, "unterminated <<<| block"
            out.append(self.lines[self.i])
            self.i += 1
        self.i += 1
        return "".join(line + "\n" for line in out)  # as the script reads them


def _check_value(text: str, typ: str, n_enum: int) -> None:
    if text in ("", "nan", "inf"):
        return
    if typ == "BOOLEAN":
        assert text in ("0", "1"), text
    elif typ in ("INTEGER", "ENUM"):
        assert re.fullmatch(r"-?\d+", text), text
        if typ == "ENUM":
            assert 0 <= int(text) < n_enum
    else:
        assert re.fullmatch(_NUM, text), text


def parse_log(text: str) -> dict:
    """OMPL's benchmark log grammar (doc/markdown/benchmark.md), strictly."""
    r = _Lines(text)
    out = {"version": r.take(r"(\S+) version (\S+)", optional=True)}
    out["experiment"] = r.take(r"Experiment (\S+)").group(1)
    out["parameters"] = {}
    m = r.take(r"(\d+) experiment properties", optional=True)
    for _ in range(int(m.group(1)) if m else 0):
        p = r.take(rf"(\S+) (INTEGER|REAL|BOOLEAN) = ({_NUM})")
        out["parameters"][p.group(1)] = (p.group(2), float(p.group(3)))
    out["host"] = r.take(r"Running on (\S+)").group(1)
    out["date"] = r.take(r"Starting at (.+)").group(1)
    out["setup"] = r.block()
    out["cpuinfo"] = r.block(optional=True)
    out["seed"] = r.take(r"(\S+) is the random seed").group(1)
    out["time_limit"] = float(r.take(rf"({_NUM}) seconds per run").group(1))
    out["memory_limit"] = float(r.take(rf"({_NUM}) MB per run").group(1))
    m = r.take(r"(\d+) runs per planner", optional=True)
    out["run_count"] = int(m.group(1)) if m else -1
    out["total_time"] = float(r.take(rf"({_NUM}) seconds spent to collect the data").group(1))
    enums = {}
    m = r.take(r"(\d+) enum types?", optional=True)
    for _ in range(int(m.group(1)) if m else 0):
        e = r.take(r"([^|]+)((?:\|[^|]+)+)")
        enums[e.group(1)] = e.group(2)[1:].split("|")
    out["enums"] = enums
    out["planners"] = {}
    for _ in range(int(r.take(r"(\d+) planners").group(1))):
        name = r.take(r"(\S.*)").group(1)
        settings = {}
        for _ in range(int(r.take(r"(\d+) common properties").group(1))):
            s = r.take(r"(.+?) = (.*)")
            settings[s.group(1)] = s.group(2)
        props = [r.take(rf"(\S.*\S) ({'|'.join(_TYPES)})").groups()
                 for _ in range(int(r.take(r"(\d+) properties for each run").group(1)))]
        runs = []
        for _ in range(int(r.take(r"(\d+) runs").group(1))):
            line = r.take(r"(?:[^;]*; )*").group(0)
            values = line.split("; ")[:-1]
            assert len(values) == len(props)
            for v, (_, typ) in zip(values, props, strict=True):
                _check_value(v, typ, len(enums.get("status", ())))
            runs.append(dict(zip((k for k, _ in props), values, strict=True)))
        progress_props, progress = [], []
        m = r.take(r"(\d+) progress properties for each run", optional=True)
        if m:
            progress_props = [r.take(rf"(\S.*\S) ({'|'.join(_TYPES)})").groups()
                              for _ in range(int(m.group(1)))]
            for _ in range(int(r.take(r"(\d+) runs").group(1))):
                line = r.take(r"(?:(?:[^,;]*,)+;)*").group(0)
                samples = [s.split(",")[:-1] for s in line.split(";")[:-1]]
                for s in samples:
                    assert len(s) == len(progress_props)
                    for v, (_, typ) in zip(s, progress_props, strict=True):
                        _check_value(v, typ, 0)
                progress.append(samples)
        r.take(r"\.")
        out["planners"][name] = {"settings": settings, "properties": props, "runs": runs,
                                 "progress_properties": progress_props, "progress": progress}
    assert r.peek() is None, f"trailing line {r.peek()!r}"
    return out


@pytest.fixture(scope="module")
def ompl_log(tmp_path_factory) -> str:
    """A log written by OMPL's own ompl::tools::Benchmark (SST and RRT, 1 run each)."""
    import importlib

    from stable_transport.planners import (
        ompl_adapter as oa,  # first: it disables ompl 1.7's crashing loader
    )

    ob, oc, ou = oa.ob, oa.oc, oa.ou
    ot = importlib.import_module("ompl.tools")

    if not hasattr(ot, "Benchmark") or not hasattr(oc, "SST"):
        pytest.skip("this ompl build has no tools.Benchmark / control.SST")
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    b.setLow(0)
    b.setHigh(10)
    space.setBounds(b)
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(-1)
    cb.setHigh(1)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()

    def propagate(start, u, d, result):
        result.setX(start.getX() + 3 * u[0] * d)
        result.setY(start.getY() + 3 * u[1] * d)
        result.setYaw(start.getYaw())

    ss.setStatePropagator(oc.StatePropagatorFn(propagate))
    ss.setStateValidityChecker(ob.StateValidityCheckerFn(si.satisfiesBounds))
    si.setPropagationStepSize(0.1)
    start, goal = ob.State(space), ob.State(space)
    for s, xy in ((start, 1.0), (goal, 8.0)):
        s().setX(xy)
        s().setY(xy)
        s().setYaw(0.0)
    ss.setStartAndGoalStates(start, goal, 0.5)
    bm = ot.Benchmark(ss, "tiny")
    bm.addExperimentParameter("n_parts", "INTEGER", "2")
    bm.addPlanner(oc.SST(si))
    bm.addPlanner(oc.RRT(si))
    req = ot.Benchmark.Request()
    req.maxTime, req.maxMem, req.runCount = 0.05, 100.0, 1
    req.displayProgress = False
    req.saveConsoleOutput = False
    bm.benchmark(req)
    path = tmp_path_factory.mktemp("ompl") / "tiny.log"
    bm.saveResultsToFile(str(path))
    return path.read_text()


def test_parser_accepts_ompl_own_log(ompl_log):
    log = parse_log(ompl_log)
    assert set(log["planners"]) == {"control_SST", "control_RRT"}
    assert log["parameters"] == {"n_parts": ("INTEGER", 2.0)}
    props = dict(log["planners"]["control_SST"]["properties"])
    assert props["time"] == "REAL" and props["solved"] == "BOOLEAN"
    assert props["status"] == "ENUM" and props["graph states"] == "INTEGER"


def test_log_follows_ompl_grammar_and_rebuilds_the_db(bench, db, ompl_log):
    ours = parse_log((bench / "open_floor.log").read_text())
    theirs = parse_log(ompl_log)
    assert ours["enums"] == theirs["enums"]  # OMPL's status enum, as 1.7.0 writes it
    assert ours["version"].groups() == ("OMPL", "1.7.0")
    assert set(ours["planners"]) == set(PLANNERS)
    ompl_props = dict(theirs["planners"]["control_RRT"]["properties"])
    for planner in ours["planners"].values():
        props = dict(planner["properties"])
        keys = [f"{k} {t}" for k, t in planner["properties"]]
        assert keys == sorted(keys)  # OMPL's std::map order
        for k in ("time", "memory", "status", "solved", "approximate solution",
                  "solution length", "solution clearance", "solution segments",
                  "graph states"):
            assert props[k] == ompl_props[k]  # OMPL's name and type
        assert props["duration"] == "REAL" and props["certified"] == "BOOLEAN"
        assert props["lower bound"] == "REAL" and props["min margin"] == "REAL"
    sst = ours["planners"]["control_SST"]
    assert sst["progress_properties"] == [("best cost", "REAL"), ("time", "REAL")]
    assert len(sst["progress"]) == 2 and all(len(p) >= 1 for p in sst["progress"])

    # what ompl_benchmark_statistics.py would store from this log == what benchmark.db holds
    (exp_id,) = db.execute("SELECT id FROM experiments WHERE name='open_floor'").fetchone()
    exp = db.execute("SELECT * FROM experiments WHERE id=?", (exp_id,)).fetchone()
    cols = _columns(db, "experiments")
    row = dict(zip(cols, exp, strict=True))
    assert row["timelimit"] == ours["time_limit"] and row["runcount"] == ours["run_count"]
    assert row["hostname"] == ours["host"] and row["seed"] == ours["seed"]
    assert row["setup"] == ours["setup"] and row["date"] == ours["date"]
    for k, (_, v) in ours["parameters"].items():
        assert row[k] == pytest.approx(v)
    for name, planner in ours["planners"].items():
        settings = "".join(f"{k} = {v}\n;" for k, v in planner["settings"].items())
        cols = [k.replace(" ", "_") for k, _ in planner["properties"]]
        stored = db.execute(
            f"SELECT {','.join(cols)} FROM runs INNER JOIN plannerConfigs ON "
            "plannerConfigs.id = runs.plannerid WHERE experimentid=? AND plannerConfigs.name=? "
            "AND plannerConfigs.settings=? ORDER BY runs.id", (exp_id, name, settings)).fetchall()
        assert len(stored) == len(planner["runs"])
        for run, values in zip(planner["runs"], stored, strict=True):
            for (k, _), v in zip(planner["properties"], values, strict=True):
                text = run[k]
                if text in ("", "nan", "inf"):
                    assert v is None, k
                else:
                    assert v == pytest.approx(float(text), rel=1e-15), k


def test_status_values_match_ompl_enum(db):
    from stable_transport.planners import (
        ompl_adapter as oa,  # first: it disables ompl 1.7's crashing loader
    )
    from stable_transport.planners.benchmark_db import STATUS, STATUS_VALUE

    names = oa.ob.PlannerStatus.StatusType.names
    assert names["EXACT_SOLUTION"].real == STATUS_VALUE["Exact solution"] == 6
    assert names["TIMEOUT"].real == STATUS_VALUE["Timeout"]
    assert names["APPROXIMATE_SOLUTION"].real == STATUS_VALUE["Approximate solution"]
    assert len(STATUS) == names["TYPE_COUNT"].real
    stored = db.execute("SELECT value, description FROM enums WHERE name='status' "
                        "ORDER BY value").fetchall()
    assert [d for _, d in stored] == list(STATUS)


def test_summary_csv_counts(bench):
    with open(bench / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["experiment"], r["planner"]) for r in rows] == [
        ("open_floor", "control_SST"), ("open_floor", "control_RRT"),
        ("blocked_goal", "control_SST"), ("blocked_goal", "control_RRT")]
    for r in rows:
        assert int(r["runs"]) == 2 and 0 <= int(r["solved"]) <= 2
        assert int(r["certified"]) == int(r["solved"])  # every found path is certified P
        if int(r["solved"]):
            assert float(r["duration_best"]) <= float(r["duration_median"])
            assert float(r["min_margin_min"]) > 0


def test_dataclass_rejects_names_ompl_cannot_read():
    from stable_transport.planners.benchmark_db import Experiment

    kw = dict(parameters={}, run_properties={"time": "REAL"}, progress_properties={},
              planners={"control_RRT": {}}, runs=(), time_limit=1.0, run_count=0,
              total_time=0.0, seed=1, host="h", date="d", setup="s")
    with pytest.raises(ValueError, match="one word"):
        Experiment(name="two words", **kw)
    with pytest.raises(ValueError, match="one word"):
        Experiment(name="x", **{**kw, "parameters": {"n parts": ("INTEGER", 1)}})


def test_simulate_adds_the_physics_verdict():
    from stable_transport.planners.benchmark import SIM_PROPERTIES, load_cases, run_once

    (case,) = load_cases([str(shipped_path("open_floor"))])
    rec = run_once(case, "rrt", time_limit=60, seed=1, steps=1000, simulate=True)
    assert set(SIM_PROPERTIES) <= set(rec.properties)
    # a certified-P path of frictionless contacts keeps the parts together in MuJoCo
    assert rec.properties["simulated assembled"] is True
    assert 0 <= rec.properties["simulated max drift"] < 0.1


def _plannerarena_python() -> str | None:
    """An interpreter with Planner Arena (``pip install plannerarena``): this one, or
    ``$PLANNERARENA_PYTHON`` (its dependencies need not be in the project's environment)."""
    import importlib.util
    import os
    import sys

    if importlib.util.find_spec("plannerarena") is not None:
        return sys.executable
    return os.environ.get("PLANNERARENA_PYTHON") or None


def test_planner_arena_itself_shows_every_tab_of_our_database(bench):
    """Planner Arena's own code (PyPI ``plannerarena``) loads benchmark.db and builds the
    Performance and Progress tabs for every experiment and attribute (its Progress tab
    failed with ColumnNotFoundError on the scenario columns, issue 19)."""
    import json
    import subprocess

    python = _plannerarena_python()
    if python is None:
        pytest.skip("Planner Arena is not installed (pip install plannerarena, or set "
                    "PLANNERARENA_PYTHON)")
    run = subprocess.run([python, str(ROOT / "tests" / "plannerarena_check.py"),
                          str(bench / "benchmark.db")], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    done = json.loads(run.stdout)
    assert done["experiments"] == 2 and done["parameters"] == []
    assert done["progress"] == 2 and done["performance"] >= 2 * 20


@pytest.mark.slow
def test_planner_arena_draws_the_progress_curve_of_runs_of_a_few_seconds(tmp_path):
    """Three SST runs of 3.5 s: about 60 fixed-interval samples each, enough for the Progress
    tab's loess curve, which Planner Arena's own code draws."""
    import json
    import subprocess

    python = _plannerarena_python()
    if python is None:
        pytest.skip("Planner Arena is not installed (pip install plannerarena, or set "
                    "PLANNERARENA_PYTHON)")
    out = tmp_path / "bench"
    assert main(["benchmark", str(shipped_path("open_floor")), "--out", str(out), "--planners",
                 "sst", "--runs", "3", "--time-limit", "3.5", "--seed", "1"]) == 0
    run = subprocess.run([python, str(ROOT / "tests" / "plannerarena_check.py"),
                          str(out / "benchmark.db")], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["progress_drawn"] == 1


def test_a_new_benchmark_set_replaces_the_old_logs_too(bench, tmp_path):
    """benchmark left an older run's open_floor.log beside the new benchmark.db, and
    ``ompl_benchmark_statistics.py *.log`` then merged stale results (issue 20 M-6); a log
    that is not the previous set's (the user's own) stays."""
    import shutil

    out = tmp_path / "out"
    shutil.copytree(bench, out)  # the set of two experiments
    (out / "mine.log").write_text("OMPL version 1.7.0\nmy own notes\n")
    assert main(["benchmark", str(shipped_path("blocked_goal")), "--out", str(out),
                 "--planners", "rrt", "--runs", "1", "--time-limit", "60", "--seed", "1",
                 "--steps", "200"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "benchmark.db", "benchmark.png", "blocked_goal.log", "mine.log", "summary.csv"]
    db = sqlite3.connect(out / "benchmark.db")
    assert [r[0] for r in db.execute("SELECT name FROM experiments")] == ["blocked_goal"]
    db.close()
