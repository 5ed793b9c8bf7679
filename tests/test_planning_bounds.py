"""The proven lower bound on a plan's duration (planners/bounds.py).

Analytic cases (open floor, one wall), the footprint terms (inscribed disk, gates), and the
property that matters: a lower bound never exceeds the duration of a plan actually found, over
random obstacle fields (hypothesis) and the shipped scenarios' words.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from stable_transport.errors import PlanningFailed
from stable_transport.planners import bounds
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SQUARE = (np.array([[-1.0, -1], [1, -1], [1, 1], [-1, 1]]),)


def test_open_floor_is_distance_less_tolerance_over_speed():
    lb = bounds.lower_bound(bodies=SQUARE, obstacles=(), start=(0, 0, 0), goal=(30, 40, 0.2),
                            tol_position=2.0, tol_angle=0.1, speed_linear=4.0,
                            speed_angular=1.0)
    assert lb.duration == pytest.approx((50 - 2) / 4)
    assert lb.inscribed_radius == pytest.approx(1.0)
    turn = bounds.lower_bound(bodies=SQUARE, obstacles=(), start=(0, 0, 0),
                              goal=(1, 0, 3.0), tol_position=2.0, tol_angle=0.1,
                              speed_linear=4.0, speed_angular=0.5)
    assert turn.duration == pytest.approx((3.0 - 0.1) / 0.5)  # the heading term binds


def test_detour_around_a_wall():
    """A thin wall x in [-0.1, 0.1], y in [-10, 10]: the origin (kept 1 from it by the
    inscribed disk) goes around an end. Around the wall grown with sharp corners the detour is
    ``2 hypot(18.9, 11) + 2.2``; the exact (rounded) grown wall is a little shorter to go round,
    and the bound's polygon is inscribed in it, so the bound lies just below."""
    wall = np.array([[-0.1, -10], [0.1, -10], [0.1, 10], [-0.1, 10]])
    lb = bounds.lower_bound(bodies=SQUARE, obstacles=(wall,), start=(-20, 0, 0),
                            goal=(20, 0, 0), tol_position=0.5, tol_angle=0.1,
                            speed_linear=1.0, speed_angular=1.0)
    sharp = 2 * math.hypot(18.9, 11) + 2.2
    assert sharp - 0.5 < lb.path_length <= sharp + 1e-9
    assert lb.duration >= (lb.path_length - 0.5) - 1e-9
    assert lb.waypoints[0][0] == -20 and lb.waypoints[-1][0] == 20


def test_walled_in_goal_is_unreachable():
    sc = load_scenario(ROOT / "scenarios" / "blocked_goal.yaml")
    spec = sc.planning
    lb = bounds.lower_bound(bodies=assembly_bodies(sc.assembly), obstacles=spec.obstacles,
                            start=spec.start, goal=spec.goal,
                            tol_position=spec.goal_tolerance_position,
                            tol_angle=spec.goal_tolerance_angle,
                            speed_linear=spec.speed_linear, speed_angular=spec.speed_angular)
    assert math.isinf(lb.duration)
    geometry = bounds.bound_geometry(assembly_bodies(sc.assembly), spec.obstacles,
                                     spec.workspace, spec.start, spec.goal)
    assert bounds.walled_in(geometry, spec.start, spec.goal)  # the exact test sees it too


def _rect(x, y, w, h):
    return np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]])


@settings(max_examples=40, deadline=None)
@given(st.floats(32, 62), st.floats(0, 4), st.lists(st.tuples(
    st.floats(0, 90), st.floats(0, 90), st.floats(1, 30), st.floats(1, 30)), max_size=4),
    st.floats(2, 98), st.floats(2, 20))
def test_walled_in_agrees_with_the_visibility_graph(gap_x, gap, boxes, gx, gy):
    """The exact, cheap walled-in test (one shapely difference) and the shortest path on the
    visibility graph agree: walled in exactly when the path is infinite. The start is inside a
    ring of walls (30..70, 3 thick) whose top wall has a gap ``gap`` wide (the grown walls close
    it below 2, the inscribed diameter), with random boxes about; the goal is below the
    ring."""
    ring = [_rect(30, 30, 40, 3), _rect(30, 30, 3, 40), _rect(67, 30, 3, 40),
            _rect(30, 67, gap_x - 30, 3), _rect(gap_x + gap, 67, 70 - gap_x - gap, 3)]
    obstacles = tuple(ring) + tuple(_rect(*b) for b in boxes)
    sx, sy = 50.0, 50.0
    ws = ((0.0, 0.0), (100.0, 100.0))
    start, goal = np.array([sx, sy, 0.0]), np.array([gx, gy, 0.0])
    geometry = bounds.bound_geometry(SQUARE, obstacles, ws, start, goal)
    _, _, union = geometry
    pts = [shapely.Point(p[:2]) for p in (start, goal)]
    assume(not any(union.buffer(1e-6).covers(p) for p in pts))
    got = bounds.shortest_path(union, start, goal, max_nodes=10_000)
    assert got is not None
    assert bounds.walled_in(geometry, start, goal) == math.isinf(got[0])


def test_gate_bound_tightens_the_s_bend():
    """The S-bend needs the assembly turned to pass under the second wall: the gate bound
    (footprint and heading at the walls) exceeds the origin's path bound."""
    sc = load_scenario(ROOT / "scenarios" / "s_bend.yaml")
    spec = sc.planning
    lb = bounds.lower_bound(bodies=assembly_bodies(sc.assembly), obstacles=spec.obstacles,
                            start=spec.start, goal=spec.goal,
                            tol_position=spec.goal_tolerance_position,
                            tol_angle=spec.goal_tolerance_angle,
                            speed_linear=spec.speed_linear, speed_angular=spec.speed_angular,
                            workspace=spec.workspace)
    free = bounds.lower_bound(bodies=assembly_bodies(sc.assembly), obstacles=spec.obstacles,
                              start=spec.start, goal=spec.goal,
                              tol_position=spec.goal_tolerance_position,
                              tol_angle=spec.goal_tolerance_angle,
                              speed_linear=spec.speed_linear,
                              speed_angular=spec.speed_angular, gates=False)
    # the gates beat the origin's path around the obstacles alone (issue 22: the walls now
    # tighten the path part too, beyond the gates here)
    assert lb.gate_time > free.path_time > 0
    assert lb.duration == max(lb.gate_time, lb.path_time) >= lb.gate_time


@pytest.fixture(scope="module")
def corridor():
    return load_scenario(ROOT / "scenarios" / "corridor.yaml")


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.filter_too_much])
@given(st.lists(st.tuples(st.floats(40, 230), st.floats(10, 160), st.floats(5, 40),
                          st.floats(5, 40)), min_size=1, max_size=4),
       st.floats(-3.1, 3.1), st.integers(0, 1000))
def test_lower_bound_never_exceeds_a_found_duration(corridor, boxes, goal_heading, seed):
    """Random rectangles between the corridor's start and goal: every plan found lasts at least
    its lower bound (origin path, heading, gates)."""
    spec = corridor.planning
    obstacles = tuple(np.array([[x, y], [x + w, y], [x + w, y + h], [x, y + h]])
                      for x, y, w, h in boxes)
    goal = np.array([227.0, 117.0, goal_heading])
    bodies = assembly_bodies(corridor.assembly)
    size = plan_mod._size(bodies)
    world = World(spec.workspace, obstacles, bodies, plan_mod.CLEARANCE_FRACTION * size)
    assume(world.pose_free(*spec.start) and world.pose_free(*goal))
    sc = dataclasses.replace(corridor, planning=dataclasses.replace(
        spec, obstacles=obstacles, goal=goal))
    try:
        res = plan_mod.plan(sc, time_limit=20, seed=seed, steps=6000)
    except PlanningFailed:
        return
    assert res.lower_bound.duration <= res.duration + 1e-9
    assert res.ratio >= 1.0 - 1e-12


def _every_pair_path(obstacles, start, goal) -> float:
    """The origin's shortest path on the full visibility graph: every pair of vertices whose
    segment misses the obstacles' interiors (the construction before the reduced graph, kept
    here as the reference)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    if np.all(np.asarray(start, float)[:2] == np.asarray(goal, float)[:2]):
        return 0.0
    polys = list(getattr(obstacles, "geoms", [obstacles]))
    nodes = [np.asarray(start, float)[:2], np.asarray(goal, float)[:2]]
    for p in polys:
        for ring in (p.exterior, *p.interiors):
            nodes.extend(np.asarray(ring.coords)[:-1])
    nodes = np.array(nodes)
    blocker = obstacles.buffer(-1e-9 * (float(np.max(np.abs(nodes))) + 1.0))
    shapely.prepare(blocker)
    i, j = np.triu_indices(len(nodes), 1)
    segs = shapely.linestrings(np.stack([nodes[i], nodes[j]], axis=1))
    free = ~shapely.intersects(blocker, segs)
    w = np.hypot(*(nodes[i] - nodes[j]).T)
    k = free & (w > 0)
    n = len(nodes)
    graph = csr_matrix((np.concatenate([w[k], w[k]]),
                        (np.concatenate([i[k], j[k]]), np.concatenate([j[k], i[k]]))),
                       shape=(n, n))
    return float(dijkstra(graph, indices=0)[1])


_PIECE = st.tuples(st.sampled_from(["box", "ell", "tri", "ring"]), st.floats(5, 85),
                   st.floats(5, 85), st.floats(2, 14), st.floats(2, 14), st.floats(0, 6.3))


def _piece(kind, x, y, w, h, turn):
    if kind == "box":
        g = shapely.box(x, y, x + w, y + h)
    elif kind == "ell":  # non-convex: concave corners no shortest path bends at
        g = shapely.Polygon([(x, y), (x + w, y), (x + w, y + 2), (x + 2, y + 2), (x + 2, y + h),
                             (x, y + h)])
    elif kind == "tri":
        g = shapely.Polygon([(x, y), (x + w, y + 0.3 * h), (x + 0.2 * w, y + h)])
    else:  # a ring round a pocket: a hole in the union
        g = shapely.box(x, y, x + w + 4, y + h + 4).difference(
            shapely.box(x + 1, y + 1, x + w + 3, y + h + 3))
    return shapely.affinity.rotate(g, turn, origin=(x, y), use_radians=True)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_PIECE, min_size=1, max_size=14), st.floats(0, 100), st.floats(0, 100),
       st.floats(0, 100), st.floats(0, 100), st.sampled_from([0.0, 2.5e6]),
       st.booleans())
def test_the_reduced_visibility_graph_finds_the_full_graphs_shortest_path(
        pieces, sx, sy, gx, gy, far, grown):
    """Convex corners and supporting lines only (``bounds.shortest_path``) against every pair
    of vertices (the reference above): the same length, on random fields of boxes, L-shapes,
    triangles and rings (holes, touching and overlapping pieces, merged by the union; grown as
    the bound grows them, or not), near the origin and 2.5e6 away; the path's own segments
    miss the obstacles and add up to the length."""
    import shapely.affinity  # noqa: F401

    union = shapely.union_all([_piece(*p) for p in pieces])
    if grown:
        union = union.buffer(1.0, quad_segs=bounds.PATH_QUAD_SEGS)
    union = shapely.affinity.translate(union, far, -far)
    s, g = np.array([sx + far, sy - far]), np.array([gx + far, gy - far])
    assume(not any(union.buffer(1e-6).covers(shapely.Point(p)) for p in (s, g)))
    length, pts = bounds.shortest_path(union, s, g, max_nodes=10_000)
    ref = _every_pair_path(union, s, g)
    if math.isinf(ref):
        assert math.isinf(length)
        return
    assert length == pytest.approx(ref, rel=1e-9, abs=1e-9 * (1 + far))
    assert np.allclose(pts[0], s) and np.allclose(pts[-1], g)
    assert float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) == pytest.approx(length, rel=1e-9)
    blocker = union.buffer(-1e-9 * (float(np.max(np.abs(pts))) + 1.0))
    assert not shapely.intersects(blocker, shapely.linestrings(
        np.stack([pts[:-1], pts[1:]], axis=1))).any()


@pytest.mark.parametrize("name", ["bugtrap", "maze", "passage", "random_polygons",
                                  "unique_maze", "warehouse_uturn", "parking"])
def test_the_reduced_graph_gives_each_maps_bound_path_of_the_full_graph(name):
    """On the public maps' own queries the reduced visibility graph's path is the full
    graph's (the maps as the bound grows them, walls included)."""
    sc = load_scenario(ROOT / "benchmarks" / "maps" / f"{name}.yaml")
    spec = sc.planning
    _, _, union = bounds.bound_geometry(assembly_bodies(sc.assembly), spec.obstacles,
                                        spec.workspace, spec.start, spec.goal)
    length, _ = bounds.shortest_path(union, spec.start, spec.goal, max_nodes=10_000)
    assert length == pytest.approx(_every_pair_path(union, spec.start, spec.goal), rel=1e-12)
