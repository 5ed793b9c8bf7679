"""One certified twist into the goal region (planners/steering.py ``Steering.into``, and the
shortening's :func:`planners.optimize.into_goal`).

A short manoeuvre whose exact goal pose no word reaches quickly (the twist it needs points just
outside the cone) is often one arc to a pose a little off the goal, inside its tolerances: a
random query on the held-out parking map (a 11.4 cm move with a 35 degree turn) was planned in
16.44 s, turning 324 degrees the long way round, and is one 1.30 s arc now. Checked here:
every word ``into`` returns ends inside the goal region (by ``se2``'s own exponential), holds a
twist of the control set within the speed limits, is no faster than the free-space certificate
bound (an independent lower bound), and a plan of such a query is that one arc.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from conftest import floor_steering, planning_floor, shipped_path
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stable_transport import control_set as csm
from stable_transport import se2
from stable_transport.planners import free_bound as fb
from stable_transport.planners import optimize
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.bounds import inscribed_radius
from stable_transport.scenario import scenario_from_dict
from stable_transport.trajectory import pose_error

TOL_P, TOL_A = 3.0, math.radians(10)
START = np.array([100.0, 66.0, math.radians(125.2295)])
"""The held-out query's start, moved to the open floor (its goal: :data:`OFFSET`)."""
OFFSET = (-8.3916, 7.7416, math.radians(35.4751))
"""Its goal relative to the start: 11.4 cm up and to the left, turned 35.5 degrees."""


@pytest.fixture(scope="module")
def floor():
    sc, cs, bodies = planning_floor()
    steering, _ = floor_steering(sc, cs, bodies)
    box = fb.origin_box(sc.planning.workspace, inscribed_radius(bodies))
    return sc, cs, steering, box


def _goal(start, offset):
    return np.array([start[0] + offset[0], start[1] + offset[1], start[2] + offset[2]])


def _check_word(cs, start, goal, word, tol_p=TOL_P, tol_a=TOL_A):
    """The word's end by ``se2.exp`` (not the planner's kernel) lies in the goal region; its
    twist is in the control set and within the speed limits. Returns its duration."""
    assert len(word) == 1
    (tw, t), = word
    tw = np.asarray(tw, float)
    end = se2.compose(np.asarray(start, float)[None], se2.exp(tw[None], np.array([t])))[0]
    ep, ea = pose_error(end, goal)
    assert ep <= 0.999 * tol_p * (1 + 1e-9) and ea <= 0.999 * tol_a * (1 + 1e-9)
    assert bool(cs.contains(tw[None], tol=0.0)[0])
    assert math.hypot(tw[0], tw[1]) <= cs.speed_linear * (1 + 1e-9)
    assert abs(tw[2]) <= cs.speed_angular * (1 + 1e-9)
    assert t > 0
    return float(t)


def test_a_short_turn_no_word_makes_quickly_is_one_arc_into_the_region(floor):
    sc, cs, steering, box = floor
    goal = _goal(START, OFFSET)
    exact = steering.steer(START, goal)  # to the goal pose itself
    word = steering.into(START, goal, TOL_P, TOL_A)
    t = _check_word(cs, START, goal, word)
    assert t < 2.0
    assert exact is None or sum(d for _, d in exact) > 3 * t
    bound = fb.free_bound(cs, box, START, goal, tol_position=TOL_P, tol_angle=TOL_A)
    assert bound.duration <= t + 1e-9
    # a time limit shorter than the arc: nothing
    assert steering.into(START, goal, TOL_P, TOL_A, max_time=t - 1e-6) is None


def test_no_twist_is_aimed_where_the_cone_cannot_point(floor):
    """A goal straight behind the start: no single forward twist gets there."""
    sc, cs, steering, _ = floor
    goal = _goal(START, (-30 * math.cos(START[2]), -30 * math.sin(START[2]), 0.0))
    assert steering.into(START, goal, TOL_P, TOL_A) is None


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.floats(0, 1), st.floats(0, 0.95), st.floats(0.2, 4.0), st.floats(-math.pi, math.pi),
       st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5),
       st.floats(0.5, 4.0), st.floats(0.02, 0.3))
def test_every_word_into_the_region_is_certified_and_no_faster_than_the_bound(
        floor, ua, ub, hold, th0, ox, oy, oa, tol_p, tol_a):
    """Goals a certified twist reaches (held ``hold`` s from a random heading), moved inside
    half their tolerances: whatever ``into`` returns ends in the region, is certified and is no
    faster than the free-space certificate bound and the straight-line bound."""
    sc, cs, steering, box = floor
    start = np.array([100.0, 66.0, th0])
    tw = cs.control(np.array([[ua, ub, 1.0]]))[0]
    end = se2.compose(start[None], se2.exp(tw[None], np.array([hold])))[0]
    goal = end + np.array([ox * tol_p, oy * tol_p, oa * tol_a])
    word = steering.into(start, goal, tol_p, tol_a)
    if word is None:
        return
    t = _check_word(cs, start, goal, word, tol_p, tol_a)
    bound = fb.free_bound(cs, box, start, goal, tol_position=tol_p, tol_angle=tol_a,
                          knots=(24,))
    assert bound.duration <= t + 1e-9
    assert (math.hypot(*(goal[:2] - start[:2])) - tol_p) / cs.speed_linear <= t + 1e-9


def test_a_goal_one_certified_twist_reaches_is_reached_as_fast(floor):
    """Seeded goals a twist inside the cone reaches in 1-4 s, moved inside half their
    tolerances: ``into`` finds a word for every one, none slower than that twist."""
    sc, cs, steering, _ = floor
    rng = np.random.default_rng(2)
    for _ in range(40):
        ua, ub, hold, th0 = rng.uniform(0, 1), rng.uniform(0, 0.9), rng.uniform(1, 4), \
            rng.uniform(-math.pi, math.pi)
        tol_p, tol_a = rng.uniform(0.5, 4), rng.uniform(0.02, 0.3)
        start = np.array([100.0, 66.0, th0])
        tw = cs.control(np.array([[ua, ub, 1.0]]))[0]
        end = se2.compose(start[None], se2.exp(tw[None], np.array([hold])))[0]
        goal = end + rng.uniform(-0.5, 0.5, 3) * np.array([tol_p, tol_p, tol_a])
        word = steering.into(start, goal, tol_p, tol_a)
        assert word is not None, (start, goal)
        assert _check_word(cs, start, goal, word, tol_p, tol_a) <= hold + steering.dt + 1e-9


def test_the_shortening_replaces_a_long_tail_by_the_arc(floor):
    """A path that turns the long way round (the search's answer) loses its tail to the arc;
    with ``max_turn`` below the arc's heading span it is kept."""
    sc, cs, steering, _ = floor
    goal = _goal(START, OFFSET)
    # a long way round: one full-speed turn of the control set for 300 degrees, then the arc
    g = csm.scale_to_speed(cs.generators, cs.speed_linear, cs.speed_angular)
    cw = g[np.argmin(g[:, 2])]
    t_cw = math.radians(300) / abs(cw[2])
    mid = se2.compose(START[None], se2.exp(cw[None], np.array([t_cw])))[0]
    tail = steering.into(mid, goal, TOL_P, TOL_A)
    if tail is None:  # the detour's end cannot reach the goal in one twist: a plain two-leg path
        tail = steering.steer(mid, goal)
    assert tail is not None
    path = optimize.Path([START, mid, optimize.end_pose(mid, tail)], [((tuple(cw), t_cw),), tail])
    before = path.duration
    assert optimize.into_goal(path, steering, goal=goal, tol_position=TOL_P, tol_angle=TOL_A,
                              max_turn=math.radians(1)) is False
    assert path.duration == before
    assert optimize.into_goal(path, steering, goal=goal, tol_position=TOL_P, tol_angle=TOL_A)
    assert len(path.links) == 1 and path.duration < 2.0 < before
    _check_word(cs, START, goal, path.links[0])


def test_a_plan_of_the_short_manoeuvre_is_the_arc():
    d = yaml.safe_load(shipped_path("open_floor").read_text())
    goal = _goal(START, OFFSET)
    d["planning"].update(start=[float(START[0]), float(START[1]), math.degrees(START[2])],
                         goal=[float(goal[0]), float(goal[1]), math.degrees(goal[2])],
                         goal_tolerance={"position": TOL_P, "angle": math.degrees(TOL_A)})
    res = plan_mod.plan(scenario_from_dict(d, file="short.yaml"), time_limit=30, seed=1,
                        steps=4000)
    assert res.trajectory.duration < 2.0
    assert res.lower_bound.ratio(res.trajectory.duration) < 1.1
