"""Search strategy ``lattice`` (issue 22, planning v3): hybrid A* over the certified motion
primitives (planners/lattice.py). A U-turn around a wall and the small bug trap of
test_planning_lead.py: the path is found, every move is free under the shapely reference check
and every twist in the certified cone; the search is deterministic, respects its deadline and
step budget, and gives up at once when the assembly is walled in."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stable_transport import control_set as csm
from stable_transport.planners import lattice, optimize
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.planners.kinematics import se2_exp
from stable_transport.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "benchmarks" / "maps"))
import check_trajectory as ct  # noqa: E402
import convert  # noqa: E402  (the open-floor assembly of the public maps)

HEAD = convert.ASSEMBLY + """\
planning:
  workspace: {workspace}
  obstacles: {obstacles}
  start: {start}
  goal: {goal}
  goal_tolerance: {{position: 3, angle: 10}}
  speed: {{linear: 7, angular: 20}}
  time_limit: 600
  seed: 1
"""
UTURN = dict(name="u-turn", workspace=[[0, 0], [220, 170]],
             obstacles=[[[0, 80], [150, 80], [150, 90], [0, 90]]],
             start=[20, 20, 0], goal=[30, 125, 180])
"""A wall from the left edge to x = 150 splits the floor: out along the lower lane, round the
wall's end, back along the upper lane (the goal faces the other way)."""
TRAP = dict(name="small bug trap", workspace=[[0, 0], [240, 150]],
            obstacles=[[[60, 100], [185, 100], [185, 105], [60, 105]],
                       [[60, 40], [185, 40], [185, 45], [60, 45]],
                       [[60, 45], [65, 45], [65, 100], [60, 100]]],
            start=[80, 55, 0], goal=[25, 60, 90])
WALLED = dict(name="walled in", workspace=[[0, 0], [240, 150]],
              obstacles=[[[40, 30], [110, 30], [110, 35], [40, 35]],
                         [[40, 95], [110, 95], [110, 100], [40, 100]],
                         [[40, 35], [45, 35], [45, 95], [40, 95]],
                         [[105, 35], [110, 35], [110, 95], [105, 95]]],
              start=[60, 50, 0], goal=[180, 60, 90])
"""The start inside a closed box (room for the footprint, no door), the goal outside."""


def _scenario(tmp_path_factory, spec):
    p = tmp_path_factory.mktemp("lat") / "map.yaml"
    p.write_text(HEAD.format(**spec))
    return load_scenario(p)


@pytest.fixture(scope="module")
def uturn(tmp_path_factory):
    return _scenario(tmp_path_factory, UTURN)


@pytest.fixture(scope="module")
def trap(tmp_path_factory):
    return _scenario(tmp_path_factory, TRAP)


@pytest.fixture(scope="module")
def walled(tmp_path_factory):
    return _scenario(tmp_path_factory, WALLED)


def _setup(sc):
    spec = sc.planning
    cs, _ = plan_mod._control_set_stage(sc)
    turns, pushes = plan_mod._turns_and_pushes(cs)
    bodies = assembly_bodies(sc.assembly)
    size = plan_mod._size(bodies)
    world = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * size)
    step = plan_mod.STEP_FRACTION * size / (spec.speed_linear + spec.speed_angular
                                            * world.radius)
    dt = step / max(1, math.ceil(step / plan_mod.MAX_DT - 1e-9))
    return cs, world, turns, pushes, size, step, dt


def _search(sc, **kw):
    spec = sc.planning
    cs, world, turns, pushes, size, step, dt = _setup(sc)
    fam = np.vstack([turns, pushes])
    r = lattice.search(world, fam, turns, pushes, cs.polygon, cs.basis, cs.length_scale,
                       False, spec.speed_linear, spec.speed_angular, step=step, dt=dt,
                       start=spec.start, goal=spec.goal,
                       tol_position=spec.goal_tolerance_position,
                       tol_angle=spec.goal_tolerance_angle, size=size, **kw)
    return r, cs, world


def _check_path(sc, r, cs, world):
    """Waypoints chain up, every move is free (shapely reference check), every twist certified
    (in the cone), the end within the goal tolerances."""
    spec = sc.planning
    assert r.found and r.status == "found"
    assert np.allclose(r.wps[0], spec.start)
    assert len(r.wps) == len(r.links) + 1
    twists = []
    for p, lk, q in zip(r.wps[:-1], r.links, r.wps[1:], strict=True):
        pose = np.asarray(p, float)
        for tw, t in lk:
            assert t > 0
            assert world.motion_free_shapely(pose, tw, t)
            twists.append(tw)
            pose = se2_exp(pose, tw, t)[0]
        assert np.allclose(pose[:2], q[:2], atol=1e-6) and abs(pose[2] - q[2]) < 1e-6
    assert np.all(cs.contains(np.array(twists)))
    end = r.wps[-1]
    goal = np.asarray(spec.goal, float)
    assert math.hypot(*(end[:2] - goal[:2])) <= spec.goal_tolerance_position * (1 + 1e-9)
    dth = (end[2] - goal[2] + math.pi) % (2 * math.pi) - math.pi
    assert abs(dth) <= spec.goal_tolerance_angle * (1 + 1e-9)


def test_the_u_turn_is_found_free_and_certified(uturn):
    r, cs, world = _search(uturn)
    _check_path(uturn, r, cs, world)
    # the wall is passed at its end: some waypoint lies beyond x = 150
    assert max(float(p[0]) for p in r.wps) > 150
    # consecutive moves with the same primitive are merged into one link
    singles = [lk[0][0] for lk in r.links if len(lk) == 1]
    assert all(a != b for a, b in zip(singles, singles[1:], strict=False))


def test_the_trap_is_left_by_its_mouth(trap):
    r, cs, world = _search(trap)
    _check_path(trap, r, cs, world)
    assert max(float(p[0]) for p in r.wps) > 185  # out of the cup's open end


def test_the_same_input_gives_the_same_path(uturn):
    a, _, _ = _search(uturn)
    b, _, _ = _search(uturn)
    assert a.expansions == b.expansions and len(a.links) == len(b.links)
    for p, q in zip(a.wps, b.wps, strict=True):
        assert np.array_equal(p, q)
    assert a.links == b.links


def test_a_passed_deadline_stops_the_search_before_it_expands(uturn):
    import time

    r, _, _ = _search(uturn, deadline=time.perf_counter())
    assert r.status == "time" and not r.found and r.expansions == 0


def test_the_step_budget_is_never_exceeded(uturn):
    full, _, _ = _search(uturn)
    budget = full.checks * lattice.STEPS // 3
    r, _, _ = _search(uturn, max_steps=budget)
    assert r.status == "budget" and not r.found
    assert 0 < r.checks * lattice.STEPS <= budget


def test_a_changed_collision_kernel_source_recompiles_the_search(monkeypatch, tmp_path):
    """numba keys the cached search by ``lattice.py`` alone, but compiles ``fastgeom``'s
    kernels into it: :func:`lattice.fresh_cache` flushes the cached search when the stamp of
    both sources beside numba's cache differs (a checkout that changed ``fastgeom.py`` alone
    ran old collision code on a new packed layout), and only then."""
    import types

    flushed = []
    cache = types.SimpleNamespace(_cache_path=str(tmp_path), flush=lambda: flushed.append(1))
    monkeypatch.setattr(lattice, "_search", types.SimpleNamespace(_cache=cache))
    monkeypatch.setattr(lattice, "_FRESH", [])
    assert lattice.fresh_cache() is True and flushed == [1]  # no stamp yet
    assert lattice.fresh_cache() is False  # once per process
    monkeypatch.setattr(lattice, "_FRESH", [])
    assert lattice.fresh_cache() is False and flushed == [1]  # the same sources
    stamp = tmp_path / "lattice._search.sources"
    stamp.write_text("the sources of another version")
    monkeypatch.setattr(lattice, "_FRESH", [])
    assert lattice.fresh_cache() is True and flushed == [1, 1]
    assert stamp.read_text() != "the sources of another version"


def _new_search(sc):
    spec = sc.planning
    cs, world, turns, pushes, size, step, dt = _setup(sc)
    return lattice.Search(world, np.vstack([turns, pushes]), turns, pushes, cs.polygon,
                          cs.basis, cs.length_scale, False, spec.speed_linear,
                          spec.speed_angular, step=step, dt=dt, start=spec.start,
                          goal=spec.goal, tol_position=spec.goal_tolerance_position,
                          tol_angle=spec.goal_tolerance_angle, size=size)


@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(pieces=st.lists(st.integers(1, 3000), min_size=1, max_size=5),
       stop_first=st.booleans())
def test_a_search_run_on_in_pieces_ends_as_one_run(uturn, pieces, stop_first):
    """:class:`lattice.Search` stopped by a step budget (or a passed deadline) and run on,
    any number of times, finds the path one uninterrupted run finds, with the same counts:
    none of its work is lost or done twice (the strategy's first look, preparation and round
    0 go on with one search)."""
    import time

    one = _new_search(uturn).run()
    s = _new_search(uturn)
    if stop_first:
        r = s.run(deadline=time.perf_counter())
        assert r.status == "time" and r.expansions == 0 and s.open
    used = 0
    for p in pieces:
        used += p * lattice.STEPS
        r = s.run(max_steps=used)
        if r.found:
            break
        assert r.status == "budget" and s.open and r.checks * lattice.STEPS <= used
    r = s.run()
    assert r.found and not s.open and s.run() is r  # an ended search gives its end again
    assert (r.expansions, r.nodes, r.checks, r.steer_tries) == (
        one.expansions, one.nodes, one.checks, one.steer_tries)
    assert r.links == one.links
    assert all(np.array_equal(p, q) for p, q in zip(r.wps, one.wps, strict=True))


def test_walled_in_gives_up_at_once(walled):
    """The disc's field does not reach the start from the goal: no search at all."""
    r, _, _ = _search(walled)
    assert not r.found and r.wps is None
    assert r.status == "unreachable" and r.expansions == 0


def test_walled_in_without_the_field_exhausts_the_box(walled):
    """Without the field's pruning the search fills the closed box (a few thousand cells) and
    stops with the open list empty."""
    spec = walled.planning
    _, world, _, _, size, _, _ = _setup(walled)
    field = lattice.disc_field(world.bodies, world.grown, world.inner, spec.goal, size)
    flat = lattice.DiscField(dist=np.where(np.isfinite(field.dist), field.dist, 0.0),
                             lo=field.lo, h=field.h, centre=field.centre, radius=field.radius)
    r, _, _ = _search(walled, field=flat)
    assert r.status == "exhausted" and not r.found
    assert r.expansions < 20_000


def test_windows_hold_no_full_turn(trap):
    """Searched inside a heading window narrower than a turn, the path never turns a full
    turn (loop-free by construction)."""
    spec = trap.planning
    found = 0
    for win in lattice.windows(math.radians(0), spec.goal[2], n=8):
        r, cs, world = _search(trap, window=win)
        if r.found:
            found += 1
            _check_path(trap, r, cs, world)
            assert optimize.heading_span(spec.start[2], r.links) < 2 * math.pi - math.radians(1)
            assert plan_mod.count_loops(_trajectory(spec.start, r.links)) == 0
    assert found >= 1


def _trajectory(start, links):
    from stable_transport.trajectory import Trajectory

    segs = [s for lk in links for s in lk]
    tw = np.array([t for t, _ in segs], float)
    d = np.array([t for _, t in segs], float)
    return Trajectory(start=np.asarray(start, float), twists=tw, durations=d,
                      labels=np.full(len(d), "P"), margins=np.ones(len(d)), dt=0.05)


@pytest.mark.slow
def test_plan_with_the_lattice_is_certified_checked_and_reproducible(trap, tmp_path):
    """``plan --planner lattice`` on the trap: the first solution comes from the lattice, the
    path passes the certificate and the independent checker, and the same seed and steps give
    the same bytes."""
    a = plan_mod.plan(trap, planner="lattice", steps=3000, seed=1, out_dir=tmp_path / "a")
    assert a.planner == "lattice" and a.first_solution_time is not None
    assert np.all(a.trajectory.labels == "P")
    chk = ct.check_file(trap.path, tmp_path / "a" / "trajectory.csv")
    assert chk.ok, chk.summary()
    plan_mod.plan(trap, planner="lattice", steps=3000, seed=1, out_dir=tmp_path / "b")
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == \
        (tmp_path / "b" / "trajectory.csv").read_bytes()


def test_shortening_under_max_turn_never_turns_further(trap):
    """``shorten(max_turn=...)`` undoes every move after which the heading spans ``max_turn``:
    started from a lattice path, with ``max_turn`` just above that path's own heading range,
    the shortened path never spans more, and it is no longer than before."""
    from stable_transport.planners.steering import Steering

    spec = trap.planning
    r, cs, world = _search(trap)
    path = optimize.Path(r.wps, r.links)
    before, span = path.duration, optimize.heading_range(path)
    _, _, turns, pushes, size, _, dt = _setup(trap)
    steering = Steering(turns, pushes, dt, contains=cs.contains, world=world, control_set=cs,
                        scale=lambda t: csm.scale_to_speed(t, cs.speed_linear,
                                                           cs.speed_angular))
    cap = span + math.radians(2)
    seen = []
    new, moves = optimize.shorten(
        path, steering, goal=spec.goal, tol_position=spec.goal_tolerance_position,
        tol_angle=spec.goal_tolerance_angle, size=size, rng=np.random.default_rng(3),
        stop=lambda m: (seen.append(optimize.heading_range(path)) or m >= 300),
        pose_free=world.pose_free, max_turn=cap)
    assert moves == 300 and max(seen) < cap
    assert new.duration <= before + 1e-9


@pytest.mark.slow
def test_loops_avoid_plans_the_bug_trap_without_a_full_turn(tmp_path):
    """On the public bug trap the fastest path keeps a full turn (``loops: allow``, the
    default); ``--loops avoid`` finds one without any (slower), certified, passing the checker,
    and the same seed and steps give the same bytes."""
    sc = load_scenario(ROOT / "benchmarks" / "maps" / "bugtrap.yaml")
    looped = plan_mod.plan(sc, steps=20_000, seed=1, time_limit=120)
    assert looped.loops == 1
    runs = [plan_mod.plan(sc, steps=800_000, seed=1, time_limit=120, loops="avoid",
                          out_dir=tmp_path / k) for k in ("a", "b")]
    for r in runs:
        assert r.loops == 0 and r.duration > looped.duration
        assert r.stopped_by not in ("time",)
    chk = ct.check_file(sc.path, tmp_path / "a" / "trajectory.csv")
    assert chk.ok and "0 loop(s)" in chk.summary(), chk.summary()
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == \
        (tmp_path / "b" / "trajectory.csv").read_bytes()


CORNERED = dict(name="cornered", workspace=[[0, 0], [240, 150]], obstacles=[],
                start=[18, 26, -131], goal=[180, 100, 0])
"""The start faces the workspace's lower-left corner (a random query on the public passage map
drew it): the footprint could back out, so the free-space search finds the goal reachable, but
every certified motion pushes into the walls within a few cm."""


@pytest.fixture(scope="module")
def cornered(tmp_path_factory):
    return _scenario(tmp_path_factory, CORNERED)


def test_a_cornered_start_exhausts_the_lattice(cornered):
    r, _, _ = _search(cornered)
    assert r.status == "exhausted" and not r.found and r.expansions < 100


def test_a_cornered_start_is_answered_at_once_as_resolution_limited(cornered):
    """Both lattices exhausted (the first look's and the twice-as-fine one that confirms it):
    the run ends with that answer, said to be resolution-limited, long before the limit
    (before, it searched the whole limit and then said it had found nothing)."""
    import time

    from stable_transport.errors import PlanningFailed

    t0 = time.perf_counter()
    with pytest.raises(PlanningFailed) as info:
        plan_mod.plan(cornered, time_limit=300, seed=1)
    assert time.perf_counter() - t0 < 150  # not the limit (about 2 s on a quiet machine)
    err = info.value
    assert err.status == "exhausted"
    msg = str(err)
    assert "lattice of certified motions is exhausted" in msg
    assert "resolution-limited, not a proof" in msg
    assert "goal reachable in the free configuration space" in msg  # the proof did not close


def test_every_certified_move_from_the_cornered_start_hits_the_walls(cornered):
    """The independent check behind the answer: held for two assembly sizes of travel, each of
    the search's primitives from the start meets the walls grown by the planner's clearance
    (the shapely reference check, not the search's compiled one)."""
    spec = cornered.planning
    _, world, turns, pushes, size, _, _ = _setup(cornered)
    start = np.asarray(spec.start, float)
    for tw in np.vstack([turns, pushes]):
        speed = math.hypot(tw[0], tw[1]) + abs(tw[2]) * world.radius
        assert not world.motion_free_shapely(start, tuple(tw), 2 * size / speed), tw


@pytest.mark.parametrize(("fine", "found", "claim"), [("found", True, False),
                                                      ("exhausted", False, True),
                                                      ("time", False, False)])
def test_an_exhausted_first_look_is_confirmed_by_a_finer_lattice(monkeypatch, fine, found,
                                                                 claim):
    """The first look exhausted: the finer lattice's path is kept; only its exhaustion too is
    the resolution-limited no; a finer search the clock stopped claims nothing."""
    import types

    from stable_transport.planners import strategies

    calls = []

    def fake(ctx, seconds, max_steps, before_rounds=True, resume=None, **kw):
        calls.append(kw)
        status = "exhausted" if not kw else fine
        res = types.SimpleNamespace(status=status, nodes=7 if not kw else 70)
        return types.SimpleNamespace(found=status == "found", result=res,
                                     search=object() if status == "time" else None)

    monkeypatch.setattr(strategies.Lattice, "_lattice", staticmethod(fake))
    s = strategies.Lattice()
    ctx = types.SimpleNamespace(limit=10.0, steps=None)
    assert s.early(ctx) is found
    assert calls == [{}, dict(zip(("headings", "cell", "steps"), strategies.CONFIRM_LATTICE,
                                  strict=True))]
    s.backward_done = True  # (the backward check is another test's)
    assert (s.no_path(ctx) is not None) is claim
    if claim:
        assert "7 poses" in s.no_path(ctx) and "70 at" in s.no_path(ctx)


DEAD_END = ([284.157, 95.781, 166.763], [90.613, 17.441, 26.813])
"""A random query on the public random-polygons map (start, goal; degrees): the goal pose sits
between obstacles that only a handful of lattice poses lead into."""


@pytest.fixture(scope="module")
def dead_end_goal():
    import yaml

    from stable_transport.scenario import scenario_from_dict

    path = ROOT / "benchmarks" / "maps" / "random_polygons.yaml"
    data = yaml.safe_load(path.read_text())
    data["planning"]["start"], data["planning"]["goal"] = DEAD_END
    return scenario_from_dict(data, file=f"{path} (dead-end goal)")


def test_the_backward_search_finds_how_few_poses_lead_into_a_dead_end_goal(dead_end_goal):
    """Backwards from every seed of the goal region the lattice is exhausted after a handful
    of poses; backwards from the map's own goal it is not (it reaches the start)."""
    import yaml

    spec = dead_end_goal.planning
    cs, world, turns, pushes, size, step, dt = _setup(dead_end_goal)
    args = (cs, world, turns, pushes)
    kw = dict(step=step, dt=dt, tol_position=spec.goal_tolerance_position,
              tol_angle=spec.goal_tolerance_angle, size=size)
    back = lattice.backward(*args, **kw, start=spec.start, goal=spec.goal)
    assert back.status == "exhausted" and 0 < back.poses < 100 and back.path is None
    own = yaml.safe_load((ROOT / "benchmarks" / "maps" / "random_polygons.yaml").read_text())
    g = own["planning"]["goal"]
    back = lattice.backward(*args, **kw, start=spec.start,
                            goal=[g[0], g[1], math.radians(g[2])])
    assert back.status == "found" and back.path is not None
    seeds = lattice.goal_seeds(spec.goal, spec.goal_tolerance_position,
                               spec.goal_tolerance_angle)
    g = np.asarray(spec.goal, float)
    assert np.allclose(seeds[0], g) and len(seeds) == 7
    assert np.all(np.hypot(*(seeds[:, :2] - g[:2]).T) < spec.goal_tolerance_position)
    assert np.all(np.abs(seeds[:, 2] - g[2]) < spec.goal_tolerance_angle)


def test_a_backward_search_run_in_pieces_ends_as_one_run(dead_end_goal):
    """:class:`lattice.BackwardSearch`: a search stopped by its step budget and resumed
    (``backward(..., resume=...)``) piece by piece, to the same budget in all, reaches the
    same answer as one call: the exhaustion from the dead-end goal (every seed searched in
    turn) and the path from the map's own goal, with the same poses counted."""
    import yaml

    spec = dead_end_goal.planning
    cs, world, turns, pushes, size, step, dt = _setup(dead_end_goal)
    own = yaml.safe_load((ROOT / "benchmarks" / "maps" / "random_polygons.yaml").read_text())
    g = own["planning"]["goal"]
    for goal in (spec.goal, [g[0], g[1], math.radians(g[2])]):
        kw = dict(step=step, dt=dt, tol_position=spec.goal_tolerance_position,
                  tol_angle=spec.goal_tolerance_angle, size=size, start=spec.start, goal=goal)
        whole = lattice.backward(cs, world, turns, pushes, **kw, max_steps=10**9)
        assert whole.status in ("exhausted", "found") and whole.search is None
        got, pieces, budget, stops = lattice.Backward("time", 0), 0, 0, []
        while pieces == 0 or got.search is not None:
            budget += 60 + budget // 4  # from an expansion a piece on: seeds' searches cut
            got = lattice.backward(cs, world, turns, pushes, **kw, max_steps=budget,
                                   resume=got.search)
            pieces += 1
            if got.search is not None:
                assert got.status == "budget"
            if budget >= 10**6:
                break
            stops.append((budget, got.status, got.poses))
        assert pieces >= 3
        assert (got.status, got.poses) == (whole.status, whole.poses)
        if whole.path is not None:
            assert got.path.wps is not None and len(got.path.wps) == len(whole.path.wps)
            np.testing.assert_allclose(np.array(got.path.wps), np.array(whole.path.wps))
            assert got.path.links == whole.path.links
        for budget, status, poses in (stops[1], stops[-2]):  # stopped partway: as one call
            one = lattice.backward(cs, world, turns, pushes, **kw, max_steps=budget)
            assert (one.status, one.poses) == (status, poses)


@pytest.mark.parametrize("ends", ["forward", "backward", "exhausted", "share", "forward share",
                                  "forward ended", "end", "budget"])
def test_the_backward_search_takes_turns_with_the_forward_lattice(monkeypatch, ends):
    """:meth:`strategies.Lattice._backward_turns` on a clock of its own (each search uses its
    whole turn): the backward search from the goal region runs in turns of ``BACKWARD_TURN``
    s, each followed by a turn of the first forward lattice going on (without its finer
    confirmation), each search resuming its own. A forward path ends both; a backward path
    or exhaustion ends the turns; so does the backward search's share, and the end of the work
    before the rounds. Once the forward search cannot go on (its share used, or it ended) the
    backward search runs alone for the rest of its share; under a step budget it runs alone,
    once, for its whole share."""
    import types

    from stable_transport.planners import strategies

    now, calls, token = [0.0], [], object()
    clock = types.SimpleNamespace(perf_counter=lambda: now[0])
    monkeypatch.setattr(strategies, "time", clock)

    def query(ctx, seconds, before_rounds=True, **kw):
        return (), dict(seconds=seconds, **kw)

    def backward(*, seconds, resume=None, max_steps=None, **kw):
        calls.append(("back", round(seconds, 6), resume is token))
        n = sum(c[0] == "back" for c in calls)
        if ends == "backward" and n == 3:
            return lattice.Backward("found", 9, None)
        if ends == "exhausted" and n == 3:
            return lattice.Backward("exhausted", 9)
        now[0] += seconds
        return lattice.Backward("time" if max_steps is None else "budget", n, None,
                                None if max_steps is not None else token)

    s = strategies.Lattice()
    s.open_searches["coarse"] = object()  # the first look's search, stopped by its clock

    def forward(ctx, seconds, confirm=True):
        calls.append(("fwd", round(seconds - s.spent, 6), confirm))
        now[0] += seconds - s.spent
        s.spent = seconds
        n = sum(c[0] == "fwd" for c in calls)
        if ends == "forward" and n == 2:
            s.found = "path"
        if ends == "forward ended" and n == 2:
            s.open_searches.pop("coarse")  # (ended: 'memory', say)

    monkeypatch.setattr(strategies.Lattice, "_query", staticmethod(query))
    monkeypatch.setattr(lattice, "backward", backward)
    s._search = forward
    limit = 10.0
    share = min(strategies.BACKWARD_MAX, strategies.BACKWARD * limit)
    turn = strategies.BACKWARD_TURN
    s.spent = strategies.LATTICE_SHARE * limit - 1.5 * turn if ends == "forward share" else 0.5
    end = 3.5 * turn if ends == "end" else None  # passed within the second forward turn
    ctx = types.SimpleNamespace(limit=limit, steps=1000 if ends == "budget" else None,
                                end=None if end is None else (lambda: end))
    got = s._backward_turns(ctx)
    if ends == "budget":
        assert calls == [("back", share, False)] and got.status == "budget"
        return
    backs = [c for c in calls if c[0] == "back"]
    fwds = [c for c in calls if c[0] == "fwd"]
    assert [c[0] for c in calls][:3] == ["back", "fwd", "back"]
    assert all(not c[2] for c in fwds)
    assert [c[2] for c in backs] == [False] + [True] * (len(backs) - 1)  # each goes on
    assert sum(c[1] for c in backs) <= share + 1e-9
    if ends == "forward":
        assert got is None and len(backs) == 2 and len(fwds) == 2
        return
    assert got is not None
    if ends in ("backward", "exhausted"):
        assert got.status == ("found" if ends == "backward" else "exhausted")
        assert len(backs) == 3 and len(fwds) == 2
    elif ends == "share":  # the backward search's share used in turns
        assert got.status == "time" and all(c[1] == pytest.approx(turn) for c in calls)
        assert sum(c[1] for c in backs) == pytest.approx(share)
        assert [c[0] for c in calls] == ["back", "fwd"] * (len(backs) - 1) + ["back"]
    elif ends in ("forward share", "forward ended"):  # then alone, for the rest
        assert len(fwds) == 2 and [c[0] for c in calls][-1] == "back" and len(backs) == 3
        if ends == "forward share":
            assert fwds[-1][1] == pytest.approx(0.5 * turn)  # up to LATTICE_SHARE only
        assert backs[-1][1] == pytest.approx(share - 2 * turn)
        assert sum(c[1] for c in backs) == pytest.approx(share)
    else:  # the end of the work before the rounds, within a forward turn
        assert len(backs) == 2 and len(fwds) == 2 and now[0] >= end


def test_a_dead_end_goal_is_answered_at_once_as_resolution_limited(dead_end_goal):
    """The backward search from the goal region exhausted, twice as fine too: the run ends with
    that answer (before: the whole limit, SST included, then "no path found"; SST found none
    in 30 s either)."""
    import time

    from stable_transport.errors import PlanningFailed

    t0 = time.perf_counter()
    with pytest.raises(PlanningFailed) as info:
        plan_mod.plan(dead_end_goal, time_limit=300, seed=1)
    assert time.perf_counter() - t0 < 150  # not the limit (about 2 s on a quiet machine)
    assert info.value.status == "exhausted"
    msg = str(info.value)
    assert "enters the goal region from only" in msg and "searched backwards" in msg
    assert "resolution-limited, not a proof" in msg


def test_a_backward_path_run_forwards_is_a_plan_from_the_exact_start(dead_end_goal):
    """:func:`lattice.forward_of`: the backward search from the map's own goal reached the
    start's region; its moves reversed and negated, joined to the exact start by a steering
    word, replay from the start through every waypoint into the goal region, every move
    collision-free by the shapely reference check and every twist in the certified cone."""
    import yaml

    from stable_transport.planners.kinematics import se2_exp
    from stable_transport.planners.steering import Steering

    spec = dead_end_goal.planning
    cs, world, turns, pushes, size, step, dt = _setup(dead_end_goal)
    own = yaml.safe_load((ROOT / "benchmarks" / "maps" / "random_polygons.yaml").read_text())
    g = own["planning"]["goal"]
    goal = np.array([g[0], g[1], math.radians(g[2])])
    back = lattice.backward(cs, world, turns, pushes, step=step, dt=dt, start=spec.start,
                            goal=goal, tol_position=spec.goal_tolerance_position,
                            tol_angle=spec.goal_tolerance_angle, size=size)
    steer = Steering(turns, pushes, dt, world=world, control_set=cs).steer
    wps, links = lattice.forward_of(back.path, spec.start, steer, size)
    assert len(wps) == len(links) + 1
    np.testing.assert_allclose(wps[0], spec.start)
    pose = np.asarray(spec.start, float)
    for k, link in enumerate(links):
        for tw, d in link:
            assert d > 0 and cs.contains(np.atleast_2d(tw))[0], (k, tw)
            assert world.motion_free_shapely(pose, tw, d), (k, tw, d)
            pose = se2_exp(pose, np.asarray(tw), d)[0]
        assert np.hypot(*(pose[:2] - wps[k + 1][:2])) < 1e-6 * (1 + np.abs(pose[:2]).max()), k
        assert abs((pose[2] - wps[k + 1][2] + math.pi) % (2 * math.pi) - math.pi) < 1e-7
    err = np.hypot(*(pose[:2] - goal[:2]))
    turn = abs((pose[2] - goal[2] + math.pi) % (2 * math.pi) - math.pi)
    assert err <= spec.goal_tolerance_position and turn <= spec.goal_tolerance_angle


@pytest.mark.slow
def test_a_run_whose_forward_lattice_finds_nothing_plans_from_the_backward_path(monkeypatch):
    """The wiring of :meth:`strategies.Lattice._backward`: with every forward lattice search
    made to find nothing (its clock run out), the backward search from the goal region reaches
    the start's region, and that path, run forwards from the exact start, is the run's first
    path: the run plans, certifies and re-checks it as any other (before: SST rounds only)."""
    from stable_transport.planners import strategies

    def nothing(ctx, seconds, max_steps, **kw):  # a search the clock stopped: no claim
        res = lattice.LatticeResult(wps=None, links=None, status="time", expansions=0,
                                    nodes=1, checks=0, steer_tries=0, seconds=0.0,
                                    first_solution_time=None)
        return lattice.RoundSolution(found=False, status="lattice time",
                                     stopped_by="lattice time", propagations=0,
                                     first_solution_time=None, graph_states=1,
                                     graph_motions=0, wps=None, links=None, result=res)

    monkeypatch.setattr(strategies.Lattice, "_lattice", staticmethod(nothing))
    # the wiring, not the share: a loaded machine must not run the backward search out of time
    monkeypatch.setattr(strategies, "BACKWARD", 0.5)
    monkeypatch.setattr(strategies, "BACKWARD_MAX", 60.0)
    adopted = []
    real = strategies.Lattice._adopt

    def spy(self, ctx, path, t0):
        real(self, ctx, path, t0)
        adopted.append(self.back)

    monkeypatch.setattr(strategies.Lattice, "_adopt", spy)
    answers = {}
    solve = strategies.Lattice.solve

    def first_answer(self, problem, rnd, last_states):
        answers.setdefault(rnd, solve(self, problem, rnd, last_states))
        return answers[rnd]

    monkeypatch.setattr(strategies.Lattice, "solve", first_answer)
    sc = load_scenario(ROOT / "benchmarks" / "maps" / "random_polygons.yaml")
    result = plan_mod.plan(sc, time_limit=8, seed=1)
    assert len(adopted) == 1 and adopted[0] is not None and answers[0] is adopted[0]
    assert adopted[0].binding.endswith("backwards from the goal region)")
    spec = sc.planning
    end = result.trajectory.end
    assert np.hypot(*(end[:2] - np.asarray(spec.goal[:2]))) <= spec.goal_tolerance_position
    assert result.trajectory.duration >= result.lower_bound.duration


def test_a_backward_path_beside_a_forward_one_is_round_one():
    """Both searches found a path: round 0 is the forward search's, round 1 the backward
    search's (both are shortened; the faster is kept), then the lattice rounds in order; with
    the backward path alone, it is round 0."""
    import types

    from stable_transport.planners import strategies

    calls = []

    def fake(ctx, seconds, max_steps, **kw):
        calls.append(kw)
        return types.SimpleNamespace(found=True, stopped_by="done", result=None, status="found")

    s = strategies.Lattice()
    s._lattice = staticmethod(fake)
    ctx = types.SimpleNamespace(limit=10.0, steps=None, avoid_loops=False)
    forward, back = object(), object()
    s.found, s.back = forward, back
    assert s.prepare(ctx) == () and calls == []
    problem = types.SimpleNamespace(max_propagations=None, time_limit=5.0)
    assert s.solve(problem, 0, None) is forward
    assert s.solve(problem, 1, None) is back
    s.solve(problem, 2, None)
    weight, headings, cell = strategies.LATTICE_ROUNDS[0]
    assert calls[-1] == dict(before_rounds=False, weight=weight, headings=headings, cell=cell,
                             avoid_loops=False)  # a round's share is its own, not the stages'
    alone = strategies.Lattice()
    alone._search = lambda ctx, seconds: None  # the forward search finds nothing
    alone.back = back
    assert alone.prepare(ctx) == () and alone.solve(problem, 0, None) is back
    assert alone.back is None


def test_with_a_backward_path_the_forward_search_goes_on_only_briefly():
    """:meth:`strategies.Lattice.prepare`: with no path yet, the forward lattice goes on to
    ``LATTICE_SHARE`` of the limit; when the backward search already has one, only to
    ``LATTICE_WITH_BACK`` (less), and the backward path is round 0 when the forward search
    still has none."""
    import types

    from stable_transport.planners import strategies

    assert strategies.LATTICE_WITH_BACK < strategies.LATTICE_SHARE
    ctx = types.SimpleNamespace(limit=10.0, steps=None, avoid_loops=False)
    for back, share in ((None, strategies.LATTICE_SHARE),
                        (object(), strategies.LATTICE_WITH_BACK)):
        s, asked = strategies.Lattice(), []
        s._search = lambda ctx, seconds, asked=asked: asked.append(seconds)
        s.last = types.SimpleNamespace(status="lattice time")
        s.back = back
        s.prepare(ctx)
        assert asked == [pytest.approx(share * ctx.limit)]
        assert s.found is back

@pytest.mark.parametrize(("limit", "coarse", "again"), [
    (10.0, "exhausted", []),  # the finer lattice had its whole share already
    (30.0, "exhausted", ["fine 6 on"]),  # a longer share: the finer lattice only, going on
    (10.0, "time", ["coarse 2.5 on"]),  # the first lattice stopped by its clock: it goes on
])
def test_a_second_look_repeats_only_what_can_end_otherwise(monkeypatch, limit, coarse, again):
    """:meth:`strategies.Lattice.prepare` after a first look that found nothing: the searches
    are deterministic, so an exhausted first lattice is not run again, and the finer lattice
    only with a longer share than it had (a random intel-lab query ran both again for the
    same 1.5 s, which could only end as before: 1.95 s of a 5 s limit); a search the clock
    stopped goes on where it was, for what its share has left (its first 0.5 s or 3 s are not
    searched again)."""
    import types

    from stable_transport.planners import strategies

    calls, made, now = [], [], [0.0]

    def fake(ctx, seconds, max_steps, before_rounds=True, resume=None, **kw):
        calls.append(f"{'fine' if kw else 'coarse'} {round(seconds, 3):g}"
                     + (" on" if resume is not None else ""))
        now[0] += seconds  # each search uses its whole share
        assert resume is None or resume is made[-1]  # the search the clock stopped
        status = "time" if kw else coarse
        made.append(object())
        return types.SimpleNamespace(found=False, status=status,
                                     result=types.SimpleNamespace(status=status, nodes=5),
                                     search=made[-1] if status == "time" else None)

    monkeypatch.setattr(strategies.Lattice, "_lattice", staticmethod(fake))
    monkeypatch.setattr(strategies.time, "perf_counter", lambda: now[0])
    s = strategies.Lattice()
    ctx = types.SimpleNamespace(limit=limit, steps=None)
    assert s.early(ctx) is False
    first = [f"coarse {min(strategies.LATTICE_EARLY_MAX, strategies.LATTICE_EARLY * limit):g}"]
    if coarse == "exhausted":
        share = min(strategies.LATTICE_CONFIRM_MAX, strategies.LATTICE_CONFIRM * limit)
        first.append(f"fine {share:g}")
    assert calls == first
    del calls[:]
    s.backward_done = True  # (the backward check is another test's)
    s.prepare(ctx)
    assert calls == again
    assert s.exhausted is None  # a search the clock stopped claims nothing


@pytest.mark.parametrize(("steps", "goes_on"), [(None, True), (40000, False)])
def test_round_0_lets_the_first_lattice_go_on(monkeypatch, steps, goes_on):
    """No path before the rounds, the first lattice stopped by the clock: round 0 lets that
    same search go on (``GO_ON`` of the round's time, the rounds' own clock) and its path is
    the first path, the lattice rounds following it; under a step budget round 0 is SST as
    before (the path must not depend on where the clock stopped the search)."""
    import types

    from stable_transport.planners import ompl_adapter, strategies

    opened, calls = object(), []

    def fake(ctx, seconds, max_steps, before_rounds=True, resume=None, **kw):
        calls.append((round(seconds, 6), before_rounds, resume is opened, kw))
        return types.SimpleNamespace(found=True, status="found", stopped_by="done",
                                     result=None, search=None)

    monkeypatch.setattr(strategies.Lattice, "_lattice", staticmethod(fake))
    monkeypatch.setattr(ompl_adapter, "solve", lambda problem: "sst")
    s = strategies.Lattice()
    s.ctx = types.SimpleNamespace(limit=10.0, steps=steps, avoid_loops=False)
    s.open_searches["coarse"] = opened
    problem = types.SimpleNamespace(max_propagations=steps, time_limit=4.0)
    sol = s.solve(problem, 0, None)
    if not goes_on:
        assert sol == "sst" and calls == []
        return
    assert calls == [(strategies.GO_ON * 4.0, False, True, {})]
    assert s.found is sol and "coarse" not in s.open_searches
    s.solve(problem, 1, None)  # the first lattice round follows the path
    weight, headings, cell = strategies.LATTICE_ROUNDS[0]
    assert calls[-1][3] == dict(weight=weight, headings=headings, cell=cell, avoid_loops=False)


def _context(end):
    from stable_transport.planners import strategies

    z = np.zeros(3)
    return strategies.Context(bodies=(), size=1.0, obstacles=(), inner=None, start=z, goal=z,
                              tol_position=1.0, tol_angle=0.1, speed_linear=1.0,
                              speed_angular=1.0, directions=np.zeros(1), limit=10.0, end=end)


def test_a_search_before_the_rounds_stops_at_the_end_of_their_share_of_the_limit():
    """:meth:`strategies.Context.until`: a search before the rounds may take its own share,
    but never past the end the run gives (its deadline less the reserve); a round's lattice
    search is not held to it (its share is the round's)."""
    import time

    from stable_transport.planners import strategies

    t_end = time.perf_counter() + 0.25
    ctx = _context(lambda: t_end)
    assert ctx.until(100.0) == t_end
    assert ctx.until(0.0) <= t_end
    assert strategies.Lattice._query(ctx, 100.0)[1]["deadline"] == t_end
    assert strategies.Lattice._query(ctx, 100.0, False)[1]["deadline"] > t_end + 99.0
    assert _context(None).until(2.0) > t_end  # library use: no end given


def test_the_work_before_the_rounds_ends_inside_the_limit(monkeypatch):
    """Each stage before the rounds has its own share of the limit (the lattice's first look
    and its finer confirmation, the bound, the no-plan proof, the backward search, the
    preparation); on a large map each may run to its cap, and the shares add up to more than
    the limit (a random intel-lab query: 5.05-5.18 s used of a 5 s limit before the first
    round). With every share made endless, every deadline the run hands out before the
    rounds still ends inside the limit, and the run plans (SST rounds: the lattice searches
    here report that the clock stopped them)."""
    from stable_transport.planners import strategies

    endless = 1e6
    for name in ("LATTICE_EARLY", "LATTICE_EARLY_MAX", "LATTICE_CONFIRM", "LATTICE_CONFIRM_MAX",
                 "BACKWARD", "BACKWARD_MAX", "LATTICE_SHARE", "LATTICE_WITH_BACK"):
        monkeypatch.setattr(strategies, name, endless)
    for name in ("NOPLAN_SHARE", "NOPLAN_MAX", "NOPLAN_WALL", "BOUND_SHARE", "BOUND_WALL"):
        monkeypatch.setattr(plan_mod, name, endless)
    deadlines = []
    res = lattice.LatticeResult(wps=None, links=None, status="time", expansions=0, nodes=1,
                                checks=0, steer_tries=0, seconds=0.0, first_solution_time=None)

    def stopped(*args, deadline, **kw):
        deadlines.append(("lattice", deadline))
        return lattice.RoundSolution(found=False, status="lattice time",
                                     stopped_by="lattice time", propagations=0,
                                     first_solution_time=None, graph_states=1,
                                     graph_motions=0, wps=None, links=None, result=res)

    def backward(*args, deadline, **kw):
        deadlines.append(("backward", deadline))
        return lattice.Backward(status="time", poses=1)

    real_no_plan, real_bound = plan_mod.no_plan, plan_mod.lower_bound

    def no_plan(*args, deadline, **kw):
        deadlines.append(("no_plan", deadline))
        return real_no_plan(*args, deadline=deadline, **kw)

    def lower_bound(*args, deadline, **kw):
        deadlines.append(("bound", deadline))
        return real_bound(*args, deadline=deadline, **kw)

    monkeypatch.setattr(lattice, "solve_round", stopped)
    monkeypatch.setattr(lattice, "backward", backward)
    monkeypatch.setattr(plan_mod, "no_plan", no_plan)
    monkeypatch.setattr(plan_mod, "lower_bound", lower_bound)
    runs = []
    real_early = plan_mod._Run.early

    def early(self, strategy, controls):
        runs.append(self)
        return real_early(self, strategy, controls)

    monkeypatch.setattr(plan_mod._Run, "early", early)
    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    # 6 s, not 3: with every share endless the work before the rounds runs to its end, and
    # at load 8.5 a 3 s run left its SST rounds 0.02 s (2.13 s of free-space search)
    result = plan_mod.plan(sc, planner="lattice", time_limit=6, seed=1)
    assert result.trajectory.duration > 0
    kinds = [k for k, _ in deadlines]
    assert kinds[0] == "lattice" and "backward" in kinds
    assert kinds.index("no_plan") < kinds.index("bound")  # a "no" does not wait for the bound
    assert all(d < runs[0].deadline for _, d in deadlines), deadlines


@pytest.mark.parametrize("fits", [True, False])
def test_a_search_with_no_path_at_the_guess_goes_on_to_the_least_reserve(monkeypatch, fits):
    """The rounds reach the deadline the guess leaves with no path (made so here: every
    lattice search and the first SST round find nothing): the search goes on, to the deadline
    the least reserve a path can need leaves (``_Run._least``), the path it finds is kept and
    the run still ends inside its limit (before: "no path found" with the guess's time
    unused, at load 7.5 after 5.29 s of a 10 s limit)."""
    import dataclasses
    import time

    from stable_transport.planners import ompl_adapter

    res = lattice.LatticeResult(wps=None, links=None, status="time", expansions=0, nodes=1,
                                checks=0, steer_tries=0, seconds=0.0, first_solution_time=None)

    def stopped(*args, **kw):
        return lattice.RoundSolution(found=False, status="lattice time",
                                     stopped_by="lattice time", propagations=0,
                                     first_solution_time=None, graph_states=1,
                                     graph_motions=0, wps=None, links=None, result=res)

    monkeypatch.setattr(lattice, "solve_round", stopped)
    monkeypatch.setattr(lattice, "backward", lambda *a, **k: lattice.Backward("time", 1))
    rounds, real_solve = [], ompl_adapter.solve

    def solve(problem):
        rounds.append(time.perf_counter() + problem.time_limit)  # where the round must end
        if len(rounds) == 1:  # the search up to the guess's deadline finds nothing
            return real_solve(dataclasses.replace(problem, time_limit=0.0))
        return real_solve(problem)

    monkeypatch.setattr(ompl_adapter, "solve", solve)
    runs, real_rounds = [], plan_mod._Run._rounds

    def _rounds(self, strategy, reserve, shortening):
        runs.append((self, self._guess(), self._least()))
        return real_rounds(self, strategy, reserve, shortening)

    monkeypatch.setattr(plan_mod._Run, "_rounds", _rounds)
    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    if not fits:  # a late path whose own reserve does not fit is refused, and said so
        from stable_transport.planners.reserve import Reserve

        monkeypatch.setattr(Reserve, "of", lambda self, path, safety=1.5: 1e3)
        with pytest.raises(plan_mod.PlanningFailed, match="found a path lasting") as err:
            plan_mod.plan(sc, planner="lattice", time_limit=6, seed=1)
        assert err.value.status == "timeout" and len(rounds) == 2
        return
    result = plan_mod.plan(sc, planner="lattice", time_limit=6, seed=1)
    assert result.trajectory.duration > 0 and len(rounds) >= 2  # (SST rounds follow a path)
    run, guess, least = runs[0]
    assert least < guess
    assert rounds[0] <= run.deadline - guess + 0.05  # the first round: the guess's deadline
    assert rounds[1] > rounds[0]  # the second went on past it, and not past the least's
    assert rounds[1] <= run.deadline - 0.5 * least
    assert result.total_time <= 6.0


@pytest.mark.parametrize(("pace", "share"), [(1.0, 0.05), (2.0, 0.10), (10.0, 0.15)])
def test_the_bound_has_its_share_in_cpu_time(monkeypatch, pace, share):
    """The bound's visibility graph stops after ``BOUND_SHARE`` of the limit stretched by the
    load's pace, at most ``BOUND_WALL`` of it: at load 7 a graph of 0.18 s quiet had 0.5 s of
    wall time, did not end, and a 1.08 plan was reported against the straight line's bound
    as 6.7."""
    import time

    from stable_transport.planners.reserve import Reserve

    monkeypatch.setattr(Reserve, "slowdown", lambda self: pace)
    windows, real_bound = [], plan_mod.lower_bound

    def lower_bound(*args, deadline, **kw):
        windows.append(deadline - time.perf_counter())
        return real_bound(*args, deadline=deadline, **kw)

    monkeypatch.setattr(plan_mod, "lower_bound", lower_bound)
    sc = load_scenario(ROOT / "scenarios" / "corridor.yaml")
    plan_mod.plan(sc, planner="lattice", time_limit=10, seed=1, steps=4000)
    assert len(windows) == 1
    assert share * 10 - 0.05 <= windows[0] <= share * 10


FAR = (1e6, -2.5e6)
"""CAD-like coordinates: 10 km and 25 km from the origin in cm (the public maps moved there plan
the same, stop 29: bounds equal to 1e-12, durations within the run-to-run spread)."""


def _moved(spec: dict, off) -> dict:
    def pt(p):
        return [p[0] + off[0], p[1] + off[1], *p[2:]]

    return dict(spec, workspace=[pt(p) for p in spec["workspace"]],
                obstacles=[[pt(p) for p in o] for o in spec["obstacles"]],
                start=pt(spec["start"]), goal=pt(spec["goal"]))


@pytest.mark.parametrize("spec", [UTURN, TRAP, WALLED, CORNERED], ids=lambda s: s["name"])
def test_the_same_query_far_from_the_origin_plans_the_same(spec, tmp_path_factory):
    """Translation invariance under a step budget: the query moved by ``FAR`` gives the same
    answer (a plan, walled in, or the lattice's resolution-limited no), the same bound, and
    the same pushes (the twists are in the assembly frame, the same wherever it is)."""
    from stable_transport.errors import PlanningFailed

    answers = []
    for off in ((0.0, 0.0), FAR):
        sc = _scenario(tmp_path_factory, _moved(spec, off))
        try:
            r = plan_mod.plan(sc, seed=1, steps=60000)
        except PlanningFailed as err:
            answers.append(("no", str(err.status)))
            continue
        answers.append((r.trajectory.duration, r.lower_bound.duration, r.trajectory.twists,
                        r.trajectory.start - np.array([*off, 0.0])))
    (a, b) = answers
    if a[0] == "no":
        assert b == a
        return
    assert b[0] == pytest.approx(a[0], rel=1e-9) and b[1] == pytest.approx(a[1], rel=1e-9)
    assert b[2].shape == a[2].shape and np.allclose(b[2], a[2], rtol=1e-7, atol=1e-9)
    assert np.allclose(b[3], a[3], atol=1e-6)


LANE = dict(name="a 50 cm lane", workspace=[[0, 0], [240, 120]],
            obstacles=[[[0, 0], [240, 0], [240, 35], [0, 35]],
                       [[0, 85], [240, 85], [240, 120], [0, 120]]],
            start=[120, 60, -91], goal=[100, 51.43, -23])
"""A short move in a lane 50 cm wide whose goal faces away from the pushes: the search stays
near the goal for thousands of expansions, and no steering word joins, before a loop gets
there (a random parking3 query of the same kind spent 0.9 s of its 1.2 s first search in
steering tries)."""


def test_steering_tries_back_off_where_no_word_joins(tmp_path_factory, monkeypatch):
    """The analytic expansion's period doubles after every ``STEER_BACKOFF`` tries, so a search
    of N expansions tries at most ``STEER_BACKOFF (2 + log2 N)`` words; without the backoff the
    same query tries more than four times as many. Both paths are free, certified and end in
    the goal region."""
    sc = _scenario(tmp_path_factory, LANE)
    r, cs, world = _search(sc)
    _check_path(sc, r, cs, world)
    b = lattice.STEER_BACKOFF
    assert b > 0 and r.steer_tries <= b * (2 + math.log2(r.expansions))
    monkeypatch.setattr(lattice, "STEER_BACKOFF", 0)
    r0, _, _ = _search(sc)
    _check_path(sc, r0, cs, world)
    assert r0.steer_tries > 4 * r.steer_tries
