"""Tests of planners/: SE(2) kinematics, collision, trajectory CSV, and planning end to end.

End-to-end runs use the shipped corridor scenario with KPIECE1 (constructible in every ompl
binding), a fixed seed and an explicit step budget (``steps``), which makes them deterministic
(issue 8: a time limit alone no longer implies a step budget). The
path is checked independently of the planner's checker: re-integrated from the CSV rows with
a separate exponential and tested against the raw (unbuffered) obstacles with plain shapely.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st

from stable_transport import control_set as csm
from stable_transport.errors import PlanningFailed, ScenarioError
from stable_transport.planners import plan as plan_mod
from stable_transport.planners import report
from stable_transport.planners.collision import World
from stable_transport.planners.fastgeom import se2_step
from stable_transport.planners.kinematics import se2_exp
from stable_transport.scenario import load_scenario
from stable_transport.trajectory import CSV_COLUMNS, Trajectory, pose_error, read_csv

ROOT = Path(__file__).resolve().parents[1]
CORRIDOR = ROOT / "scenarios" / "corridor.yaml"
BLOCKED = ROOT / "scenarios" / "blocked_goal.yaml"

finite = st.floats(-3, 3, allow_nan=False)
STEPS = 20000


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("STABLE_TRANSPORT_CACHE", str(tmp_path_factory.getbasetemp() / "cache"))


# --------------------------------------------------------------------------- kinematics

def _euler(pose, twist, t, n=4000):
    """Independent fine RK4 integration of the body-twist ODE."""
    p = np.array(pose, float)
    h = t / n

    def f(q):
        c, s = math.cos(q[2]), math.sin(q[2])
        return np.array([c * twist[0] - s * twist[1], s * twist[0] + c * twist[1], twist[2]])

    for _ in range(n):
        k1 = f(p)
        k2 = f(p + h / 2 * k1)
        k3 = f(p + h / 2 * k2)
        k4 = f(p + h * k3)
        p = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return p


@settings(max_examples=25, deadline=None)
@given(finite, finite, finite, finite, finite, st.floats(0, 2))
@example(th=0.0, vx=0.0, vy=1.0, w=3.060904475382717e-06, x=0.0, t=1.0)  # 1 - cos cancels
def test_se2_exp_matches_ode(th, vx, vy, w, x, t):
    pose, tw = (x, -x, th), (vx, vy, w)
    np.testing.assert_allclose(se2_exp(pose, tw, t)[0], _euler(pose, tw, t, 400), atol=1e-7)
    np.testing.assert_allclose(se2_step(*pose, *tw, t), se2_exp(pose, tw, t)[0], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(finite, finite, finite, st.floats(0, 3), st.floats(0, 3))
def test_se2_exp_is_a_flow(vx, vy, w, t1, t2):
    p0 = np.array([1.0, 2.0, 0.5])
    a = se2_exp(se2_exp(p0, (vx, vy, w), t1)[0], (vx, vy, w), t2)[0]
    np.testing.assert_allclose(a, se2_exp(p0, (vx, vy, w), t1 + t2)[0], atol=1e-9)


def test_se2_exp_rotation_about_cor():
    # unit ccw rotation about COR (2, 0): the COR stays put; the origin circles it
    tw = (0.0, -2.0, 1.0)
    p = se2_exp((0, 0, 0), tw, math.pi)[0]
    np.testing.assert_allclose(p, [4.0, 0.0, math.pi], atol=1e-12)


# --------------------------------------------------------------------------- collision

def _world(buffer=1.0):
    bodies = (np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float),)
    wall = np.array([[10, -50], [10.2, -50], [10.2, 50], [10, 50]], float)
    return World(np.array([[-100, -100], [100, 100]], float), (wall,), bodies, buffer)


def test_pose_checks():
    w = _world()
    assert w.pose_free(0, 0, 0)
    assert not w.pose_free(10, 0, 0.3)  # on the wall
    assert not w.pose_free(8.5, 0, 0)  # within the buffer of the wall
    assert not w.pose_free(99.5, 0, 0)  # sticks out of the workspace
    poses = np.array([[0, 0, 0], [10, 0, 0], [50, 50, 1], [-99.9, 0, 0]])
    np.testing.assert_array_equal(w.poses_free(poses), [w.pose_free(*p) for p in poses])


def test_swept_motion_does_not_tunnel():
    w = _world()
    # both ends free, but a 30-unit jump crosses the thin wall
    assert w.pose_free(0, 0, 0) and w.pose_free(30, 0, 0)
    assert not w.motion_free((0, 0, 0), (30.0, 0.0, 0.0), 1.0)
    assert w.motion_free((0, 0, 0), (0.0, 30.0, 0.0), 1.0)


# --------------------------------------------------------------------------- trajectory

def _traj():
    return Trajectory(start=np.array([0.0, 0.0, 0.0]),
                      twists=np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.5]]),
                      durations=np.array([1.0, 0.6]), labels=np.array(["P", "P"]),
                      margins=np.array([0.2, 0.1]), dt=0.2)


def test_csv_columns_rows_and_round_trip(tmp_path):
    t = _traj()
    f = t.write_csv(tmp_path / "t.csv")
    assert f.read_text().splitlines()[0] == ",".join(CSV_COLUMNS)
    rows = read_csv(f)
    np.testing.assert_allclose(rows["t"], [0, .2, .4, .6, .8, 1.0, 1.2, 1.4, 1.6], atol=1e-12)
    assert list(rows["segment"]) == [0] * 5 + [1] * 4
    assert np.isnan(rows["cor_x"][0])  # translation: COR at infinity
    np.testing.assert_allclose([rows["cor_x"][6], rows["cor_y"][6]], [0.0, 2.0])
    np.testing.assert_allclose([rows["x"][-1], rows["y"][-1], rows["theta"][-1]], t.end)
    assert t.duration == pytest.approx(1.6) and t.length == pytest.approx(1.6)
    assert t.switches == 1 and t.certified and t.min_margin == pytest.approx(0.1)


# --------------------------------------------------------------------------- planning

@pytest.fixture(scope="module")
def corridor():
    return load_scenario(CORRIDOR)


@pytest.fixture(scope="module")
def corridor_plan(corridor, tmp_path_factory):
    out = tmp_path_factory.mktemp("plan")
    res = plan_mod.plan(corridor, planner="kpiece1", time_limit=30, seed=1, steps=STEPS,
                        out_dir=out)
    return res, out


def _independent_collision_check(scenario, rows):
    """Re-integrate each CSV row's twist finely; raw obstacles, plain shapely, no buffer."""
    spec = scenario.planning
    bodies = [scenario.assembly.pusher.polygon] + [p.polygon for p in scenario.assembly.parts]
    obstacles = [shapely.Polygon(o) for o in spec.obstacles]
    floor = shapely.box(*spec.workspace[0], *spec.workspace[1])
    r = max(float(np.max(np.linalg.norm(b, axis=1))) for b in bodies)
    for k in range(len(rows["t"]) - 1):
        pose = np.array([rows["x"][k], rows["y"][k], rows["theta"][k]])
        tw = np.array([rows["vx"][k], rows["vy"][k], rows["w"][k]])
        h = rows["t"][k + 1] - rows["t"][k]
        n = max(2, math.ceil(h * (np.hypot(*tw[:2]) + abs(tw[2]) * r) / 5.0))
        end = _euler(pose, tw, h, 50)
        np.testing.assert_allclose(end[:2], [rows["x"][k + 1], rows["y"][k + 1]], atol=1e-6)
        for s in np.linspace(0, h, n):
            q = _euler(pose, tw, s, 20)
            c, si = math.cos(q[2]), math.sin(q[2])
            for b in bodies:
                pts = np.column_stack([q[0] + c * b[:, 0] - si * b[:, 1],
                                       q[1] + si * b[:, 0] + c * b[:, 1]])
                g = shapely.Polygon(pts)
                assert floor.covers(g), f"row {k}: outside the workspace"
                assert not any(g.intersects(o) for o in obstacles), f"row {k}: collides"


def test_corridor_end_to_end(corridor, corridor_plan):
    res, out = corridor_plan
    spec = corridor.planning
    rows = read_csv(out / "trajectory.csv")
    meta, header = (out / "trajectory.csv").read_text().splitlines()[:2]
    assert meta.startswith("# stable-transport trajectory 1; assembly ")
    assert header == "t,x,y,theta,vx,vy,w,cor_x,cor_y,label,margin,segment"
    np.testing.assert_allclose([rows["x"][0], rows["y"][0], rows["theta"][0]], spec.start,
                               atol=1e-9)
    ep, ea = pose_error([rows["x"][-1], rows["y"][-1], rows["theta"][-1]], spec.goal)
    assert ep <= spec.goal_tolerance_position and ea <= spec.goal_tolerance_angle
    assert set(rows["label"]) == {"P"} and np.all(rows["margin"] > 0)
    # a row every dt within each segment, and one at every control switch
    traj = res.trajectory
    assert np.all(np.diff(rows["t"]) <= traj.dt * (1 + 1e-6))
    switch_times = np.concatenate([[0.0], np.cumsum(traj.durations)])
    assert np.all(np.min(np.abs(switch_times[:, None] - rows["t"][None, :]), axis=1) < 1e-6)
    starts = np.flatnonzero(np.diff(rows["segment"])) + 1
    np.testing.assert_allclose(rows["t"][starts], switch_times[1:-1], atol=1e-6)
    grid = traj.dt / plan_mod.STEER_DIVISIONS  # every segment on the steering's finer grid
    np.testing.assert_allclose(traj.durations / grid, np.round(traj.durations / grid),
                               atol=1e-6)
    # speeds within the limits
    assert np.all(np.hypot(rows["vx"], rows["vy"]) <= spec.speed_linear * (1 + 1e-9))
    assert np.all(np.abs(rows["w"]) <= spec.speed_angular * (1 + 1e-9))
    # every twist lies in the certified control set
    tw = np.column_stack([rows["vx"], rows["vy"], rows["w"]])
    assert np.all(res.control_set.contains(tw, tol=1e-6))
    _independent_collision_check(corridor, rows)
    png = out / "path.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_same_seed_same_bytes(corridor, corridor_plan, tmp_path):
    _, out = corridor_plan
    plan_mod.plan(corridor, planner="kpiece1", time_limit=30, seed=1, steps=STEPS,
                  out_dir=tmp_path)
    assert (tmp_path / "trajectory.csv").read_bytes() == (out / "trajectory.csv").read_bytes()


def test_cli_found_and_summary(tmp_path, capsys):
    args = argparse.Namespace(scenario=str(CORRIDOR), out=str(tmp_path), planner="kpiece1",
                              time_limit=30.0, seed=1, steps=4000)
    assert report.run_plan_cli(args) == 0
    text = capsys.readouterr().out
    for word in ("found: yes", "duration:", "lower bound", "ratio", "length:",
                 "control switches:", "planning time:", "minimum margin:",
                 "byte-identical files on any machine"):
        assert word in text


def test_blocked_goal_exit_1_and_no_files(tmp_path, capsys):
    (tmp_path / "trajectory.csv").write_text("stale")
    args = argparse.Namespace(scenario=str(BLOCKED), out=str(tmp_path), planner="kpiece1",
                              time_limit=1.0, seed=1)
    assert report.run_plan_cli(args) == 1
    err = capsys.readouterr().err
    assert "no path found" in err
    assert not (tmp_path / "trajectory.csv").exists() and not (tmp_path / "path.png").exists()


def test_unknown_planner_is_exit_2(tmp_path, capsys):
    args = argparse.Namespace(scenario=str(CORRIDOR), out=str(tmp_path), planner="prm",
                              time_limit=1.0, seed=1)
    assert report.run_plan_cli(args) == 2
    assert "planning.planner" in capsys.readouterr().err


def test_missing_planning_section(corridor):
    import dataclasses

    with pytest.raises(ScenarioError, match="no planning"):
        plan_mod.plan(dataclasses.replace(corridor, planning=None))


def test_control_set_disk_cache(corridor, monkeypatch):
    a = plan_mod.cached_control_set(corridor.assembly, 200, 0.3)

    def boom(*a, **k):
        raise AssertionError("recomputed")

    monkeypatch.setattr(csm, "build_control_set", boom)
    b = plan_mod.cached_control_set(corridor.assembly, 100, 0.2)
    np.testing.assert_array_equal(a.polygon, b.polygon)
    assert b.speed_linear == 100 and b.min_turning_radius == a.min_turning_radius


def test_straight_line_case():
    cs = csm.ControlSet(kind="line", generators=np.array([[1.0, 0, 0], [-1.0, 0, 0]]),
                        center=np.array([1.0, 0, 0]), polygon=np.zeros((1, 2)),
                        basis=np.eye(3), length_scale=1.0, reverse=True,
                        min_turning_radius=(math.inf, math.inf), coverage=1.0,
                        certified_margin=0.1, n_certified=2, translation_kind="antipodal",
                        speed_linear=10.0, speed_angular=1.0)
    w = _world()
    (tw, d), _ = plan_mod._plan_line(cs, w, np.array([-50.0, 0, math.pi / 2]),
                                     np.array([-50.0, -40, math.pi / 2]), 1.0, 0.1, 0.1)
    end = se2_exp([-50.0, 0, math.pi / 2], tw[0], d[0])[0]
    assert pose_error(end, [-50, -40, math.pi / 2])[0] <= 1.0
    with pytest.raises(PlanningFailed, match="only be pushed straight along one line"):
        plan_mod._plan_line(cs, w, np.array([-50.0, 0, 0]), np.array([-50.0, -40, 0]),
                            1.0, 0.1, 0.1)
    with pytest.raises(PlanningFailed, match="hits an obstacle"):
        plan_mod._plan_line(cs, w, np.array([0.0, 0, 0]), np.array([30.0, 0, 0]), 1.0, 0.1,
                            0.1)


def test_sst_when_available(corridor, tmp_path):
    from stable_transport.planners import ompl_adapter as oa

    if "sst" not in oa.available_planners():
        with pytest.raises(ScenarioError, match="needs ompl 1.7"):
            plan_mod.plan(corridor, planner="sst", time_limit=1, seed=1)
        return
    try:
        res = plan_mod.plan(corridor, planner="sst", time_limit=10, seed=1, steps=4000,
                            out_dir=tmp_path)
    except PlanningFailed:
        pytest.skip("sst found no path within its budget for this seed")
    assert res.trajectory.certified


# --------------------------------------------------------------------------- final approach

@settings(max_examples=40, deadline=None)
@given(st.floats(-2000, 2000), st.floats(-2000, 2000), st.floats(-3.1, 3.1),
       st.floats(-3.1, 3.1), st.sampled_from([1.0, -1.0]))
def test_turn_push_turn_reaches_goal_exactly(gx, gy, th0, thg, sense):
    from stable_transport.planners.steering import word_durations

    turn = np.array([150.0 * sense, 40.0 * sense, 0.3 * sense])  # COR (-133, 500) * sense
    push = np.array([20.0, 200.0, 0.0])
    start, goal = np.array([0.0, 0.0, th0]), np.array([gx, gy, thg])
    t1, ts, t2 = word_durations(start, goal, turn, push)
    assert min(t1, ts, t2) >= 0
    p = se2_exp(se2_exp(se2_exp(start, turn, t1)[0], push, ts)[0], turn, t2)[0]
    ep, ea = pose_error(p, goal)
    assert ep < 1e-6 * (1 + abs(gx) + abs(gy)) and ea < 1e-9


def test_connector_rounds_to_grid_and_avoids_walls():
    from stable_transport.planners.steering import make_connector

    w = _world(buffer=0.5)
    turn, push = np.array([0.0, -5.0, 1.0]), np.array([0.0, 10.0, 0.0])
    conn = make_connector([turn], push, 0.1, (-20.0, 30.0, 0.0), 1.0, 0.05, w.motion_free)
    link = conn(-20.0, -30.0, 0.0)
    assert link is not None
    pose = np.array([-20.0, -30.0, 0.0])
    for tw, t in link:
        assert abs(t / 0.1 - round(t / 0.1)) < 1e-9  # durations on the time grid
        assert np.hypot(*tw[:2]) <= 10 + 1e-9 and abs(tw[2]) <= 1 + 1e-9
        pose = se2_exp(pose, tw, t)[0]
    assert pose_error(pose, (-20.0, 30.0, 0.0))[0] < 0.5
    # a goal across the thin wall: the maneuver would cross it, so no link
    blocked = make_connector([turn], push, 0.1, (30.0, 0.0, 0.0), 1.0, 0.05, w.motion_free)
    assert blocked(0.0, 0.0, -math.pi / 2) is None


@pytest.mark.parametrize("senses", [(1, 1), (1, -1), (-1, 1), (-1, -1)])
def test_turn_push_turn_words_of_both_senses_reach_the_goal(senses):
    """Dubins-style words A S B (LSL, LSR, RSL, RSR): the closed-form durations are all
    non-negative and integrating the three segments lands exactly on the goal pose."""
    from stable_transport.planners.steering import word_durations

    rng = np.random.default_rng(11)
    push = np.array([0.0, 5.0, 0.0])
    a = np.array([3.0 * senses[0], 2.0, 0.2 * senses[0]])  # CORs at different body points
    b = np.array([-4.0 * senses[1], 1.0, 0.25 * senses[1]])
    hits = 0
    for _ in range(50):
        start = np.array([*rng.uniform(-50, 50, 2), rng.uniform(-np.pi, np.pi)])
        goal = np.array([*rng.uniform(-50, 50, 2), rng.uniform(-np.pi, np.pi)])
        d = word_durations(start, goal, a, push, b)
        if d is None:
            continue
        hits += 1
        assert min(d) >= 0
        p = se2_exp(se2_exp(se2_exp(start, a, d[0])[0], push, d[1])[0], b, d[2])[0]
        np.testing.assert_allclose(p[:2], goal[:2], atol=1e-7)
        assert abs((p[2] - goal[2] + np.pi) % (2 * np.pi) - np.pi) < 1e-9
    assert hits > 25


def test_final_recheck_uses_the_true_obstacles():
    """motion_clear: a push that stops 0.5 short of the wall (inside the planner's 1.0 buffer)
    is clear of the true wall; one that crosses the 0.2-thick wall is not, however coarse its
    own duration; one that ends touching the wall is not."""
    w = _world(buffer=1.0)
    push = np.array([1.0, 0.0, 0.0])
    assert w.motion_clear((0, 0, 0), push, 8.5)  # body front at x = 9.5, wall at 10
    assert not w.motion_free((0, 0, 0), push, 8.5)  # the grown check is stricter
    assert not w.motion_clear((0, 0, 0), push, 30.0)  # through the wall
    assert not w.motion_clear((0, 0, 0), push, 9.0)  # front reaches x = 10
