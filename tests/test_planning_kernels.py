"""The compiled planning kernels (planners/fastgeom.py) against shapely and numpy references.

Zero disagreements are required: the kernels test the same predicate as the shapely reference
(``World.poses_free`` / ``World.motion_free_shapely``) on the same grown polygons, and the
compiled steering (``fastgeom.steer``) returns the same word as the numpy version of
``stable_transport.planners.steering.Steering``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stable_transport import control_set as csm
from stable_transport.planners import fastgeom
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.planners.steering import Steering
from stable_transport.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def corridor():
    return load_scenario(ROOT / "scenarios" / "corridor.yaml")


def _world(sc):
    bodies = assembly_bodies(sc.assembly)
    return World(sc.planning.workspace, tuple(sc.planning.obstacles), bodies,
                 plan_mod.CLEARANCE_FRACTION * plan_mod._size(bodies))


def _clutter_world():
    """Non-convex and overlapping obstacles, an L-shaped body outline and two loose bodies."""
    obstacles = (np.array([[10, 10], [30, 10], [30, 14], [14, 14], [14, 30], [10, 30]], float),
                 np.array([[25, 25], [40, 25], [32, 40]], float),
                 np.array([[28, 12], [34, 12], [34, 18], [28, 18]], float),
                 np.array([[-30, -5], [-25, -5], [-25, 45], [-30, 45]], float))
    bodies = (np.array([[-1, -1], [6, -1], [6, 0], [0, 0], [0, 5], [-1, 5]], float),
              np.array([[2, 2], [4, 2], [4, 4], [2, 4]], float))  # not touching: two outlines
    return World(np.array([[-40, -20], [60, 50]], float), obstacles, bodies, 0.3)


def _random_queries(world, rng, n, speed, omega, span):
    ws = world.workspace
    for _ in range(n):
        pose = np.array([*rng.uniform(ws[0], ws[1]), rng.uniform(-4, 4)])
        twist = np.array([*rng.normal(0, speed, 2), rng.normal(0, omega)])
        yield pose, twist, float(rng.uniform(0, span))


@pytest.mark.parametrize("which", ["corridor", "clutter"])
def test_swept_and_pose_checks_agree_with_shapely(which, corridor):
    world = _world(corridor) if which == "corridor" else _clutter_world()
    rng = np.random.default_rng(7)
    n, hits = 2500, 0
    for pose, twist, t in _random_queries(world, rng, n, 7.0, 0.4, 4.0):
        fast = world.motion_free(pose, twist, t)
        assert fast == world.motion_free_shapely(pose, twist, t), (pose, twist, t)
        assert world.pose_free(*pose) == bool(world.poses_free(pose)[0]), pose
        hits += not fast
    assert 0.2 * n < hits < 0.95 * n  # both outcomes are exercised


def test_segment_and_containment_cases():
    meet = fastgeom.segments_meet
    assert meet(0.0, 0.0, 2.0, 2.0, 0.0, 2.0, 2.0, 0.0)  # crossing
    assert meet(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 2.0, 1.0)  # touching at an end point
    assert meet(0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 3.0, 0.0)  # collinear overlap
    assert not meet(0.0, 0.0, 1.0, 0.0, 1.5, 0.0, 3.0, 0.0)  # collinear, apart
    assert not meet(0.0, 0.0, 1.0, 1.0, 0.0, 1.0, 0.4, 0.6)  # parallel-ish, apart
    # a small body inside a big obstacle (no edges meet) and a big body around a small one
    g = fastgeom.pack_world([np.array([[-1.0, -1], [1, -1], [1, 1], [-1, 1]])],
                            [np.array([[-10.0, -10], [10, -10], [10, 10], [-10, 10]])],
                            (-50.0, -50.0), (50.0, 50.0), 1.5)
    assert fastgeom.pose_hits(g, 0.0, 0.0, 0.3)
    g2 = fastgeom.pack_world([np.array([[-9.0, -9], [9, -9], [9, 9], [-9, 9]])],
                             [np.array([[-1.0, -1], [1, -1], [1, 1], [-1, 1]])],
                             (-50.0, -50.0), (50.0, 50.0), 13.0)
    assert fastgeom.pose_hits(g2, 0.0, 0.0, 0.3)
    assert not fastgeom.pose_hits(g2, 30.0, 0.0, 0.3)
    assert fastgeom.pose_hits(g2, 45.0, 0.0, 0.0)  # sticks out of the box


def test_compiled_steering_matches_numpy(corridor):
    spec = corridor.planning
    cs = plan_mod.cached_control_set(corridor.assembly, spec.speed_linear, spec.speed_angular,
                                     corridor.content_hash, min_margin=spec.min_margin)
    world = _world(corridor)
    turns, pushes = plan_mod._turns_and_pushes(cs)
    kw = dict(contains=cs.contains,
              scale=lambda t: csm.scale_to_speed(t, spec.speed_linear, spec.speed_angular))
    ref = Steering(turns, pushes, 0.05, world.motion_free, **kw)
    fast = Steering(turns, pushes, 0.05, world.motion_free, **kw, world=world, control_set=cs)
    rng = np.random.default_rng(3)
    ws, found = spec.workspace, 0
    for _ in range(150):
        p0 = np.array([*rng.uniform(ws[0], ws[1]), rng.uniform(-3, 3)])
        p1 = p0 + np.array([*rng.normal(0, 60, 2), rng.normal(0, 1)])
        if not (world.pose_free(*p0) and world.pose_free(*p1)):
            continue
        a, b = ref.steer(p0, p1), fast.steer(p0, p1)
        assert (a is None) == (b is None)
        if a is None:
            continue
        found += 1
        assert sum(t for _, t in a) == pytest.approx(sum(t for _, t in b), abs=1e-9)
        pose = p0
        for tw, t in b:  # certified twists, on the time grid, collision-free, exact end
            assert cs.contains(np.array([tw]), tol=1e-6)[0]
            assert abs(t / 0.05 - round(t / 0.05)) < 1e-6
            assert world.motion_free_shapely(pose, tw, t)
            pose = plan_mod.se2_exp(pose, tw, t)[0]
        assert np.hypot(*(pose[:2] - p1[:2])) < 1e-5
        assert abs(math.remainder(pose[2] - p1[2], 2 * math.pi)) < 1e-6
    assert found > 10


def test_a_finer_steering_grid_gives_words_no_slower_and_within_a_step_per_segment(corridor):
    """The planner's steering grid (the CSV step over ``plan.STEER_DIVISIONS``) against the
    CSV step itself: between the same poses the finer word is never slower, it is at most one
    fine step per segment slower than its own exact (unrounded) candidate, and it still ends
    exactly at the goal pose with certified twists."""
    spec = corridor.planning
    cs = plan_mod.cached_control_set(corridor.assembly, spec.speed_linear, spec.speed_angular,
                                     corridor.content_hash, min_margin=spec.min_margin)
    world = _world(corridor)
    turns, pushes = plan_mod._turns_and_pushes(cs)
    dt = plan_mod.MAX_DT
    fine_dt = dt / plan_mod.STEER_DIVISIONS
    kw = dict(world=world, control_set=cs)
    coarse = Steering(turns, pushes, dt, world.motion_free, **kw)
    fine = Steering(turns, pushes, fine_dt, world.motion_free, **kw)
    exact = Steering(turns, pushes, 1e-12, world.motion_free, **kw)
    rng = np.random.default_rng(5)
    ws, found, faster = spec.workspace, 0, 0
    for _ in range(150):
        p0 = np.array([*rng.uniform(ws[0], ws[1]), rng.uniform(-3, 3)])
        p1 = p0 + np.array([*rng.normal(0, 60, 2), rng.normal(0, 1)])
        if not (world.pose_free(*p0) and world.pose_free(*p1)):
            continue
        a, b, c = coarse.steer(p0, p1), fine.steer(p0, p1), exact.steer(p0, p1)
        if a is None:
            continue
        assert b is not None and c is not None
        found += 1
        ta, tb, tc = (sum(t for _, t in w) for w in (a, b, c))
        assert tb <= ta + 1e-9
        assert tc - 1e-9 <= tb <= tc + len(b) * fine_dt + 1e-9
        faster += tb < ta - 1e-6
        pose = p0
        for tw, t in b:
            assert cs.contains(np.array([tw]), tol=1e-6)[0]
            assert abs(t / fine_dt - round(t / fine_dt)) < 1e-6
            pose = plan_mod.se2_exp(pose, tw, t)[0]
        assert np.hypot(*(pose[:2] - p1[:2])) < 1e-5
        assert abs(math.remainder(pose[2] - p1[2], 2 * math.pi)) < 1e-6
    assert found > 10 and faster > found // 2


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), far=st.sampled_from([0.0, 1e5, -2.5e6]),
       n_obs=st.integers(1, 30), cell=st.sampled_from([0.3, 1.0, 3.0]))
def test_the_grid_gives_the_answers_of_the_scan_over_every_obstacle(seed, far, n_obs, cell):
    """:func:`fastgeom.pack_world`'s grid (each query tests the obstacles of the cells its
    bounding box meets, each once) against the scan over every obstacle (``grid=False``):
    pose checks, swept motions and the disk test agree on random clutter, obstacles partly
    outside the box among them, near the origin and far from it (CAD-like coordinates)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array([far, far]), np.array([far + 100.0, far + 60.0])
    obstacles = []
    for _ in range(n_obs):
        c = rng.uniform(lo - 10.0, hi + 10.0)
        k = int(rng.integers(3, 9))
        ang = np.sort(rng.uniform(0, 2 * math.pi, k))
        rad = rng.uniform(0.5, 12.0, k)
        obstacles.append(c + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))
    body = [np.array([[-2.0, -1.0], [3.0, -1.0], [3.0, 0.0], [0.0, 0.0], [0.0, 2.0],
                      [-2.0, 2.0]])]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(fastgeom, "GRID_CELL", cell)
        grid = fastgeom.pack_world(body, obstacles, lo, hi, 3.7)
    scan = fastgeom.pack_world(body, obstacles, lo, hi, 3.7, grid=False)
    assert grid[8] > 0 and scan[8] == 0
    hits = 0
    for _ in range(300):
        x, y = rng.uniform(lo, hi)
        th = rng.uniform(-math.pi, math.pi)
        a = fastgeom.pose_hits(grid, x, y, th)
        assert a == fastgeom.pose_hits(scan, x, y, th)
        hits += a
        vx, vy, w = rng.normal(0, 3.0), rng.normal(0, 3.0), rng.normal(0, 0.3)
        t = float(rng.uniform(0.0, 4.0))
        assert fastgeom.motion_free(grid, 0.2, x, y, th, vx, vy, w, t) == \
            fastgeom.motion_free(scan, 0.2, x, y, th, vx, vy, w, t)
        r = float(rng.uniform(0.0, 15.0))
        assert fastgeom._disk_clear(grid, x, y, r) == fastgeom._disk_clear(scan, x, y, r)
    assert 0 < hits < 300 or n_obs < 3  # both answers happen
