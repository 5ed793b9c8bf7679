"""The public-map benchmark suite (benchmarks/maps, issue 22) and its independent checker.

No planning runs here (the benchmark does that): the scenarios load, their start and goal poses
are free by the checker's own shapely test, their headers cite a source file and commit, the
no-plan query is unreachable for a reason the test verifies, and the checker
(benchmarks/check_trajectory.py) passes a clean trajectory and catches colliding, escaping,
off-cone and inconsistent ones.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import example, given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon, box

from stable_transport import se2
from stable_transport.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
MAPS = ROOT / "benchmarks" / "maps"
sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(MAPS))

import check_trajectory as ct  # noqa: E402
import convert  # noqa: E402

SUITE = sorted(p.stem for p in MAPS.glob("*.yaml"))
HOLDOUT = sorted(p.stem for p in (MAPS / "holdout").glob("*.yaml"))
"""Held-out maps (``convert.HOLDOUT``): checked the same way, never tuned against."""
CFG = sorted(p.stem for p in (MAPS / "cfg").glob("*.yaml"))
"""The sources' other ``.cfg`` queries on the suite's maps (``convert.CFG_QUERIES``)."""
SOURCE = re.compile(r"^# Source: https://github\.com/(ompl/omplapp|robot-motion/bench-mr), "
                    r"file (\S+), commit ([0-9a-f]{40})$", re.M)


def _file(name) -> Path:
    if name in SUITE:
        return MAPS / f"{name}.yaml"
    return MAPS / ("cfg" if name in CFG else "holdout") / f"{name}.yaml"


def _load(name):
    return load_scenario(_file(name))


def _footprint(sc) -> shapely.Geometry:
    return shapely.union_all([Polygon(sc.assembly.pusher.polygon)]
                             + [Polygon(p.polygon) for p in sc.assembly.parts])


def _placed(sc, pose) -> shapely.Geometry:
    from shapely import affinity

    g = affinity.rotate(_footprint(sc), pose[2], origin=(0, 0), use_radians=True)
    return affinity.translate(g, pose[0], pose[1])


def _min_width(geom) -> float:
    """Smallest width of ``geom`` over all directions (its convex hull's; an edge direction
    attains it, so the hull's edge normals suffice)."""
    h = np.asarray(geom.convex_hull.exterior.coords)
    e = np.diff(h, axis=0)
    n = np.column_stack([-e[:, 1], e[:, 0]]) / np.linalg.norm(e, axis=1)[:, None]
    proj = h @ n.T
    return float(np.min(proj.max(axis=0) - proj.min(axis=0)))


def test_the_suite_has_every_kind_of_query():
    assert len(SUITE) >= 10
    kinds = " ".join((MAPS / f"{n}.yaml").read_text().split("# Tests:")[1].splitlines()[0]
                     for n in SUITE)
    for word in ("maze", "bug trap", "U-turn", "narrow passage", "clutter", "street map",
                 "no plan"):
        assert word in kinds, word


def test_the_holdout_uses_no_source_file_of_the_suite():
    assert len(HOLDOUT) == len(convert.HOLDOUT) >= 6
    assert not {s.path for s in convert.SPECS} & {s.path for s in convert.HOLDOUT}
    assert not set(SUITE) & set(HOLDOUT)


def test_the_cfg_queries_are_the_sources_own_on_the_suites_maps():
    """Each ``cfg`` scenario is a query of a source ``.cfg`` file on a map the suite converts
    the same way (same file, crop and scale: the obstacles are the suite's), with poses of its
    own."""
    assert len(CFG) == len(convert.CFG_QUERIES) >= 2
    assert not set(CFG) & set(SUITE + HOLDOUT)
    for q in convert.CFG_QUERIES:
        twin = next(s for s in convert.SPECS if s.path == q.path and s.crop == q.crop)
        assert (twin.scale, twin.simplify) == (q.scale, q.simplify)
        mine, theirs = _load(q.name).planning, _load(twin.name).planning
        assert [np.asarray(o).tolist() for o in mine.obstacles] == \
            [np.asarray(o).tolist() for o in theirs.obstacles]
        assert np.asarray(mine.workspace).tolist() == np.asarray(theirs.workspace).tolist()
        assert (q.start_centre, q.goal_centre) != (twin.start_centre, twin.goal_centre)


@pytest.mark.parametrize("name", SUITE + HOLDOUT + CFG)
def test_map_loads_cites_its_source_and_its_poses_are_free(name):
    text = _file(name).read_text()
    m = SOURCE.search(text)
    assert m, "the header must cite the source repository, file and commit"
    assert re.search(r"^# Licence of the source: .+", text, re.M)
    assert re.search(r"^# Expect: (plan|no plan)\.$", text, re.M)
    # the cited file is one the converter knows for this scenario
    spec = next(s for s in convert.SPECS + convert.HOLDOUT + convert.CFG_QUERIES if s.name == name)
    assert m.group(2) == spec.path
    sc = _load(name)
    spec = sc.planning
    assert sc.assembly.pusher.polygon.tolist() == \
        [[-1, -1], [16, -1], [16, 0], [0, 0], [0, 15], [-1, 15]]  # the open-floor fixture
    poses = np.array([spec.start, spec.goal], dtype=float)
    assert not ct.colliding(sc, poses).any()


NARROWER_THAN_THE_DISC = {
    "h_slot": "the slot is 21.9 cm wide, the enclosing disc 23.3 cm",
    "freiburg": "the door into the room is narrower than the enclosing disc",
}
"""Held-out queries through a gap the footprint passes only heading along it (the disc test
below cannot apply there)."""


@pytest.mark.parametrize("name", [n for n in SUITE + HOLDOUT + CFG if n != "bugtrap_no_plan"])
def test_solvable_maps_connect_start_and_goal_for_a_disc_that_holds_the_footprint(name):
    """A sanity check of each query (not a proof of a pushing plan): the free space eroded by
    the radius of the footprint's enclosing disc about its box centre connects the start's and
    the goal's centres, so a robot that could turn in place would get through. Through a gap
    narrower than that disc (``NARROWER_THAN_THE_DISC``) a weaker check: eroded by half the
    footprint's smallest width, the free space still connects them (the gap is at least that
    wide; the plan that passes it is the benchmark's to find)."""
    sc = _load(name)
    spec = sc.planning
    fp = _footprint(sc)
    centre = np.array(convert.FOOTPRINT_CENTRE)
    r = float(np.max(np.linalg.norm(np.asarray(fp.exterior.coords) - centre, axis=1)))
    if name in NARROWER_THAN_THE_DISC:
        r = _min_width(fp) / 2 - 1e-6
    free = box(*spec.workspace[0], *spec.workspace[1]).difference(
        shapely.union_all([Polygon(o) for o in spec.obstacles])).buffer(-r)

    def at(pose):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return Point(pose[0] + c * centre[0] - s * centre[1],
                     pose[1] + s * centre[0] + c * centre[1])

    a, b = at(spec.start), at(spec.goal)
    piece = [p for p in getattr(free, "geoms", [free]) if p.distance(a) < 1e-9]
    assert piece and piece[0].distance(b) < 1e-9


def test_no_plan_goal_is_in_a_pocket_the_footprint_cannot_enter():
    """The goal of bugtrap_no_plan lies in the trap, whose only opening is a channel
    (source y -3..3 between the arms x 3..20, y +-3..6) of width w = 6 * 2.2 = 13.2 cm.
    Proof that no motion gets in: a body point p whose disc of radius R (the footprint's
    enclosing radius about p) holds the footprint must cross the channel; at the channel's
    middle the disc lies between the channel's ends (length L > 2 R), where the arms split
    the free space, so the connected footprint lies in the channel strip, of width w less
    than the footprint's smallest width. The test checks each premise."""
    sc = _load("bugtrap_no_plan")
    spec = sc.planning
    s = 2.2

    def at(x, y):  # source units -> scenario cm (crop from -50, scale 2.2)
        return ((x + 50) * s, (y + 50) * s)

    obstacles = shapely.union_all([Polygon(o) for o in spec.obstacles])
    fp = _footprint(sc)
    width = _min_width(fp)
    radius = shapely.minimum_bounding_radius(fp)
    channel = box(*at(3, -3), *at(20, 3))
    w = channel.bounds[3] - channel.bounds[1]
    length = channel.bounds[2] - channel.bounds[0]
    assert w < width - 1.0  # 13.2 < 15.33: with a margin
    assert length > 2 * radius + 1.0  # 37.4 > 23.3
    # the arms cover the whole length of the channel on both sides
    assert obstacles.buffer(1e-6).covers(box(*at(3, 3), *at(20, 6)))
    assert obstacles.buffer(1e-6).covers(box(*at(3, -6), *at(20, -3)))
    # without the channel, the goal's free region is closed: the start is not in it
    free = box(*spec.workspace[0], *spec.workspace[1]).difference(obstacles).difference(
        channel)
    goal_piece = next(p for p in getattr(free, "geoms", [free])
                      if p.covers(_placed(sc, spec.goal)))
    assert not goal_piece.intersects(_placed(sc, spec.start))
    assert goal_piece.area < 0.2 * free.area
    # and the goal pose itself is free, so only the way in is missing
    assert not ct.colliding(sc, np.array([spec.goal], float)).any()
    assert "no plan" in (MAPS / "bugtrap_no_plan.yaml").read_text().split("# Expect:")[1]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-5, 5), min_size=3, max_size=3), st.floats(0, 3),
       st.lists(st.floats(-100, 100), min_size=2, max_size=2), st.floats(-4, 4))
def test_checker_integration_matches_the_library_exponential(tw, t, xy, th):
    """Two methods: the checker's closed form and stable_transport.se2.exp/compose."""
    pose = np.array([[xy[0], xy[1], th]])
    ours = ct.se2_step(pose, np.array([tw]), np.array([t]))[0]
    ref = se2.compose(pose[0], se2.exp(np.array(tw), t))
    assert np.allclose(ours, ref, atol=1e-9 * (1 + np.abs(ref).max()))


def _rows(sc, twist, duration, start=None, dt=0.1):
    """CSV-like rows of one twist held from ``start`` (default: the scenario's)."""
    start = np.asarray(sc.planning.start if start is None else start, float)
    t = np.append(np.arange(0.0, duration, dt), duration)
    poses = ct.se2_step(np.repeat(start[None], len(t), 0), np.repeat(np.asarray(twist,
                        float)[None], len(t), 0), t)
    tw = np.repeat(np.asarray(twist, float)[None], len(t), 0)
    return {"t": t, "x": poses[:, 0], "y": poses[:, 1], "theta": poses[:, 2],
            "vx": tw[:, 0], "vy": tw[:, 1], "w": tw[:, 2],
            "label": np.array(["P"] * len(t)), "margin": np.ones(len(t))}


@pytest.fixture(scope="module")
def open_floor_push():
    """The open-floor scenario and a certified translation of its control set at full
    speed (direction in the world at the start heading)."""
    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    cs = ct.control_set_of(sc)
    tw = cs.translations(1)[0]
    tw = tw * (sc.planning.speed_linear / np.linalg.norm(tw[:2]))
    return sc, cs, tw


def test_checker_passes_a_free_certified_push(open_floor_push):
    sc, _, tw = open_floor_push
    import dataclasses

    # a short straight push from the start, the goal moved to where it ends
    rows = _rows(sc, tw, 3.0)
    end = (rows["x"][-1], rows["y"][-1], rows["theta"][-1])
    sc = dataclasses.replace(sc, planning=dataclasses.replace(sc.planning, goal=np.array(end)))
    res = ct.check(sc, rows)
    assert res.ok, res.summary()
    assert res.collisions == 0 and res.loops == 0
    assert res.poses_checked >= math.ceil(3.0 * 7 / ct.STEP)  # at 7 cm/s, <= 0.25 cm steps


def test_checker_catches_a_collision_with_an_obstacle(open_floor_push):
    """A certified push through a thin wall (0.3 cm) added to the bug-trap map, written as
    two rows (start and end, both free, one on each side): the sweep's sub-steps find it."""
    sc0, _, tw = open_floor_push
    import dataclasses

    sc = _load("bugtrap")
    start = np.array([40.0, 380.0, 0.0])
    d = se2.exp(tw, 1.0)[:2]  # world direction of the push at heading 0
    # a thin wall across the path, 0.3 cm thick, between two rows (rows 0.7 cm apart)
    mid = start[:2] + d / np.linalg.norm(d) * 40.0 + np.array([7.5, 7.0])
    n = d / np.linalg.norm(d)
    perp = np.array([-n[1], n[0]])
    wall = np.array([mid - 30 * perp, mid - 30 * perp + 0.3 * n, mid + 30 * perp + 0.3 * n,
                     mid + 30 * perp])
    planning = dataclasses.replace(sc.planning, obstacles=tuple(sc.planning.obstacles)
                                   + (wall,), start=start)
    sc = dataclasses.replace(sc, planning=planning)
    rows = _rows(sc, tw, 12.0, start=start, dt=12.0)
    assert len(rows["t"]) == 2
    assert not ct.colliding(sc, np.column_stack([rows["x"], rows["y"], rows["theta"]])).any()
    planning = dataclasses.replace(planning, goal=np.array([rows["x"][-1], rows["y"][-1],
                                                            rows["theta"][-1]]))
    sc = dataclasses.replace(sc, planning=planning)
    res = ct.check(sc, rows)
    assert not res.ok
    assert res.collisions > 0
    assert any("collide" in p for p in res.problems)
    assert res.poses_checked >= 84 / ct.STEP  # 84 cm at <= 0.25 cm steps
    # the same rows without the wall pass
    sc_free = dataclasses.replace(sc, planning=dataclasses.replace(
        planning, obstacles=planning.obstacles[:-1]))
    assert ct.check(sc_free, rows).ok


def test_checker_catches_leaving_the_workspace_and_a_twist_off_the_cone(open_floor_push):
    sc, cs, tw = open_floor_push
    import dataclasses

    rows = _rows(sc, tw, 40.0)  # 280 cm: out of the 200 x 133 floor
    sc_end = dataclasses.replace(sc, planning=dataclasses.replace(
        sc.planning, goal=np.array([rows["x"][-1], rows["y"][-1], rows["theta"][-1]])))
    res = ct.check(sc_end, rows, relabel=False)
    assert res.collisions > 0
    # backwards: the negative of a certified push, off the cone (no reverse pushes here)
    assert not cs.reverse
    back = _rows(sc, -tw, 1.0)
    sc_back = dataclasses.replace(sc, planning=dataclasses.replace(
        sc.planning, goal=np.array([back["x"][-1], back["y"][-1], back["theta"][-1]])))
    res = ct.check(sc_back, back, relabel=False)
    assert res.outside_cone == len(back["t"]) - 1
    assert not res.ok


def test_checker_catches_rows_that_do_not_follow_and_a_missed_goal(open_floor_push):
    sc, _, tw = open_floor_push
    rows = _rows(sc, tw, 3.0)
    rows["x"] = rows["x"].copy()
    rows["x"][5] += 0.5  # a jump the twists do not make
    res = ct.check(sc, rows, relabel=False)
    assert any("do not follow" in p for p in res.problems)
    assert any("from the goal" in p for p in res.problems)  # the push stops far from it


def test_checker_counts_a_full_turn_as_a_loop():
    """Heading range: a twist turning 400 degrees in all spans more than a full turn."""
    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    rows = _rows(sc, [1.0, 0.0, math.radians(20)], 20.0)
    res = ct.check(sc, rows, relabel=False)
    assert math.isclose(math.degrees(res.heading_range), 400.0, rel_tol=1e-9)
    assert res.loops == 1


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 50), st.floats(0, 50)), min_size=3, max_size=12),
       st.floats(0.05, 2.0))
@example(points=[(0.0, 47.0)] * 3, tol=0.05)  # wholly outside the workspace: nothing to cover
def test_converter_obstacles_never_shrink(points, tol):
    """``obstacles_for``: the scenario's obstacles cover the source region (inside the
    workspace), whatever the simplification tolerance."""
    g = shapely.MultiPoint(points).convex_hull.buffer(1.0)
    ws = ((0.0, 0.0), (45.0, 45.0))
    rings = convert.obstacles_for(g, ws, tol=tol)
    union = shapely.union_all([Polygon(r) for r in rings])
    inside = shapely.intersection(g, box(0, 0, 45, 45))
    # (shapely: no geometry "covers" an empty one: nothing to cover is checked apart)
    assert inside.is_empty or union.buffer(1e-7).covers(inside)
    for r in rings:
        assert Polygon(r).is_valid and len(r) >= 3
        assert np.all(np.round(r, 2) == r)


def test_converter_grid_cells_are_where_the_rows_say():
    grid = np.array([[1, 0, 0],
                     [0, 0, 1]], bool)  # row 0 at the top
    g = convert.grid_geometry(grid, 1.0)
    assert g.covers(Point(0.5, 1.5)) and g.covers(Point(2.5, 0.5))
    assert not g.covers(Point(0.5, 0.5)) and math.isclose(g.area, 2.0)


def test_converter_cuts_holes_a_vertical_line_cannot_and_fills_only_slivers():
    """A frame whose hole only touches the vertical cut through its representative point, and
    a sliver hole (H_planar's mesh gaps, narrower than the 0.01 rounding): the pieces have no
    holes, cover the frame, and a real hole (1 x 1) stays free."""
    frame = box(0, 0, 10, 10).difference(box(2, 2, 3, 3))  # a real hole
    sliver = Polygon([(5, 5), (8, 5.004), (8, 5.006), (5, 5.002)])
    g = frame.difference(sliver)
    assert len(g.interiors) == 2
    rings = convert.obstacles_for(g, ((0.0, 0.0), (10.0, 10.0)), tol=0.0)
    union = shapely.union_all([Polygon(r) for r in rings])
    assert union.buffer(1e-7).covers(frame.difference(sliver))
    assert not union.buffer(-1e-3).intersects(Point(2.5, 2.5))  # the real hole is kept
    assert union.buffer(1e-7).covers(Point(6.5, 5.003))  # the sliver is filled


def test_random_queries_writes_each_draw_as_a_scenario_that_replays_it(tmp_path):
    """``random_queries.py --write DIR --draw-only``: one scenario per query, the map's own
    header under a line naming the draw, the drawn poses free for the checker; a second draw
    of the same seed writes the same bytes."""
    import random_queries as rq

    for out in (tmp_path / "a", tmp_path / "b"):
        assert rq.main(["--maps", "parking,passage", "--queries", "2", "--seed", "7",
                        "--write", str(out), "--draw-only"]) == 0
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == ["parking_q0.yaml", "parking_q1.yaml", "passage_q0.yaml",
                     "passage_q1.yaml"]
    for name in names:
        text = (tmp_path / "a" / name).read_text()
        assert text == (tmp_path / "b" / name).read_text()
        lines = text.splitlines()
        assert lines[0].startswith("# random_queries.py --seed 7: query ")
        source = (MAPS / f"{name.split('_q')[0]}.yaml").read_text().splitlines()
        assert lines[1] == source[0]  # the map's header (its source and commit) follows
        sc = load_scenario(tmp_path / "a" / name)
        poses = np.array([sc.planning.start, sc.planning.goal], float)
        assert not ct.colliding(sc, poses).any()
        assert not np.allclose(poses[:, :2], load_scenario(MAPS / name.replace(
            name[name.index("_q"):], ".yaml")).planning.start[:2])
