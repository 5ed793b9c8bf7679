"""The free-space certificate bound (planners/free_bound.py).

The control polytope holds every twist the planner can use; the a-posteriori check of ``dV/dt``
is a true lower bound (against dense evaluation) and catches a certificate that is too steep;
analytic cases (a straight push, a goal behind the start); and the property that matters: no
motion of the control set reaches the goal faster than the bound, with the exact steering
words as the independent method (hypothesis) and the planner's own plans.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import floor_steering, planning_floor
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from stable_transport import control_set as csm
from stable_transport.planners import free_bound as fb
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.bounds import inscribed_radius
from stable_transport.planners.kinematics import se2_exp


@pytest.fixture(scope="module")
def floor():
    sc, cs, bodies = planning_floor()
    box = fb.origin_box(sc.planning.workspace, inscribed_radius(bodies))
    return sc, cs, bodies, box


def _inside(points, verts, tol=1e-9):
    hull = ConvexHull(np.vstack([verts, np.zeros(3)]))  # with the cone's apex
    scale = np.max(np.abs(verts))
    return np.all(points @ hull.equations[:, :3].T + hull.equations[:, 3] <= tol * scale, axis=1)


def test_the_polytope_holds_every_control(floor):
    _, cs, _, _ = floor
    verts = fb.control_polytope(cs)
    rng = np.random.default_rng(5)
    u = rng.uniform(0, 1, (4000, 3))
    tw = np.vstack([cs.control(u), cs.control(u) * rng.uniform(0, 1, (4000, 1)),
                    csm.scale_to_speed(cs.generators, cs.speed_linear, cs.speed_angular)])
    assert _inside(tw, verts).all()
    # and it is not much larger: its vertices keep the speed limits up to the 32-gon
    assert np.all(np.linalg.norm(verts[:, :2], axis=1)
                  <= cs.speed_linear / math.cos(math.pi / fb.DISC_SIDES) * (1 + 1e-9))
    assert np.all(np.abs(verts[:, 2]) <= cs.speed_angular * (1 + 1e-9))


def test_verified_slope_is_below_the_dense_minimum_and_catches_a_steep_certificate(floor):
    _, cs, _, box = floor
    U = fb.control_polytope(cs)
    (x0, y0), (x1, y1) = box
    corners = np.array([[x0, y0], [x1, y0], [x0, y1], [x1, y1]]) - [(x0 + x1) / 2,
                                                                       (y0 + y1) / 2]
    rng = np.random.default_rng(2)
    n = 24
    c = rng.normal(0, 0.05, (n, 2))
    f = rng.normal(0, 2.0, n)
    lower = fb.verified_slope(c, f, U, corners)
    # dense evaluation of dV/dt at every corner and vertex
    h = 2 * math.pi / n
    worst = math.inf
    for i in range(n):
        j = (i + 1) % n
        for tau in np.linspace(0, 1, 401):
            th = (i + tau) * h
            cc = (1 - tau) * c[i] + tau * c[j]
            rv = np.column_stack([math.cos(th) * U[:, 0] - math.sin(th) * U[:, 1],
                                  math.sin(th) * U[:, 0] + math.cos(th) * U[:, 1]])
            for p in corners:
                g = U[:, 2] * ((c[j] - c[i]) / h @ p) + rv @ cc + U[:, 2] * (f[j] - f[i]) / h
                worst = min(worst, float(g.min()))
    assert lower <= worst
    assert lower >= worst - 0.05 * abs(worst)
    # a constant c of norm 1 / v: dV/dt = c . R v reaches -1 exactly (a push against c)
    cst = np.tile([1.0 / cs.speed_linear, 0.0], (n, 1))
    s = fb.verified_slope(cst, np.zeros(n), U, corners)
    assert -1.0 / math.cos(math.pi / fb.DISC_SIDES) - 0.02 <= s <= -0.99


def test_straight_push_is_not_exceeded(floor):
    sc, cs, _, box = floor
    d = cs.translations(1)[0]
    d = d[:2] / np.linalg.norm(d[:2])  # a certified translation direction (body = floor here)
    start = np.array([box[0][0] + 60, box[0][1] + 60, 0.0])
    for dist in (5.0, 40.0, 90.0):
        goal = np.array([*(start[:2] + dist * d), 0.0])
        got = fb.free_bound(cs, box, start, goal, tol_position=1.0, tol_angle=0.05)
        exact = (dist - 1.0) / cs.speed_linear  # straight at full speed: the fastest
        assert got.duration <= exact + 1e-9
        assert got.duration >= 0.9 * exact


def _behind(cs, box, dist):
    """A start at the box's centre (heading 0) and a goal ``dist`` straight behind it, against
    the cone's first translation, same heading."""
    d = cs.translations(1)[0][:2]
    d = d / np.linalg.norm(d)
    (x0, y0), (x1, y1) = box
    start = np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0])
    return start, np.array([*(start[:2] - dist * d), 0.0])


def test_a_goal_behind_costs_the_turn_round(floor):
    """The goal 40 cm straight behind, same heading: the distance bound is 40 / v, but a
    forward-only assembly must turn round and back; the certificate sees part of it (7.37 s
    against 5.57 s on this floor: an affine-in-position certificate cannot see it all)."""
    sc, cs, _, box = floor
    assert not cs.reverse
    start, goal = _behind(cs, box, 40.0)
    got = fb.free_bound(cs, box, start, goal, tol_position=1.0, tol_angle=0.05)
    assert got.duration > 1.25 * (40 - 1.0) / cs.speed_linear
    assert got.knots == fb.KNOTS[-1]


def test_a_deadline_in_the_past_claims_nothing(floor):
    sc, cs, _, box = floor
    got = fb.free_bound(cs, box, (100, 100, 0), (50, 100, 0), tol_position=1.0,
                        tol_angle=0.1, deadline=0.0)
    assert got.duration == 0.0 and got.knots == 0


def _steering(cs, sc, bodies):
    return floor_steering(sc, cs, bodies)  # the box only: what the bound assumes


def _word_vs_bound(floor, start, goal, knots=(24,)):
    """``(word duration, bound)`` for one pair of poses, or None (a pose or every word
    leaves the box)."""
    sc, cs, bodies, box = floor
    steer, world = _steering(cs, sc, bodies)
    if not (world.pose_free(*start) and world.pose_free(*goal)):
        return None
    word = steer.steer(start, goal)
    if word is None:
        return None
    pose = np.asarray(start, float)
    for tw, t in word:
        pose = se2_exp(pose, tw, t)[0]
    assert np.allclose(pose[:2], goal[:2], atol=1e-4)
    got = fb.free_bound(cs, box, start, goal, tol_position=0.0, tol_angle=0.0, knots=knots)
    return sum(t for _, t in word), got.duration


@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.floats(0.2, 0.8), st.floats(0.2, 0.8), st.floats(-math.pi, math.pi),
       st.floats(-60, 60), st.floats(-60, 60), st.floats(-math.pi, math.pi))
def test_no_word_beats_the_bound(floor, fx, fy, th0, dx, dy, th1):
    """The exact steering words (an independent construction of feasible motions) never reach
    the goal sooner than the bound says, whatever the poses (the word kept in the box)."""
    (x0, y0), (x1, y1) = floor[3]
    start = np.array([x0 + fx * (x1 - x0), y0 + fy * (y1 - y0), th0])
    got = _word_vs_bound(floor, start, np.array([start[0] + dx, start[1] + dy, th1]))
    if got is not None:
        assert got[1] <= got[0] + 1e-9


def test_words_and_bounds_over_many_pairs(floor):
    """The same comparison over 40 seeded pairs, most of them compared (so the property test
    above is not vacuous), at the planner's knots; the bound is a fair part of the words'
    durations (median at least half)."""
    (x0, y0), (x1, y1) = floor[3]
    rng = np.random.default_rng(11)
    ratios = []
    for _ in range(40):
        start = np.array([rng.uniform(x0 + 40, x1 - 40), rng.uniform(y0 + 40, y1 - 40),
                          rng.uniform(-math.pi, math.pi)])
        goal = np.array([*(start[:2] + rng.uniform(-50, 50, 2)), rng.uniform(-math.pi, math.pi)])
        got = _word_vs_bound(floor, start, goal, knots=fb.KNOTS)
        if got is not None:
            assert got[1] <= got[0] + 1e-9
            ratios.append(got[1] / got[0])
    assert len(ratios) >= 25
    assert np.median(ratios) >= 0.5


def test_plans_are_not_shorter_than_the_bound_with_its_free_part(floor):
    """The planner's lower bound now includes the certificate: a short query with the goal
    behind the start (the free part is above the path part; since stop 38 the route part,
    10.44 s against 6.26 s, is above both) still plans at or above it."""
    sc, cs, _, box = floor
    spec = sc.planning
    (x0, y0), (x1, y1) = spec.workspace
    start = np.array([(x0 + x1) / 2 + 20, (y0 + y1) / 2, 0.0])
    d = cs.translations(1)[0][:2]
    c, s = math.cos(start[2]), math.sin(start[2])
    back = -np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]]) / np.linalg.norm(d)
    import dataclasses

    goal = (float(start[0] + 35 * back[0]), float(start[1] + 35 * back[1]), float(start[2]))
    sc2 = dataclasses.replace(sc, planning=dataclasses.replace(spec, start=tuple(start),
                                                               goal=goal))
    res = plan_mod.plan(sc2, time_limit=20, seed=1, steps=20000)
    lb = res.lower_bound
    assert lb.free_time > lb.path_time
    assert lb.duration == max(lb.path_time, lb.heading_time, lb.gate_time, lb.free_time,
                              lb.route_time)
    assert res.trajectory.duration >= lb.duration - 1e-9


def test_reverse_pushes_and_a_line_are_held_and_not_exceeded(floor, block_frictionless_path):
    """With reverse pushes allowed (the cone and its negation) every control is in the
    polytope and a goal straight behind costs no more than backing up to it; a line control
    set (straight pushes only) is not exceeded along its line either."""
    import dataclasses

    sc, cs, _, box = floor
    rev = dataclasses.replace(cs, reverse=True)
    verts = fb.control_polytope(rev)
    u = np.random.default_rng(8).uniform(0, 1, (3000, 3))
    tw = rev.control(u)
    assert (tw[:, 0] < 0).any() and _inside(tw, verts).all()
    start, goal = _behind(cs, box, 40.0)
    got = fb.free_bound(rev, box, start, goal, tol_position=1.0, tol_angle=0.05)
    assert 0 < got.duration <= (40 - 1.0) / cs.speed_linear + 1e-9
    line_sc, line, line_bodies = planning_floor(block_frictionless_path.stem)
    assert line.kind == "line"
    lv = fb.control_polytope(line)
    assert np.allclose(np.linalg.norm(lv[:, :2], axis=1), line.speed_linear)
    lbox = fb.origin_box(line_sc.planning.workspace, inscribed_radius(line_bodies))
    p0 = np.array([(lbox[0][0] + lbox[1][0]) / 2, (lbox[0][1] + lbox[1][1]) / 2, 0.0])
    dl = lv[0, :2] / np.linalg.norm(lv[0, :2])
    for dist in (2.0, 10.0):
        g = np.array([*(p0[:2] + dist * dl), 0.0])
        b = fb.free_bound(line, lbox, p0, g, tol_position=0.5, tol_angle=0.05).duration
        assert b <= (dist - 0.5) / line.speed_linear + 1e-9
