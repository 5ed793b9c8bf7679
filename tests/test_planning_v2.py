"""Planning v2 (issue 8): the time limit holds, step budgets repeat byte for byte, shortening
keeps the certificate and the collision re-check, zero-length plans, JSON, progress, hooks."""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from stable_transport.jsonout import dumps
from stable_transport.planners import plan as plan_mod
from stable_transport.planners import report
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.planners.optimize import Path as WPath
from stable_transport.planners.optimize import shorten
from stable_transport.planners.steering import Steering
from stable_transport.scenario import load_scenario
from stable_transport.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "scenarios" / "corridor.yaml"


@pytest.fixture(scope="module")
def corridor():
    return load_scenario(CORRIDOR)


def test_time_limit_holds_in_the_cli(tmp_path):
    """``--time-limit 3`` (no step budget): the timed part (search, shortening, certificate,
    files) ends within a generous margin of 3 s (measured 2.3-3.0 s here; the margin covers a
    loaded shared machine), and the whole process within that plus its start-up (imports,
    kernels, control set). Not a timing benchmark."""
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "stable_transport", "plan", str(CORRIDOR),
                          "--out", str(tmp_path), "--time-limit", "3", "--json"],
                         capture_output=True, text=True, env=os.environ, timeout=300)
    wall = time.perf_counter() - t0
    assert out.returncode == 0, (out.stdout, out.stderr)
    res = json.loads(out.stdout)
    assert res["planning_time"] <= 3 * 2, (res["planning_time"], res["stage_times"],
                                           res["stopped_by"])
    assert res["deterministic"] is False  # a time limit only: the run may differ
    assert wall <= 3 * 2 + res["startup_time"] + res["control_set_time"] + 60, (wall, res)
    assert res["lower_bound"] <= res["duration"] and res["ratio"] >= 1, res
    assert (tmp_path / "trajectory.csv").exists() and (tmp_path / "path.png").exists()


_NO_RECOMPILE = """
import numba
from stable_transport.planners import fastgeom as fg
from stable_transport.planners import lattice as lt
from stable_transport.planners.plan import plan
from stable_transport.scenario import load_scenario
fg.warm_up()
lt.warm_up()  # the default strategy's kernels: start-up too (plan's world stage)
def sigs():
    return {m.__name__ + "." + n: list(getattr(m, n).signatures) for m in (fg, lt)
            for n in dir(m) if isinstance(getattr(m, n), numba.core.registry.CPUDispatcher)}
before = sigs()
for name in ("open_floor", "corridor", "friction_open_floor"):
    plan(load_scenario(f"scenarios/{name}.yaml"), seed=1, steps=3000, time_limit=60)
after = sigs()
print({n: len(after[n]) - len(before[n]) for n in after if after[n] != before[n]})
"""


def test_no_kernel_compiles_inside_the_timed_search():
    """The kernels are compiled (or loaded) in start-up, outside the time limit, for exactly the
    argument types the search uses: a read-only array from a cached control set is another numba
    type, and its compilation (seconds) once ate a whole 0.3 s limit on a fresh machine."""
    out = subprocess.run([sys.executable, "-c", _NO_RECOMPILE], capture_output=True, text=True,
                         cwd=ROOT, env=os.environ, timeout=600)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "{}", out.stdout


def test_same_seed_and_steps_same_bytes(corridor, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    ra = plan_mod.plan(corridor, seed=5, steps=5000, time_limit=60, out_dir=a)
    rb = plan_mod.plan(corridor, seed=5, steps=5000, time_limit=60, out_dir=b)
    assert ra.deterministic and rb.deterministic
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()
    assert "byte-identical" in report.summary(ra)


def test_planning_steps_key_is_the_default_budget(corridor):
    sc = dataclasses.replace(corridor, planning=dataclasses.replace(corridor.planning,
                                                                     steps=3000))
    res = plan_mod.plan(sc, seed=2, time_limit=60)
    assert res.steps == 3000 and res.deterministic


def _steering(sc):
    spec = sc.planning
    cs = plan_mod.cached_control_set(sc.assembly, spec.speed_linear, spec.speed_angular,
                                     sc.content_hash, min_margin=spec.min_margin)
    bodies = assembly_bodies(sc.assembly)
    size = plan_mod._size(bodies)
    world = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * size)
    turns, pushes = plan_mod._turns_and_pushes(cs)
    st = Steering(turns, pushes, 0.05, world=world, control_set=cs)
    return cs, world, st, size


def test_shortening_keeps_certificate_and_recheck(corridor):
    """Shorten a deliberately bad path (a zig-zag of waypoints joined by words): every move
    keeps the path certified P (the classifier re-labels every segment), collision-free on the
    true obstacles (the final re-check) and ending in the goal region; the duration drops."""
    spec = corridor.planning
    cs, world, st, size = _steering(corridor)
    start, goal = np.array(spec.start), np.array(spec.goal)
    wps = [start, np.array([60.0, 130.0, 0.5]), np.array([130.0, 140.0, -0.5]),
           np.array([150.0, 40.0, 0.0]), np.array([210.0, 30.0, 1.5]), goal]
    links = [st.steer(p, q) for p, q in zip(wps[:-1], wps[1:], strict=True)]
    assert all(lk is not None for lk in links)
    path = WPath(wps, links)
    before = path.duration
    checks = []

    def stop(moves):
        if moves % 100 == 0:
            checks.append(_certify_and_recheck(corridor, world, path))
        return moves >= 600

    path, moves = shorten(path, st, goal=goal, tol_position=spec.goal_tolerance_position,
                          tol_angle=spec.goal_tolerance_angle, size=size,
                          rng=np.random.default_rng(0), stop=stop, pose_free=world.pose_free)
    assert path.duration < 0.9 * before and moves == 600
    assert all(checks) and _certify_and_recheck(corridor, world, path)


def _certify_and_recheck(sc, world, path):
    segs = path.segments()
    tw = np.array([t for t, _ in segs])
    d = np.array([t for _, t in segs])
    traj, _ = plan_mod.certify(sc.assembly, sc.planning.start, tw, d, 0.05)
    plan_mod._check_result(traj, world, sc.planning.goal, sc.planning.goal_tolerance_position,
                           sc.planning.goal_tolerance_angle)  # raises PlanningFailed if not
    return traj.certified


def test_no_loops_corridor_seed_20(corridor):
    """Corridor seed 20 kept a full loop at the goal before issue 8."""
    res = plan_mod.plan(corridor, seed=20, steps=20000, time_limit=60)
    assert res.loops == 0 and plan_mod.count_loops(res.trajectory) == 0
    assert res.trajectory.certified


def test_count_loops():
    full = Trajectory(start=np.zeros(3), twists=np.array([[1.0, 0, 0], [0, -1.0, 1.0]]),
                      durations=np.array([1.0, 2 * math.pi]), labels=np.array(["P", "P"]),
                      margins=np.array([1.0, 1.0]), dt=0.1)
    assert plan_mod.count_loops(full) == 1
    s_turn = Trajectory(start=np.zeros(3), twists=np.array([[0, -1.0, 1.0], [0, 1.0, -1.0]]),
                        durations=np.array([3.0, 3.0]), labels=np.array(["P", "P"]),
                        margins=np.array([1.0, 1.0]), dt=0.1)
    assert plan_mod.count_loops(s_turn) == 0  # 172 degrees left, then back


def test_start_at_goal_is_a_zero_length_plan(corridor, tmp_path, capsys):
    spec = corridor.planning
    goal = np.array(spec.start) + np.array([0.5, 0.0, 0.01])
    sc = dataclasses.replace(corridor, planning=dataclasses.replace(spec, goal=goal))
    res = plan_mod.plan(sc, seed=1, out_dir=tmp_path)
    assert res.trajectory.n_segments == 0 and res.duration == 0 and res.stopped_by == \
        "zero-length"
    assert "zero-length plan" in report.summary(res)
    assert (tmp_path / "path.png").exists() and not (tmp_path / "trajectory.csv").exists()
    assert report.as_json(res)["duration"] == 0


def test_json_has_the_figures_and_null_for_non_finite(corridor):
    res = plan_mod.plan(corridor, seed=1, steps=3000, time_limit=60)
    out = json.loads(dumps(report.as_json(res)))  # strict JSON
    for k in ("duration", "lower_bound", "ratio", "planning_time", "propagations",
              "first_solution_time", "deterministic", "loops", "certificate"):
        assert k in out
    assert out["ratio"] == pytest.approx(out["duration"] / out["lower_bound"])
    odd = json.loads(dumps(report.as_json(dataclasses.replace(res, search_duration=math.inf))))
    assert odd["search_duration"] is None and odd["search_duration_reason"] == "infinity"


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_line_only_on_a_terminal():
    tty, pipe = _Tty(), io.StringIO()
    for stream in (tty, pipe):
        bar = report._Progress(stream)
        bar(1.5, 10.0, math.inf, 30.0, 1200)
        bar(2.0, 10.0, 36.0, 30.0, 5000)
        bar.close()
    text = tty.getvalue()
    assert "\r" in text and "2.0 / 10 s" in text and "best 36.00 s (1.200x the lower bound)" \
        in text and "5000 steps" in text and "no path yet" in text
    assert pipe.getvalue() == ""


def test_heading_aligned_radius_is_certified(corridor):
    spec = corridor.planning
    cs = plan_mod.cached_control_set(corridor.assembly, spec.speed_linear, spec.speed_angular,
                                     corridor.content_hash, min_margin=spec.min_margin)
    r, d = cs.heading_aligned_radius()
    assert max(cs.min_turning_radius) < r < math.inf
    k = 1.0 / r
    assert np.all(cs.contains(np.array([[d[0], d[1], k], [d[0], d[1], -k]])))
    assert not np.all(cs.contains(np.array([[d[0], d[1], 1.01 * k], [d[0], d[1], -1.01 * k]])))
    # the centre push is no better a Dubins heading than the best of the arc
    tr = cs.translations(5)
    assert np.all(cs.contains(tr))


def test_cli_steps_and_json_options(capsys):
    from stable_transport.cli import build_parser  # noqa: PLC0415

    args = build_parser().parse_args(["plan", str(CORRIDOR), "--steps", "500", "--json"])
    assert args.steps == 500 and args.json and args.out is None
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["plan", str(CORRIDOR), "--steps", "0"])
    assert exc.value.code == 2
    assert "--steps" in capsys.readouterr().err
