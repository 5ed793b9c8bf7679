"""The free-space proof of :mod:`stable_transport.planners.reachability` (issue 22, no plan):
every cell it blocks is wholly in collision (checked with shapely at random poses of the
cell), and the public no-plan query is proven unreachable."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely import affinity

from stable_transport.planners import plan as plan_mod
from stable_transport.planners import reachability as rc
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
OPEN_FLOOR = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
BODIES = assembly_bodies(OPEN_FLOOR.assembly)
"""The open-floor fixture (1 cm thin walls) and its two parts."""


def _hits(fp, obstacles, ws, x, y, th) -> bool:
    placed = affinity.translate(affinity.rotate(fp, th, origin=(0, 0), use_radians=True), x, y)
    inside = shapely.box(*ws[0], *ws[1])
    return bool(placed.intersects(obstacles) or not inside.contains(placed))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(0, 50), st.floats(0, 50), st.floats(0.5, 12),
                          st.floats(0.5, 12)), min_size=1, max_size=5),
       st.sampled_from([0.7, 1.3]), st.sampled_from([24, 72]), st.integers(0, 2**31 - 1))
def test_every_blocked_cell_is_wholly_in_collision(boxes, h, headings, seed):
    """Soundness of both blocking tests (slack in the body, slack in the obstacles): random
    poses of blocked cells (their corners and headings at the bins' ends among them) collide."""
    obstacles = [np.array([[x, y], [x + w, y], [x + w, y + d], [x, y + d]])
                 for x, y, w, d in boxes]
    ws = np.array([[0.0, 0.0], [60.0, 60.0]])
    fp, rmax = rc._grid(BODIES, ws, h, 8)[1:3]
    hw = math.pi / headings
    thetas = -math.pi + hw + 2 * hw * np.arange(headings)
    xs = np.arange(-rmax + h / 2, 60 + rmax + h, h)
    ys = xs.copy()
    free = rc._free(fp, rmax, h, thetas, obstacles, ws, xs, ys, proof=True)
    k, i, j = np.nonzero(~free)
    assert len(k)  # the walls alone block cells
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(k), size=min(60, len(k)), replace=False)
    union = shapely.union_all([shapely.Polygon(o) for o in obstacles])
    for n in pick:
        ex, ey, et = rng.uniform(-1, 1, 3)
        ex, ey, et = (np.sign(v) if abs(v) > 0.8 else v for v in (ex, ey, et))  # corners too
        x, y = xs[i[n]] + ex * h / 2, ys[j[n]] + ey * h / 2
        assert _hits(fp, union, ws, x, y, thetas[k[n]] + et * hw), (x, y, k[n])


def _no_plan(path) -> rc.Reach:
    """The free-space search's answer for a scenario's query, as ``plan`` asks it."""
    sc = load_scenario(path)
    spec = sc.planning
    bodies = assembly_bodies(sc.assembly)
    world = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * plan_mod._size(bodies))
    return rc.no_plan(bodies, world.grown, world.inner, spec.start, spec.goal,
                      spec.goal_tolerance_position, spec.goal_tolerance_angle)


def test_the_public_no_plan_query_is_proven_unreachable():
    """benchmarks/maps/bugtrap_no_plan.yaml: the trap's 13.2 cm channel, the fixture at least
    15.33 cm wide. Its walls are 1 cm thin, so only the obstacle-side test closes the proof."""
    got = _no_plan(ROOT / "benchmarks" / "maps" / "bugtrap_no_plan.yaml")
    assert got.reachable is False and got.proof


@pytest.mark.parametrize("name", ["corridor", "warehouse", "s_bend"])
def test_shipped_goals_are_reachable_in_free_space(name):
    """Soundness on maps where plans exist: neither search says no."""
    got = _no_plan(ROOT / "scenarios" / f"{name}.yaml")
    assert got.reachable is True

