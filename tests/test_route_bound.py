"""The route-heading certificate bound (planners/route_bound.py).

The a-posteriori check of ``dT/dt`` is a true lower bound (against dense evaluation) and catches
a certificate that is too steep; the node distances are the exact shortest paths (against the
full visibility graph, every pair tested); the property that matters, checked along motions:
the certificate falls at most at rate 1 (``V``; ``W`` rises at most at rate 1) along random
motions of the control set among the obstacles, visibility events included; and no plan or
exact steering word is faster than the bound.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import shapely
from conftest import floor_steering, planning_floor
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from stable_transport import control_set as csm
from stable_transport.planners import bounds as B
from stable_transport.planners import plan as plan_mod
from stable_transport.planners import route_bound as rb
from stable_transport.planners.free_bound import control_polytope
from stable_transport.planners.kinematics import se2_exp

TOL_P, TOL_A = 3.0, math.radians(10)


@pytest.fixture(scope="module")
def shelves():
    """The shipped warehouse map (shelves and pallets), its control set and bodies."""
    sc, cs, bodies = planning_floor("warehouse")
    return sc, cs, bodies, plan_mod._size(bodies)


def _pose(x, y, deg):
    return np.array([x, y, math.radians(deg)])


def _geometry(sc, bodies, start, goal, obstacles=None):
    spec = sc.planning
    obstacles = spec.obstacles if obstacles is None else obstacles
    return B.bound_geometry(bodies, obstacles, spec.workspace, start, goal)


def _bound(shelves, start, goal, keep=None, obstacles=None):
    sc, cs, bodies, size = shelves
    return rb.route_bound(cs, _geometry(sc, bodies, start, goal, obstacles), start, goal,
                          tol_position=TOL_P, tol_angle=TOL_A, size=size, keep=keep)


def _path_time(shelves, start, goal):
    sc, _, bodies, _ = shelves
    spec = sc.planning
    return B.lower_bound(bodies=bodies, obstacles=spec.obstacles, start=start, goal=goal,
                         tol_position=TOL_P, tol_angle=TOL_A, speed_linear=spec.speed_linear,
                         speed_angular=spec.speed_angular, workspace=spec.workspace,
                         gates=False).path_time


def test_verified_slope_is_below_the_dense_minimum_and_catches_a_steep_certificate(shelves):
    _, cs, _, size = shelves
    U = control_polytope(cs, rb.DISC_SIDES)
    a = 1 / float(np.max(np.linalg.norm(U[:, :2], axis=1)))
    rng = np.random.default_rng(3)
    n, rho0 = 24, 2 * size
    for scale in (0.5, 3.0):
        h = np.abs(rng.normal(0, scale, n))
        got = rb.verified_slope(h, U, a, rho0)
        # dense: every family at 400 headings per interval
        d = 2 * math.pi / n
        tau = np.linspace(0, 1, 400)
        dense = math.inf
        for j in range(n):
            k = (j + 1) % n
            upar, gp, gh = rb._families(U, (j + tau) * d, rho0)
            hv = (1 - tau) * h[j] + tau * h[k]
            g = -a * upar + gp * (h[k] - h[j]) / d + gh * hv[None, :, None]
            dense = min(dense, float(g.min()))
        assert got <= dense + 1e-12
        assert got >= dense - 0.01  # and not far below it
    steep = np.zeros(n)
    steep[3] = 50.0
    assert rb.verified_slope(steep, U, a, rho0) < -1.5


def test_node_distances_are_the_exact_shortest_paths(shelves):
    """Through its last bend, each node's distance equals the full visibility graph's (every
    pair of nodes tested), from either end."""
    sc, _, bodies, _ = shelves
    start, goal = _pose(160, 142, 180), _pose(310, 142, 0)
    g = rb._graph(_geometry(sc, bodies, start, goal)[2], start[:2], goal[:2])
    n = len(g.nodes)
    i, j = np.triu_indices(n, 1)
    segs = shapely.linestrings(np.stack([g.nodes[i], g.nodes[j]], axis=1))
    free = ~shapely.intersects(g.blocker, segs)
    w = np.hypot(*(g.nodes[i] - g.nodes[j]).T)
    from scipy.sparse import csr_matrix

    full = csr_matrix((np.r_[w[free], w[free]], (np.r_[i[free], j[free]],
                                                 np.r_[j[free], i[free]])), shape=(n, n))
    exact = dijkstra(full, indices=[0, 1])
    for end in (0, 1):
        ks = rb._term_nodes(g, end)
        got = rb._node_distances(g, ks, end)
        assert np.allclose(got, exact[end, ks], rtol=1e-12, atol=1e-9)
    # the reduced graph alone is long at some nodes (so the last-bend pass matters)
    assert np.any(g.dist[1, rb._term_nodes(g, 1)] > exact[1, rb._term_nodes(g, 1)] + 1e-6)


def _motions(shelves, union, rng, count, centre_of):
    """Random motions of the control set that keep the origin out of the grown obstacles:
    ``count`` pose sequences 0.1 s apart (six held twists each, extreme and inner ones)."""
    sc, cs, _, _ = shelves
    spec = sc.planning
    ws = np.asarray(spec.workspace, float)
    out = []
    for _ in range(count):
        while True:
            p = centre_of(rng) + rng.normal(0, 25, 2)
            if np.all(p > ws[0]) and np.all(p < ws[1]) and not union.covers(shapely.Point(p)):
                break
        traj = [np.array([*p, rng.uniform(-math.pi, math.pi)])]
        for _ in range(6):
            if rng.random() < 0.5:
                tw = csm.scale_to_speed(cs.generators[rng.integers(len(cs.generators))][None],
                                        spec.speed_linear, spec.speed_angular)[0]
            else:
                tw = cs.control(rng.uniform(0, 1, (1, 3)))[0]
            for _ in range(5):
                nxt = se2_exp(traj[-1], tw, 0.1)[0]
                if union.covers(shapely.Point(nxt[:2])):
                    break
                traj.append(nxt)
        if len(traj) > 1:
            out.append(np.array(traj))
    return out


def test_the_certificates_fall_at_most_at_rate_one_along_motions(shelves):
    """``V`` (anchored at the goal) falls, and ``W`` (anchored at the start) rises, at most at
    rate 1 along random motions of the control set among the shelves: near the start, the
    goal and anywhere, with the visibility of the nodes changing on the way."""
    sc, _, bodies, _ = shelves
    start, goal = _pose(160, 142, 180), _pose(310, 142, 0)
    keep = []
    got = _bound(shelves, start, goal, keep=keep)
    assert got.start > 0 and got.goal > 0
    union = _geometry(sc, bodies, start, goal)[2]
    shapely.prepare(union)
    rng = np.random.default_rng(17)
    ws = np.asarray(sc.planning.workspace, float)
    centres = [lambda r: start[:2], lambda r: goal[:2], lambda r: r.uniform(ws[0], ws[1])]
    motions = _motions(shelves, union, rng, 24, lambda r: centres[r.integers(3)](r))
    assert sum(len(m) - 1 for m in motions) > 300
    for cert in (keep[0], keep[1]):  # V and W at the first rho0
        sign = 1.0 if cert.anchor == 1 else -1.0
        worst = math.inf
        for m in motions:
            vals = np.array([cert.value(q[:2], q[2]) for q in m])
            worst = min(worst, float(np.min(sign * np.diff(vals) + 0.1)))
        assert worst >= -1e-9
        assert worst < 0.05  # the certificate is tight somewhere (the test is not vacuous)


def test_facing_away_from_the_route_costs_time_and_plans_respect_it(shelves):
    """In the lane below the shelves, a start facing away from the goal: the route bound is
    above the shortest-path bound by more than the free-space turn alone would make it
    vacuous, and the planner's path is not faster than the bound it reports."""
    sc, _, _, _ = shelves
    start, goal = _pose(125, 30, 180), _pose(240, 30, 0)
    got = _bound(shelves, start, goal)
    path = _path_time(shelves, start, goal)
    assert got.start > path + 2.0
    assert got.duration == max(got.start, got.goal)
    sc2 = dataclasses.replace(sc, planning=dataclasses.replace(
        sc.planning, start=tuple(start), goal=tuple(goal)))
    res = plan_mod.plan(sc2, time_limit=120, seed=1, steps=20000)  # (a cap: the steps decide)
    lb = res.lower_bound
    assert lb.route_time > 0
    assert lb.duration == max(lb.path_time, lb.heading_time, lb.gate_time, lb.free_time,
                              lb.route_time)
    assert res.trajectory.duration >= lb.duration - 1e-9


def test_the_goal_heading_counts_through_the_reversed_certificate(shelves):
    """A goal whose heading faces back along its route: ``W`` binds, ``V`` does not."""
    start, goal = _pose(160, 142, 0), _pose(310, 142, 180)
    got = _bound(shelves, start, goal)
    path = _path_time(shelves, start, goal)
    assert got.goal > path + 0.5
    assert got.start <= path + 1e-6


def test_a_deadline_in_the_past_and_a_walled_in_goal_claim_nothing(shelves):
    sc, cs, bodies, size = shelves
    start, goal = _pose(125, 30, 180), _pose(240, 30, 0)
    geom = _geometry(sc, bodies, start, goal)
    assert rb.route_bound(cs, geom, start, goal, tol_position=TOL_P, tol_angle=TOL_A,
                          size=size, deadline=0.0).duration == 0.0
    walled = (np.array([[220, 10], [260, 10], [260, 14], [220, 14]]),
              np.array([[220, 46], [260, 46], [260, 50], [220, 50]]),
              np.array([[220, 10], [224, 10], [224, 50], [220, 50]]),
              np.array([[256, 10], [260, 10], [260, 50], [256, 50]]))
    got = _bound(shelves, start, goal, obstacles=walled)  # the goal inside a closed box
    assert got.duration == 0.0


def test_a_goal_region_touching_an_obstacle_keeps_only_the_reversed_certificate(shelves):
    """``V`` needs the goal's own term over the whole goal region: with an obstacle in it, no
    ``V``; ``W`` still bounds."""
    sc, _, _, _ = shelves
    start, goal = _pose(160, 142, 0), _pose(310, 142, 180)
    near = tuple(sc.planning.obstacles) + (np.array([[312.5, 130], [320, 130], [320, 150],
                                                     [312.5, 150]]),)
    got = _bound(shelves, start, goal, obstacles=near)
    assert got.start == 0.0 and got.goal > 0


@pytest.fixture(scope="module")
def open_box():
    sc, cs, bodies = planning_floor()
    return sc, cs, bodies, plan_mod._size(bodies)


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.floats(0.2, 0.8), st.floats(0.2, 0.8), st.floats(-math.pi, math.pi),
       st.floats(-60, 60), st.floats(-60, 60), st.floats(-math.pi, math.pi))
def test_no_word_beats_the_bound(open_box, fx, fy, th0, dx, dy, th1):
    """The exact steering words (an independent construction of feasible motions, kept in
    the workspace box) never reach the goal sooner than the route bound says."""
    sc, cs, bodies, size = open_box
    (x0, y0), (x1, y1) = sc.planning.workspace
    start = np.array([x0 + fx * (x1 - x0), y0 + fy * (y1 - y0), th0])
    goal = np.array([start[0] + dx, start[1] + dy, th1])
    steer, world = floor_steering(sc, cs, bodies)
    if not (world.pose_free(*start) and world.pose_free(*goal)):
        return
    word = steer.steer(start, goal)
    if word is None:
        return
    geom = B.bound_geometry(bodies, (), sc.planning.workspace, start, goal)
    got = rb.route_bound(cs, geom, start, goal, tol_position=1e-6, tol_angle=1e-6, size=size)
    assert got.duration <= sum(t for _, t in word) + 1e-9


def test_a_corner_the_reduced_graph_misses_is_still_a_term():
    """A blunt spike on the floor of a pocket: its apex is a convex corner that no line
    supports at both ends, so the reduced graph never reaches it, yet a path to it exists and
    a motion could graze it: it is a term, with its exact distance (review of stop 38)."""
    outer = shapely.box(0, 0, 10, 10).difference(shapely.box(4, 2, 6, 11))
    spike = shapely.Polygon([(4.5, 2), (5, 2.2), (5.5, 2), (5.5, 1.9), (4.5, 1.9)])
    union = shapely.union_all([outer, spike])
    g = rb._graph(union, np.array([2.0, 12.0]), np.array([5.0, 14.0]))
    apex = int(np.argmin(np.hypot(*(g.nodes - [5, 2.2]).T)))
    assert g.corner[apex] and not np.isfinite(g.dist[1, apex])
    assert apex in rb._term_nodes(g, 1)
    d = rb._node_distances(g, np.array([apex]), 1)[0]
    assert d == pytest.approx(math.hypot(0, 14 - 2.2), rel=1e-12)  # straight up the pocket


def test_the_goal_region_nodes_hold_every_node_a_pose_of_it_sees(shelves):
    """Every node that some point of the goal disc sees (exact predicates, 400 points, an
    L-shaped obstacle's concave corner beside it) is among the region's nodes."""
    sc, _, bodies, _ = shelves
    start, goal = _pose(160, 142, 0), _pose(40, 229, 0)
    ell = tuple(sc.planning.obstacles) + (np.array([[20, 225], [34, 225], [34, 236], [47, 236],
                                                    [47, 250], [20, 250]]),)
    union = _geometry(sc, bodies, start, goal, ell)[2]
    g = rb._graph(union, start[:2], goal[:2])
    tol = 6.0
    got = set(rb._region_nodes(g, goal[:2], tol, 0).tolist())
    rng = np.random.default_rng(2)
    ks = rb._term_nodes(g, 0)
    seen = set()
    for _ in range(400):
        r, t = tol * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        q = goal[:2] + r * np.array([math.cos(t), math.sin(t)])
        if union.covers(shapely.Point(q)):
            continue
        seen |= set(ks[rb._visible(g, q, ks)].tolist())
    assert seen and seen <= got
