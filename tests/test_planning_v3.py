"""Planning v3 (issue 22): bounds that respect the walls and stay proven on large maps, a
reserve that follows the path, a no-plan proof from the free configuration space, the
animation outside the timed part."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stable_transport import control_set as csm
from stable_transport.errors import PlanningFailed
from stable_transport.labels import certify as recheck
from stable_transport.planners import bounds, reachability, report, strategies
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.planners.pace import MAX_PACE, Pace
from stable_transport.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SQUARE = (np.array([[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]]),)
"""A 4 x 4 square about the origin: inscribed radius 2."""

ROOM = """
name: goal in a room whose door is too narrow for the assembly
units: {length: cm, mass: kg}
gravity: 981
pusher:
  polygon: [[-1, -1], [16, -1], [16, 0], [0, 0], [0, 15], [-1, 15]]
parts:
  - {name: large, polygon: [[0, 0], [12, 0], [12, 8], [0, 8]], mass: 0.2856, mu_support: 0.3}
  - {name: small, polygon: [[0, 8], [8, 8], [8, 12], [0, 12]], mass: 0.0952, mu_support: 0.3}
contact_mu: 0.0
contacts: auto
planning:
  workspace: [[0, 0], [200, 133]]
  obstacles:
    - [[130, 70], [190, 70], [190, 75], [130, 75]]
    - [[130, 115], [190, 115], [190, 120], [130, 120]]
    - [[185, 75], [190, 75], [190, 115], [185, 115]]
    - [[130, 75], [135, 75], [135, 90], [130, 90]]
    - [[130, 100], [135, 100], [135, 115], [130, 115]]
  start: [17, 17, 0]
  goal: [155, 88, 0]
  goal_tolerance: {position: 2, angle: 5}
  speed: {linear: 7, angular: 20}
  time_limit: 10
  seed: 1
"""
"""The assembly (about 17 x 16 cm, at least 13 cm wide) and a room whose only door is 10 cm
wide; the origin of the frame (inside corner of the pusher) fits through the door, so the
origin's bound is finite."""


@pytest.fixture(scope="module")
def room(tmp_path_factory):
    p = tmp_path_factory.mktemp("room") / "room.yaml"
    p.write_text(ROOM)
    return load_scenario(p)


def test_the_bound_respects_the_workspace_walls():
    """A wall standing on the floor's lower edge: without the workspace the origin's shortest
    path passes under it (outside the floor); with it the path must go over the top. The
    inscribed disk of radius 2 keeps the origin 2 from the walls and the obstacle."""
    wall = np.array([[40.0, 0.0], [60.0, 0.0], [60.0, 70.0], [40.0, 70.0]])
    kw = dict(bodies=SQUARE, obstacles=(wall,), start=(20, 10, 0), goal=(80, 10, 0),
              tol_position=0.0, tol_angle=0.1, speed_linear=1.0, speed_angular=1.0,
              gates=False)
    free = bounds.lower_bound(**kw)
    walled = bounds.lower_bound(**kw, workspace=((0, 0), (100, 100)))
    over = 2 * math.hypot(20 - 2, 60 + 2) + 20 + 4  # over the wall's top, each corner by 2
    assert free.path_length < 70  # under the wall, outside the floor
    # the grown corners' chords cut a little off (never longer than the true path)
    assert 0.98 * over <= walled.path_length <= over + 1e-9
    assert np.all(walled.waypoints[:, 1] >= 2 - 1e-9)  # the path stays on the floor


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(5, 90), st.floats(5, 90), st.floats(1, 6),
                          st.floats(1, 6)), min_size=3, max_size=40),
       st.integers(4, 40))
def test_a_vertex_budget_keeps_the_shortest_path_a_lower_bound(boxes, budget):
    """The visibility graph on a vertex budget (the pieces nearest the segment) is never
    longer than the full graph's path: a subset of the obstacles can only shorten it."""
    union = shapely.union_all([shapely.box(x, y, x + w, y + h) for x, y, w, h in boxes])
    s, g = np.array([1.0, 1.0]), np.array([99.0, 99.0])
    full = bounds.shortest_path(union, s, g, max_nodes=10_000)
    small = bounds.shortest_path(union, s, g, max_nodes=budget)
    assert small[0] <= full[0] + 1e-9
    assert small[0] >= math.hypot(*(g - s)) - 1e-9


def test_a_bound_under_a_past_deadline_is_still_a_bound():
    """Out of time at once: the first (smallest) vertex budget still runs, and its bound
    never exceeds the one computed without a clock; the gate bound claims nothing."""
    rng = np.random.default_rng(3)
    obstacles = tuple(np.array([[x, y], [x + 2, y], [x + 2, y + 2], [x, y + 2]])
                      for x, y in rng.uniform(10, 180, (300, 2)))
    kw = dict(bodies=SQUARE, obstacles=obstacles, start=(3, 3, 0), goal=(195, 195, 1.0),
              tol_position=1.0, tol_angle=0.1, speed_linear=1.0, speed_angular=1.0,
              workspace=((0, 0), (200, 200)), gates=False)
    late = bounds.lower_bound(**kw, deadline=0.0)
    full = bounds.lower_bound(**kw)
    assert 0 < late.duration <= full.duration + 1e-9
    assert bounds.gate_bound(bodies=SQUARE, obstacles=obstacles, workspace=((0, 0), (200, 200)),
                             start=(3, 3, 0), goal=(195, 195, 1.0), tol_position=1.0,
                             tol_angle=0.1, speed_linear=1.0, speed_angular=1.0,
                             deadline=0.0) == 0.0


def test_certificate_once_per_direction_agrees_with_the_full_check():
    """A twist and its positive multiples share one check; the labels and margins equal those
    of the independent check run on every twist."""
    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    spec = sc.planning
    cs = plan_mod.cached_control_set(sc.assembly, spec.speed_linear, spec.speed_angular)
    g = csm.scale_to_speed(cs.turning_generators()[:2], cs.speed_linear, cs.speed_angular)
    t = csm.scale_to_speed(cs.translations(2), cs.speed_linear, cs.speed_angular)
    twists = np.vstack([g, 0.4 * g, t, 0.7 * t[:1]])
    c = plan_mod.Certifier(sc.assembly)
    assert c.pending(twists) == (2, 2)
    ours = c.certificate(twists)
    full = recheck(sc.assembly, twists)
    assert c.pending(twists) == (0, 0)
    assert list(ours.labels) == list(full.labels)
    assert list(ours.facet_labels) == list(full.facet_labels)
    np.testing.assert_allclose(ours.margins, full.margins, rtol=1e-9)
    assert ours.certified == full.certified


def test_the_reserve_follows_the_machine_s_load(monkeypatch):
    """The end's costs are CPU seconds, stretched by the wall seconds per CPU second of the
    process lately (the larger of the last two ``RECALIBRATE`` s windows, never below 1): a
    fake wall clock and CPU clock stand for a machine whose load comes and goes."""
    wall, cpu = [100.0], [5.0]

    def run(seconds, share):  # the process works for `seconds` of wall time at this share
        wall[0] += seconds
        cpu[0] += seconds * share

    pace = Pace(plan_mod.RECALIBRATE, clock=lambda: wall[0], cpu=lambda: cpu[0])
    c = plan_mod.Certifier.__new__(plan_mod.Certifier)
    c.turn_cost = c.fast_cost = 0.0
    monkeypatch.setattr(type(c), "seconds", lambda self, tw, fast=True: 0.0)
    r = plan_mod.Reserve(certifier=c, check=0.0, figure=0.2, fixed=0.05, step=1.0, pace=pace)
    assert r([], 0.0, safety=1.0) == pytest.approx(0.25)
    run(0.05, 1 / 3)  # a third of a core now, for less than the first window's start
    assert r([], 0.0, safety=1.0) == pytest.approx(0.25)
    run(0.15, 1 / 3)  # the first window is read as it grows (FIRST_WINDOW)
    assert r([], 0.0, safety=1.0) == pytest.approx(3 * 0.25)
    run(0.4, 1 / 3)
    assert r([], 0.0, safety=1.0) == pytest.approx(3 * 0.25)
    run(0.6, 1.0)  # quiet again: the burst is remembered for one more window
    assert r([], 0.0, safety=1.0) == pytest.approx(3 * 0.25)
    run(0.6, 1.0)
    assert r([], 0.0, safety=1.0) == pytest.approx(0.25)
    run(0.6, 1.5)  # two threads busy: the measure stands (never below 1)
    run(0.6, 1.5)
    assert r([], 0.0, safety=1.0) == pytest.approx(0.25)
    run(0.6, 0.0)  # no CPU at all in a window: the cap
    assert r.slowdown() == MAX_PACE


def test_the_pace_sees_a_process_that_shares_the_cpu():
    """A busy child process on the same CPU as this one takes half of this process's share (or
    more, on a busy machine): the pace measures it."""
    import os
    import subprocess
    import sys

    if not hasattr(os, "sched_setaffinity"):
        pytest.skip("needs CPU affinity (Linux)")
    cpu = sorted(os.sched_getaffinity(0))[0]
    mine = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {cpu})
    child = subprocess.Popen([sys.executable, "-c", f"import os\nos.sched_setaffinity(0, {{{cpu}}})"
                              "\nwhile True: pass"])
    try:
        pace = Pace(0.3)
        busy_until = time.perf_counter() + 1.0
        x = 0
        while time.perf_counter() < busy_until:
            x += 1
        got = pace()
    finally:
        child.kill()
        child.wait()
        os.sched_setaffinity(0, mine)
    assert got > 1.5


def test_the_reserve_follows_what_is_left_to_check(monkeypatch):
    """What is left to check, at a fixed pace: the load's pace is re-read at every call, and
    on a busy machine the LPs of ``c.add`` raised it between the two (seen at load 3.6)."""
    monkeypatch.setattr(plan_mod.Reserve, "slowdown", lambda self: 1.0)
    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    spec = sc.planning
    cs = plan_mod.cached_control_set(sc.assembly, spec.speed_linear, spec.speed_angular)
    bodies = assembly_bodies(sc.assembly)
    world = World(spec.workspace, tuple(spec.obstacles), bodies, 0.3)
    c = plan_mod.Certifier(sc.assembly)
    r = plan_mod.Reserve.measure(sc, cs, world, 1.0, 10.0, files=False, certifier=c)
    assert c.turn_cost > 0 and r.figure == 0.0
    g = csm.scale_to_speed(cs.turning_generators(), cs.speed_linear, cs.speed_angular)
    new = g[-1:] * 0.5  # (the measure checked the first generator)
    before = r(new, 10.0)
    c.add(new)
    assert r(new, 10.0) < before
    assert r(new, 10.0) == pytest.approx(r([], 10.0))


def test_the_room_with_a_narrow_door_is_proven_unreachable(room):
    """The free-space search proves that the footprint cannot pass the 10 cm door: every
    blocked cell wholly in collision, so no motion at all reaches the goal."""
    spec = room.planning
    bodies = assembly_bodies(room.assembly)
    world = World(spec.workspace, tuple(spec.obstacles), bodies, 0.34)
    got = reachability.search(bodies, world.grown, world.inner, spec.start, spec.goal,
                              spec.goal_tolerance_position, spec.goal_tolerance_angle,
                              cell=17.0 / 24, headings=72)
    assert got.reachable is False and got.proof
    assert "proof" in got.describe("cm")


def test_a_wider_door_is_reachable(room, tmp_path):
    """The same room with a 30 cm door: the proof search must not claim anything."""
    spec = room.planning
    obstacles = list(spec.obstacles[:3]) + [np.array([[130, 75], [135, 75], [135, 80],
                                                      [130, 80]])]
    bodies = assembly_bodies(room.assembly)
    world = World(spec.workspace, tuple(obstacles), bodies, 0.34)
    for proof in (True, False):
        got = reachability.search(bodies, world.grown, world.inner, spec.start, spec.goal,
                                  spec.goal_tolerance_position, spec.goal_tolerance_angle,
                                  proof=proof)
        assert got.reachable is True


def test_plan_in_the_room_says_no_plan_with_a_proof(room):
    """``plan`` refuses the room's query as unreachable (when the proof finishes within its
    share of the limit; on a very busy machine it may not, and the search then fails)."""
    with pytest.raises(PlanningFailed) as err:
        plan_mod.plan(room, seed=1, steps=400, time_limit=30)
    if err.value.status == "unreachable":
        assert "proof" in str(err.value)


@pytest.mark.parametrize(("pace", "seconds"), [(1.0, 1.5), (2.0, 3.0), (3.0, 4.0)])
def test_the_no_plan_proof_gets_its_share_in_cpu_time(room, monkeypatch, pace, seconds):
    """The proof's share of a 10 s limit (15 %) is CPU time: stretched by the load's pace, at
    most 40 % of the limit in wall time (a recording stand-in for the proof answers no)."""
    asked = []

    def fake(*args, deadline=None, **kw):
        asked.append(deadline - time.perf_counter())
        return reachability.Reach(False, True, 1.0, 36, 0.0)

    monkeypatch.setattr(plan_mod, "no_plan", fake)
    monkeypatch.setattr(plan_mod.Reserve, "slowdown", lambda self: pace)
    monkeypatch.setattr(strategies.Lattice, "early", lambda self, ctx: False)
    with pytest.raises(PlanningFailed, match="no plan exists"):
        plan_mod.plan(room, seed=1, time_limit=10)
    assert len(asked) == 1 and asked[0] == pytest.approx(seconds, abs=0.05)


def test_the_fine_rungs_run_only_when_the_preparation_found_no_path(monkeypatch):
    """The free-space search's first rungs run before the search; the whole floor in fine
    cells only after the strategy's preparation, and only when it found no path (a recording
    stand-in for the ladder answers "reachable"): the corridor's lattice finds its path in the
    preparation (its first look made to find none), so the fine rungs never run; with the
    lattice made to find none there, they run once, in what the first rungs left of the
    proof's share, going on from the first rungs' answer. The lattice's backward search
    (its no-path check) is timed as a stage of its own."""
    sc = load_scenario(ROOT / "scenarios" / "corridor.yaml")
    calls = []

    def fake(*args, deadline=None, ladder=None, sampled=True, last=None):
        calls.append((ladder, sampled, last, deadline - time.perf_counter()))
        return reachability.Reach(True, True, 1.0, 36, 0.01)

    monkeypatch.setattr(plan_mod, "no_plan", fake)
    monkeypatch.setattr(strategies.Lattice, "early", lambda self, ctx: False)
    spent, real_back = [], strategies.Lattice._backward

    def timed_back(self, ctx):
        t = time.perf_counter()
        real_back(self, ctx)
        spent.append(time.perf_counter() - t)

    monkeypatch.setattr(strategies.Lattice, "_backward", timed_back)
    r = plan_mod.plan(sc, seed=1, time_limit=20)
    assert [c[0] for c in calls] == [reachability.LADDER[:reachability.FIRST_RUNGS]]
    assert calls[0][1] is False and "no_plan_fine" not in dict(r.stage_times)
    # the backward search is its own stage, not part of the bound's
    assert [k for k, _ in r.stage_times][:5] == ["early", "no_plan", "no_path", "bound",
                                                 "prepare"]
    assert len(spent) == 1 and dict(r.stage_times)["no_path"] >= spent[0]
    calls.clear()
    monkeypatch.setattr(strategies.Lattice, "has_path", lambda self: False)
    plan_mod.plan(sc, seed=1, steps=3000, time_limit=20)
    assert [c[0] for c in calls] == [reachability.LADDER[:reachability.FIRST_RUNGS],
                                     reachability.LADDER[reachability.FIRST_RUNGS:]]
    assert calls[1][1] is True and calls[1][2] is not None and calls[1][2].reachable
    assert calls[1][3] < calls[0][3]  # the rest of the same share


def test_animate_does_not_change_the_plan(tmp_path):
    """Issue 19 item 2: the animation is drawn after the timed part, so the same seed and
    steps give the same trajectory with or without it."""
    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    a = plan_mod.plan(sc, seed=2, steps=3000, time_limit=60, out_dir=tmp_path / "a",
                      animate=True)
    b = plan_mod.plan(sc, seed=2, steps=3000, time_limit=60, out_dir=tmp_path / "b")
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == \
        (tmp_path / "b" / "trajectory.csv").read_bytes()
    assert a.stopped_by == b.stopped_by != "time"
    assert any("after the timed part" in n for n in a.notes)


def test_a_full_turn_the_path_does_not_need_is_cut():
    """A path on the open floor with a full turn in place (a turning generator held for one
    whole revolution about its centre): the loop pass replaces the looped stretch by one
    word; no full turn is left, the duration drops, the certificate and the re-check hold."""
    from test_planning_v2 import _certify_and_recheck, _steering

    from stable_transport.planners.optimize import Path as WPath
    from stable_transport.planners.optimize import cut_loops

    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    cs, world, st, size = _steering(sc)
    start, goal = np.array(sc.planning.start, float), np.array(sc.planning.goal, float)
    mid = np.array([80.0, 60.0, 0.5])
    turn = csm.scale_to_speed(cs.turning_generators()[:1], cs.speed_linear,
                              cs.speed_angular)[0]
    loop = ((tuple(turn), 2 * math.pi / abs(turn[2])),)
    assert world.motion_free(mid, turn, loop[0][1])
    path = WPath([start, mid, mid, goal], [st.steer(start, mid), loop, st.steer(mid, goal)])
    before = path.duration
    segs = path.segments()
    traj = plan_mod.Trajectory(start=start, twists=np.array([t for t, _ in segs]),
                               durations=np.array([d for _, d in segs]),
                               labels=np.array(["P"] * len(segs)),
                               margins=np.ones(len(segs)), dt=0.05)
    assert plan_mod.count_loops(traj) == 1
    assert cut_loops(path, st) >= 1
    assert path.duration < before
    segs = path.segments()
    tw, d = np.array([t for t, _ in segs]), np.array([t for _, t in segs])
    traj, _ = plan_mod.certify(sc.assembly, start, tw, d, 0.05)
    assert plan_mod.count_loops(traj) == 0
    assert _certify_and_recheck(sc, world, path)


def test_the_path_ends_where_it_first_enters_the_goal_region():
    """``optimize.trim_tail``: a path that runs on through the goal region is cut, on the
    steering grid, at the first grid time inside 0.999 of the tolerances; what is left is the
    same motion up to there (a prefix: free and certified as before). A path that enters
    the region only at its end, or starts inside it, is left alone."""
    from stable_transport.planners.optimize import TRIM_SHRINK, trim_tail
    from stable_transport.planners.optimize import Path as WPath
    from stable_transport.trajectory import pose_error

    push = (0.0, 7.0, 0.0)  # 7 cm/s straight ahead (+x at heading -pi/2)
    start = np.array([0.0, 0.0, -math.pi / 2])
    goal, tol_p, tol_a, grid = np.array([30.0, 0.0, -math.pi / 2]), 3.0, 0.1, 0.001
    run_on = WPath([start, [70.0, 0.0, -math.pi / 2]], [((push, 10.0),)])
    saved = trim_tail(run_on, goal=goal, tol_position=tol_p, tol_angle=tol_a, grid=grid)
    t_in = math.ceil((30.0 - TRIM_SHRINK * tol_p) / 7.0 / grid - 1e-6) * grid
    assert run_on.duration == pytest.approx(t_in, abs=1e-9)
    assert saved == pytest.approx(10.0 - t_in, abs=1e-9)
    assert run_on.links[0][0][0] == push and len(run_on.w) == 2
    ep, ea = pose_error(run_on.w[-1], goal)
    assert ep <= TRIM_SHRINK * tol_p and ea <= tol_a
    assert ep > TRIM_SHRINK * tol_p - 7.0 * grid - 1e-9  # not a grid step later than needed
    # through a waypoint inside the region: the links after it go
    two = WPath([start, [28.0, 0.0, -math.pi / 2], [70.0, 0.0, -math.pi / 2]],
                [((push, 4.0),), ((push, 6.0),)])
    assert trim_tail(two, goal=goal, tol_position=tol_p, tol_angle=tol_a, grid=grid) > 5.9
    assert len(two.links) <= 2 and two.duration == pytest.approx(t_in, abs=1e-9)
    # far segments are skipped by the reach test, and still advance the pose
    far = np.array([-100.0, 0.0, -math.pi / 2])
    three = WPath([far, [-30.0, 0.0, -math.pi / 2], [40.0, 0.0, -math.pi / 2]],
                  [((push, 10.0),), ((push, 10.0),)])
    trim_tail(three, goal=goal, tol_position=tol_p, tol_angle=tol_a, grid=grid)
    t2 = math.ceil((60.0 - TRIM_SHRINK * tol_p) / 7.0 / grid - 1e-6) * grid
    assert three.duration == pytest.approx(10.0 + t2, abs=1e-9)
    assert pose_error(three.w[-1], goal)[0] <= TRIM_SHRINK * tol_p
    # entering only at its end, or starting inside: unchanged
    exact = WPath([start, [7.0 * t_in, 0.0, -math.pi / 2]], [((push, t_in),)])
    assert trim_tail(exact, goal=goal, tol_position=tol_p, tol_angle=tol_a, grid=grid) == 0
    assert exact.duration == t_in
    inside = WPath([goal, goal + [40.0, 0, 0]], [((push, 40.0 / 7.0),)])
    assert trim_tail(inside, goal=goal, tol_position=tol_p, tol_angle=tol_a, grid=grid) == 0
    assert inside.duration == pytest.approx(40.0 / 7.0)


def test_graph_size_progress_samples_and_units(tmp_path):
    """Issue 19 items 1 and 4: the search's graph after the solve, progress samples at a
    fixed interval over the whole timed part (from 0 to its end), and a unit for every number
    of the JSON and the summary's length."""
    sc = load_scenario(ROOT / "scenarios" / "corridor.yaml")
    r = plan_mod.plan(sc, seed=3, steps=3000, time_limit=60)
    assert r.graph_states and r.graph_motions and r.graph_motions <= r.graph_states
    t = np.array([s[0] for s in r.progress_samples])
    assert t[0] == 0.0 and t[-1] == pytest.approx(r.total_time, abs=0.05)
    steps = np.diff(t[:-1])
    np.testing.assert_allclose(steps, plan_mod.PROGRESS_INTERVAL, atol=1e-6)
    best = np.array([s[1] for s in r.progress_samples])
    assert np.all(np.diff(best[np.isfinite(best)]) <= 1e-12)  # never worse later
    assert best[-1] == pytest.approx(r.duration, rel=1e-9) or best[-1] <= r.duration
    j = report.as_json(r, "cm")
    numbers = [k for k, v in j.items() if isinstance(v, (int, float)) and not isinstance(
        v, bool) and k != "seed"]
    assert set(numbers) <= set(j["units"]), set(numbers) - set(j["units"])
    assert j["units"]["length"] == "cm"
    assert "length: " in report.summary(r, "cm") and " cm\n" in report.summary(r, "cm")
    # where the timed part went: every stage once, in order, adding up to the timed part
    # (the default lattice strategy looks first; its path makes the no-plan search moot)
    assert r.planner == "lattice"
    assert list(j["stage_times"]) == ["early", "bound", "prepare", "rounds", "polish",
                                      "certificate", "check"]
    sst = plan_mod.plan(sc, planner="sst", seed=3, steps=3000, time_limit=60)
    # (SST's preparation finds no path: the fine rungs of the free-space search follow it)
    assert [k for k, _ in sst.stage_times] == ["no_plan", "bound", "prepare", "no_plan_fine",
                                               "rounds", "polish", "certificate", "check"]
    assert j["units"]["stage_times"] == "s"
    assert all(v >= 0 for v in j["stage_times"].values())
    assert sum(j["stage_times"].values()) <= r.total_time + 1e-9
    out = plan_mod.plan(sc, seed=3, steps=3000, time_limit=60, out_dir=tmp_path / "o")
    stages = dict(out.stage_times)
    assert list(stages)[-1] == "files"
    assert sum(stages.values()) == pytest.approx(out.total_time, abs=1e-6)


def test_a_failed_plan_reports_its_timed_part(room, capsys):
    """``plan --json`` of a query with no plan still says how long its timed part took."""
    from stable_transport.cli import main

    assert main(["plan", str(room.path), "--json", "--steps", "300", "--seed", "1",
                 "--time-limit", "30"]) == 1
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["found"] is False and out["planning_time"] >= 0
    assert out["units"]["planning_time"] == "s"


def test_every_strategy_is_a_planner_choice():
    """``scenario.PLANNERS`` (YAML and ``--planner``) names exactly the OMPL planners and the
    strategies of :mod:`stable_transport.planners.strategies`, each of which can be made."""
    from stable_transport import scenario
    from stable_transport.planners import ompl_adapter, strategies

    assert set(scenario.PLANNERS) == set(ompl_adapter.PLANNERS) | set(strategies.STRATEGIES)
    for name in scenario.PLANNERS:
        s = strategies.make(name)
        assert s.planner in ompl_adapter.PLANNERS and s.name == name
