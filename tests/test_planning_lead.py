"""Search strategy ``lead`` (issue 22, item 4): SST whose samples follow a lead through the free
configuration space (and ``legs``: SST leg by leg along it). A small bug trap (start deep in a
cup whose mouth points away from the goal) that plain SST does not solve within a small step
budget; the lead does, deterministically, and its path passes the certificate and the
independent checker (benchmarks/check_trajectory.py)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely

from stable_transport.errors import PlanningFailed
from stable_transport.planners import lead as lead_mod
from stable_transport.planners import plan as plan_mod
from stable_transport.planners import reachability
from stable_transport.planners.collision import World, assembly_bodies
from stable_transport.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import check_trajectory as ct  # noqa: E402

TRAP = """
name: small bug trap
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
  workspace: [[0, 0], [240, 150]]
  obstacles:
    - [[60, 100], [185, 100], [185, 105], [60, 105]]
    - [[60, 40], [185, 40], [185, 45], [60, 45]]
    - [[60, 45], [65, 45], [65, 100], [60, 100]]
  start: [80, 55, 0]
  goal: [25, 60, 90]
  goal_tolerance: {position: 3, angle: 10}
  speed: {linear: 7, angular: 20}
  time_limit: 600
  seed: 1
"""
STEPS, SEED = 3000, 1
"""The step budget and seed of both runs (the steps decide, not the clock: a 600 s limit)."""


@pytest.fixture(scope="module")
def trap(tmp_path_factory):
    p = tmp_path_factory.mktemp("trap") / "trap.yaml"
    p.write_text(TRAP)
    return load_scenario(p)


def _lead(sc, directions=None, margin=0.0):
    spec = sc.planning
    bodies = assembly_bodies(sc.assembly)
    size = plan_mod._size(bodies)
    world = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * size)
    chain = reachability.lead(bodies, world.grown, world.inner, spec.start, spec.goal,
                              spec.goal_tolerance_position, spec.goal_tolerance_angle,
                              speed_linear=spec.speed_linear,
                              speed_angular=spec.speed_angular, directions=directions,
                              margin=margin)
    return chain, world, size


def test_the_lead_leaves_the_trap_by_its_mouth(trap):
    """The lead starts at the start's cell, ends in the goal region, steps between touching
    cells, and leaves the cup by its mouth (past x = 185, the cup's open end). With obstacles
    grown by 1.5 cells (more than a footprint point's distance to its lattice point plus a floor
    square's half diagonal) its cell-centre poses are free."""
    size = plan_mod._size(assembly_bodies(trap.assembly))
    chain, world, size = _lead(trap, margin=1.5 * size / reachability.LEAD_CELLS_PER_SIZE)
    assert chain is not None
    spec = trap.planning
    h = size / reachability.LEAD_CELLS_PER_SIZE
    assert np.hypot(*(chain[0, :2] - np.asarray(spec.start[:2]))) <= h
    assert np.hypot(*(chain[-1, :2] - np.asarray(spec.goal[:2]))) <= max(
        spec.goal_tolerance_position, h) + 1e-9
    assert np.all(np.abs(np.diff(chain[:, :2], axis=0)) <= h + 1e-9)
    assert chain[:, 0].max() > 185
    assert all(world.pose_free(*p) for p in chain[1:-1])


def test_a_car_like_lead_moves_only_in_pushable_directions(trap):
    """With the pushable directions given (body frame, here 15..75 degrees) every move of the
    lead, seen from the body at its heading, lies within the grid's resolution of them."""
    dirs = np.radians(np.linspace(15, 75, 7))
    chain, _, _ = _lead(trap, directions=dirs)
    assert chain is not None
    d = np.diff(chain[:, :2], axis=0)
    body = np.arctan2(d[:, 1], d[:, 0]) - chain[:-1, 2]
    err = np.abs((body[:, None] - dirs[None, :] + math.pi) % (2 * math.pi) - math.pi).min(1)
    hw = math.pi / reachability.LEAD_HEADINGS
    assert np.all(err <= math.pi / 8 + 2 * hw + math.radians(2) + 1e-9)


def test_waypoints_are_spaced_along_the_lead():
    """Waypoints every SPACING sizes of lead length, none within one size of the goal."""
    xs = np.linspace(0, 100, 101)
    chain = np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)])
    wps = lead_mod.waypoints(chain, 4.0)
    gaps = np.diff([0.0] + [w[0] for w in wps])
    assert np.allclose(gaps, lead_mod.SPACING * 4.0)
    assert 100 - wps[-1][0] >= 4.0


def test_sst_does_not_solve_the_trap_in_the_budget(trap):
    """The baseline: plain SST with the same step budget and seed finds no path."""
    with pytest.raises(PlanningFailed):
        plan_mod.plan(trap, planner="sst", steps=STEPS, seed=SEED)


def test_lead_solves_the_trap_certified_and_checked(trap, tmp_path):
    """The lead strategy finds a path within the budget; every twist is certified P, the
    independent checker passes its CSV, and the same seed and steps give the same bytes."""
    a = plan_mod.plan(trap, planner="lead", steps=STEPS, seed=SEED, out_dir=tmp_path / "a")
    assert a.planner == "lead"
    assert np.all(a.trajectory.labels == "P")
    chk = ct.check_file(trap.path, tmp_path / "a" / "trajectory.csv")
    assert chk.ok, chk.summary()
    assert a.loops == 0
    plan_mod.plan(trap, planner="lead", steps=STEPS, seed=SEED, out_dir=tmp_path / "b")
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == \
        (tmp_path / "b" / "trajectory.csv").read_bytes()



def test_tiled_obstacles_give_the_same_answers():
    """The kernels' copy of the unique maze (two polygons of 48 and 102 vertices) is cut into
    tiles; poses and motions get the same answers as with the whole polygons."""
    from stable_transport.planners import fastgeom  # noqa: PLC0415
    from stable_transport.planners.collision import _pieces  # noqa: PLC0415

    sc = load_scenario(ROOT / "benchmarks" / "maps" / "unique_maze.yaml")
    spec = sc.planning
    bodies = assembly_bodies(sc.assembly)
    world = World(spec.workspace, tuple(spec.obstacles), bodies,
                  plan_mod.CLEARANCE_FRACTION * plan_mod._size(bodies))
    tiled = world.packed
    grown = [shapely.Polygon(o).buffer(world.buffer / math.cos(math.pi / 16), quad_segs=4)
             for o in spec.obstacles]
    assert sum(len(_pieces(g, 4.0 * world.radius)) for g in grown) > 2 * len(grown)
    outline = world._outline
    whole = fastgeom.pack_world(outline, [np.asarray(g.exterior.coords)[:-1] for g in grown],
                                world.inner[0], world.inner[1], world.radius)
    rng = np.random.default_rng(5)
    ws = np.asarray(spec.workspace, float)
    poses = np.column_stack([rng.uniform(ws[0, 0], ws[1, 0], 3000),
                             rng.uniform(ws[0, 1], ws[1, 1], 3000),
                             rng.uniform(-math.pi, math.pi, 3000)])
    a = [fastgeom.pose_hits(tiled, *p) for p in poses]
    b = [fastgeom.pose_hits(whole, *p) for p in poses]
    assert a == b and 0 < sum(a) < len(a)
    tw = rng.uniform(-1, 1, (3000, 3)) * [7, 7, 0.35]
    pairs = list(zip(poses, tw, strict=True))
    m_a = [fastgeom.motion_free(tiled, 2 * world.buffer, *p, *t, 3.0) for p, t in pairs]
    m_b = [fastgeom.motion_free(whole, 2 * world.buffer, *p, *t, 3.0) for p, t in pairs]
    assert m_a == m_b and 0 < sum(m_a) < len(m_a)
