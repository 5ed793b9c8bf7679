"""The free-space proof of :mod:`stable_transport.planners.reachability` (issue 22, no plan):
every cell it blocks is wholly in collision (checked with shapely at random poses of the
cell), and the public no-plan query is proven unreachable."""

from __future__ import annotations

import math
import warnings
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


def _floor(boxes, size, h, headings):
    """Box obstacles ``(x, y, w, d)`` on the floor ``[0, size]``, the fixture's footprint, and
    the grid of :func:`rc._free` (heading bins and squares reaching the footprint's size past
    the floor's edges)."""
    obstacles = [np.array([[x, y], [x + w, y], [x + w, y + d], [x, y + d]])
                 for x, y, w, d in boxes]
    ws = np.array([[0.0, 0.0], size])
    fp, rmax = rc._grid(BODIES, ws, h, 8)[1:3]
    hw = math.pi / headings
    thetas = -math.pi + hw + 2 * hw * np.arange(headings)
    xs = np.arange(-rmax + h / 2, size[0] + rmax + h, h)
    ys = np.arange(-rmax + h / 2, size[1] + rmax + h, h)
    return obstacles, ws, fp, rmax, hw, thetas, xs, ys


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(0, 50), st.floats(0, 50), st.floats(0.5, 12),
                          st.floats(0.5, 12)), min_size=1, max_size=5),
       st.sampled_from([0.7, 1.3]), st.sampled_from([24, 72]), st.integers(0, 2**31 - 1))
def test_every_blocked_cell_is_wholly_in_collision(boxes, h, headings, seed):
    """Soundness of both blocking tests (slack in the body, slack in the obstacles): random
    poses of blocked cells (their corners and headings at the bins' ends among them) collide."""
    obstacles, ws, fp, rmax, hw, thetas, xs, ys = _floor(boxes, (60.0, 60.0), h, headings)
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


@pytest.mark.parametrize("path", [ROOT / "benchmarks" / "maps" / "bugtrap_no_plan.yaml",
                                  ROOT / "scenarios" / "corridor.yaml",
                                  ROOT / "benchmarks" / "maps" / "passage.yaml"])
def test_the_ladder_in_two_parts_answers_as_the_whole(path):
    """``plan`` runs the ladder's first rungs before its search and the rest after its
    preparation (``FIRST_RUNGS``, ``last``): without a clock the two parts give the answer,
    resolution and proof of the whole ladder."""
    sc = load_scenario(path)
    spec = sc.planning
    bodies = assembly_bodies(sc.assembly)
    world = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * plan_mod._size(bodies))
    args = (bodies, world.grown, world.inner, spec.start, spec.goal,
            spec.goal_tolerance_position, spec.goal_tolerance_angle)
    whole = rc.no_plan(*args)
    first = rc.no_plan(*args, ladder=rc.LADDER[:rc.FIRST_RUNGS], sampled=False)
    both = first if first.reachable is False else rc.no_plan(
        *args, ladder=rc.LADDER[rc.FIRST_RUNGS:], last=first)
    assert (both.reachable, both.proof, both.cell, both.headings) == \
        (whole.reachable, whole.proof, whole.cell, whole.headings)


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



def test_a_sliver_thin_enough_to_underflow_gives_the_exact_depth_and_no_warning():
    """Two unit squares 1.6e-292 apart (hypothesis's find): GEOS flags a division by zero on the
    sliver's edges but its distance is exact; the depth is that distance, with no warning."""
    e = 1.609104358596567e-292
    obstacles = [np.array([[0, y], [1, y], [1, 1 + y], [0, 1 + y]]) for y in (0.0, e)]
    xs = ys = np.arange(-9.55, 20, 0.9)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        depth = rc._depth(obstacles, np.zeros(2), np.array([10.0, 10.0]), xs, ys)
    i = int(np.argmin(np.abs(xs - 0.35)))
    assert xs[i] == pytest.approx(0.35)
    assert depth[i, i] == pytest.approx(0.35, abs=1e-12)
    assert np.isfinite(depth).all()

def _shifted_or(occ, offset_sets) -> np.ndarray:
    """``blocked[c] = any(occ_l[c + o])`` by shifting arrays: the definition, with no FFT."""
    nx, ny = occ.shape[1:]
    out = np.zeros((nx, ny), bool)
    for m, offsets in zip(occ, offset_sets, strict=True):
        for i, j in offsets:
            a0, a1, b0, b1 = max(0, -i), min(nx, nx - i), max(0, -j), min(ny, ny - j)
            if a0 < a1 and b0 < b1:
                out[a0:a1, b0:b1] |= m[a0 + i:a1 + i, b0 + j:b1 + j]
    return out


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(0, 70), st.floats(0, 40), st.floats(0.5, 12),
                          st.floats(0.5, 12)), min_size=1, max_size=5),
       st.sampled_from([0.9, 1.4]), st.sampled_from([8, 24, 36]), st.booleans())
def test_quarter_turned_bins_equal_the_definition(boxes, h, headings, proof):
    """``_free`` computes the offsets of a quarter of the bins and turns them (exact on the
    square lattice); on a floor that is not square (two transform sizes) every bin's free map
    equals the shift-and-or definition with that bin's own offsets (in proof mode, whose
    offsets keep a margin; the sampled mode's offsets on the body's boundary may differ by
    rounding, so there the turned offsets are the reference)."""
    obstacles, ws, fp, rmax, hw, thetas, xs, ys = _floor(boxes, (70.0, 40.0), h, headings)
    assert rc._quarter_bins(thetas)
    free = rc._free(fp, rmax, h, thetas, obstacles, ws, xs, ys, proof=proof)
    occ = rc._occupied(obstacles, ws[0], ws[1], xs, ys, h, inner=proof)[None]
    radii = rmax * np.arange(1, rc.DEPTH_LEVELS + 1) / rc.DEPTH_LEVELS
    if proof:
        depth = rc._depth(obstacles, ws[0], ws[1], xs, ys)
        occ = np.concatenate([occ] + [(depth > (h * math.sqrt(0.5) + r * hw) * (1 + 1e-9)
                                       + 1e-12)[None] for r in radii])
    quarter = headings // 4
    for k, th in enumerate(thetas):
        if proof:
            body = rc._offsets(fp, rmax, h, th, hw, True)
            o = rc._offsets(fp, rmax, h, th, 0.0, True)
            band = np.searchsorted(radii, np.hypot(*o.T) * h * (1 - 1e-12))
            sets = [body] + [o[band == j] for j in range(rc.DEPTH_LEVELS)]
        else:
            o = rc._offsets(fp, rmax, h, thetas[k % quarter], hw, False)
            for _ in range(k // quarter):
                o = np.column_stack([-o[:, 1], o[:, 0]])
            sets = [o]
        np.testing.assert_array_equal(free[k], ~_shifted_or(occ, sets), err_msg=f"bin {k}")


def test_uneven_bins_are_not_quarter_turned():
    """Bins that do not split the circle into a multiple of 4 are computed one by one."""
    assert not rc._quarter_bins(np.linspace(-math.pi, math.pi, 10, endpoint=False))
    assert not rc._quarter_bins(np.array([0.0, 1.0, 2.0, 3.0]))
    assert rc._quarter_bins(np.linspace(-math.pi, math.pi, 12, endpoint=False) + 0.1)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.sampled_from([0.08, 0.15, 0.3, 0.45, 0.6]),
       st.sampled_from([(4, 9, 7), (6, 12, 12), (1, 5, 8), (3, 20, 3)]), st.booleans(),
       st.sampled_from([5, 10**6]))
def test_the_windows_depth_first_search_agrees_with_the_labelling(seed, density, shape,
                                                                   with_start, cap):
    """Two independent connectivity tests of the proof: the compiled depth-first search from
    the goal's cells (``_joined``, a window's open border; past its cap, the labelling) and
    ``scipy.ndimage.label`` with the heading wrap (``_connected``), on random free grids."""
    rng = np.random.default_rng(seed)
    free = rng.random(shape) < density
    goal = np.zeros(shape, bool)
    goal[tuple(rng.integers(0, n) for n in shape)] = True
    goal[tuple(rng.integers(0, n) for n in shape)] = True
    start = tuple(int(rng.integers(0, n)) for n in shape) if with_start else None
    kept = rc.FLOOD_CAP
    try:
        rc.FLOOD_CAP = cap
        for border in (True, False):
            assert rc._joined(free, start, goal, border) == rc._connected(free, start, goal,
                                                                          border)
    finally:
        rc.FLOOD_CAP = kept


def test_the_windows_depth_first_search_wraps_the_heading():
    """Free only in the first and the last heading bin: joined through the wrap; with a cell
    between them blocked in a ring of the floor, a window's border is still reached only
    when it is free."""
    free = np.zeros((5, 5, 5), bool)
    free[0, 2, 2] = free[4, 2, 2] = True
    goal = np.zeros_like(free)
    goal[0, 2, 2] = True
    assert rc._joined(free, (4, 2, 2), goal, False)
    assert rc._connected(free, (4, 2, 2), goal, False)
    assert not rc._joined(free, None, goal, True)  # no free cell on the border
    free[4, 2, 3:] = True  # a corridor from the last bin to the border
    assert rc._joined(free, None, goal, True)
