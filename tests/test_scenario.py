"""Scenario loading, contact detection (Section III) and validation messages."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from stable_transport.errors import ScenarioError
from stable_transport.model import PUSHER
from stable_transport.scenario import (
    MapSpec,
    PlanningSpec,
    Scenario,
    load_scenario,
    scenario_from_dict,
)

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SHIPPED = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))


def shipped_path(name: str) -> Path:
    return SCENARIOS / f"{name}.yaml"


FENCE = [[-50, -20], [450, -20], [450, 0], [-50, 0]]
BLOCK = [[0, 0], [400, 0], [400, 100], [0, 100]]
L_PUSHER = [[-20, -20], [450, -20], [450, 0], [0, 0], [0, 550], [-20, 550]]


def block_dict(**top) -> dict:
    d = {
        "name": "block",
        "units": {"length": "mm", "mass": "kg"},
        "pusher": {"polygon": copy.deepcopy(FENCE)},
        "parts": [{"name": "block", "polygon": copy.deepcopy(BLOCK), "mass": 1.0,
                   "mu_support": 0.3}],
    }
    d.update(top)
    return d


def planning_dict(**over) -> dict:
    p = {"workspace": [[0, 0], [6000, 4000]], "obstacles": [], "start": [500, 500, 0],
         "goal": [4500, 3000, 90], "goal_tolerance": {"position": 50, "angle": 5},
         "speed": {"linear": 200, "angular": 20}, "planner": "SST", "time_limit": 10,
         "seed": 1}
    p.update(over)
    return p


def contact_set(s: Scenario):
    return sorted((c.part, c.other, *np.round(c.point, 9), *np.round(c.normal, 9), c.mu)
                  for c in s.assembly.contacts)


# --------------------------------------------------------------------------- shipped scenarios


def test_every_shipped_scenario_loads(shipped_scenario_path):
    s = load_scenario(shipped_scenario_path)
    assert isinstance(s, Scenario)
    assert s.path == shipped_scenario_path and s.name
    assert s.assembly.contacts and len(s.content_hash) == 64
    text = shipped_scenario_path.read_text()
    assert text.startswith("#"), "each shipped scenario starts with a comment explaining it"


def test_the_brief_scenarios_are_shipped():
    for name in ("block_frictionless", "block_friction", "paper_fig9", "paper_fig11",
                 "experiment", "open_floor", "corridor", "warehouse", "blocked_goal"):
        assert name in SHIPPED


def test_paper_assemblies_follow_the_text():
    fig9 = load_scenario(shipped_path("paper_fig9")).assembly
    masses = {p.name: p.mass for p in fig9.parts}
    assert masses["long"] / masses["horizontal"] == pytest.approx(10 / 7)
    assert masses["long"] / masses["vertical"] == pytest.approx(10 / 7)
    assert len({p.mu_support for p in fig9.parts}) == 1
    assert all(c.mu == 0.5 for c in fig9.contacts) and len(fig9.contacts) == 12
    h = fig9.parts[fig9.part_index("horizontal")].polygon
    assert np.allclose(h.min(axis=0), [0, 0]) and np.ptp(h[:, 0]) == 400  # origin, 400 long

    fig11 = load_scenario(shipped_path("paper_fig11")).assembly
    tri = fig11.parts[fig11.part_index("triangle")]
    other = fig11.parts[fig11.part_index("holder")]
    assert tri.mass / other.mass == pytest.approx(5 / 9)
    assert sorted(np.ptp(tri.polygon, axis=0)) == [200, 200] and len(tri.polygon) == 3
    assert all(c.mu == 0 for c in fig11.contacts) and len(fig11.contacts) == 8

    exp = load_scenario(shipped_path("experiment"))
    assert exp.units["length"] == "cm" and all(c.mu == 0 for c in exp.assembly.contacts)
    dims = sorted(tuple(sorted(np.ptp(p.polygon, axis=0))) for p in exp.assembly.parts)
    assert dims == [(4, 8), (8, 12)]
    small, large = sorted(exp.assembly.parts, key=lambda p: p.mass)
    assert large.mass / small.mass == pytest.approx(3.0)  # same density and thickness


@pytest.mark.parametrize("name", ["paper_fig9", "paper_fig11", "experiment", "block_friction"])
def test_shipped_assemblies_have_p_regions(name):
    from stable_transport.labels import classify
    from stable_transport.twist import cor_twist

    a = load_scenario(shipped_path(name)).assembly
    size = float(np.ptp(np.concatenate([p.polygon for p in a.parts]), axis=0).max())
    ang = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    cors = a.cms.mean(axis=0) + 5 * size * np.column_stack([np.cos(ang), np.sin(ang)])
    labels = np.concatenate([classify(a, cor_twist(cors, s)) for s in (1, -1)])
    assert (labels == "P").any()


def test_same_assembly_same_hash_and_planning_does_not_count():
    hashes = {n: load_scenario(shipped_path(n)).content_hash
              for n in ("block_friction", "corridor", "warehouse", "blocked_goal",
                        "block_frictionless", "open_floor", "experiment")}
    assert len({hashes[n] for n in ("open_floor", "corridor", "warehouse", "blocked_goal",
                                    "experiment")}) == 1
    assert hashes["block_frictionless"] != hashes["block_friction"]
    base = scenario_from_dict(block_dict()).content_hash
    assert scenario_from_dict(block_dict(name="other name")).content_hash == base
    heavier = block_dict()
    heavier["parts"][0]["mass"] = 2.0
    assert scenario_from_dict(heavier).content_hash != base


# --------------------------------------------------------------------------- auto contacts


def test_block_on_flat_fence_two_contacts_at_edge_ends():
    s = scenario_from_dict(block_dict(contact_mu=0.25))
    cs = s.assembly.contacts
    assert len(cs) == 2
    assert {tuple(c.point) for c in cs} == {(0.0, 0.0), (400.0, 0.0)}
    for c in cs:
        assert c.part == 0 and c.other == PUSHER and c.mu == 0.25
        assert np.allclose(c.normal, [0, 1])


def test_defaults():
    s = scenario_from_dict(block_dict())
    assert s.assembly.gravity == 9810 and s.planning is None and s.map is None
    assert all(c.mu == 0 for c in s.assembly.contacts)
    assert s.contact_tolerance == pytest.approx(1e-6 * np.hypot(500, 120))
    p = s.assembly.parts[0]
    assert np.allclose(p.cm, [200, 50]) and p.support_radius == pytest.approx(np.hypot(200, 50))
    cm = block_dict(units={"length": "cm"})
    assert scenario_from_dict(cm).assembly.gravity == 981


def test_planning_loops_default_to_allow_and_take_either_word():
    d = block_dict()
    d["planning"] = planning_dict()
    assert scenario_from_dict(d).planning.loops == "allow"
    d["planning"]["loops"] = "Avoid"
    assert scenario_from_dict(d).planning.loops == "avoid"


def test_closed_ring_and_clockwise_polygons_are_accepted():
    d = block_dict()
    d["parts"][0]["polygon"] = [[0, 0], [0, 100], [400, 100], [400, 0], [0, 0]]
    assert contact_set(scenario_from_dict(d)) == contact_set(scenario_from_dict(block_dict()))


def test_contacts_within_tolerance_and_loose_beyond():
    d = block_dict()
    d["parts"][0]["polygon"] = [[x, y + 1e-5] for x, y in BLOCK]
    assert len(scenario_from_dict(d).assembly.contacts) == 2
    d["parts"][0]["polygon"] = [[x, y + 1.0] for x, y in BLOCK]
    with pytest.raises(ScenarioError, match=r"contacts: part 'block' is loose"):
        scenario_from_dict(d)
    d["contact_tolerance"] = 2.0
    assert len(scenario_from_dict(d).assembly.contacts) == 2


def test_vertex_on_pusher_edge():
    d = block_dict()
    d["parts"][0]["polygon"] = [[200, 0], [300, 100], [100, 100]]
    (c,) = scenario_from_dict(d).assembly.contacts
    assert c.other == PUSHER and np.allclose(c.point, [200, 0]) and np.allclose(c.normal, [0, 1])


def test_pusher_vertex_on_part_edge():
    d = block_dict(pusher={"polygon": [[150, -100], [250, -100], [200, 0]]})
    (c,) = scenario_from_dict(d).assembly.contacts
    assert c.part == 0 and c.other == PUSHER
    assert np.allclose(c.point, [200, 0]) and np.allclose(c.normal, [0, 1])


@pytest.mark.parametrize("triangle_first", [False, True])
def test_part_vertex_on_part_edge_normal_into_lower_index(triangle_first):
    tri = {"name": "tri", "polygon": [[200, 100], [300, 200], [100, 200]], "mass": 1,
           "mu_support": 0.3}
    d = block_dict()
    d["parts"] = [tri, *d["parts"]] if triangle_first else [*d["parts"], tri]
    a = scenario_from_dict(d).assembly
    (c,) = [c for c in a.contacts if c.other != PUSHER]
    assert np.allclose(c.point, [200, 100])
    if triangle_first:
        assert (c.part, c.other) == (0, 1) and np.allclose(c.normal, [0, 1])
    else:
        assert (c.part, c.other) == (0, 1) and np.allclose(c.normal, [0, -1])


def test_convex_vertex_in_concave_pusher_corner_two_normals():
    d = block_dict(pusher={"polygon": L_PUSHER})
    d["parts"][0]["polygon"] = [[0, 0], [200, 100], [100, 200]]
    cs = scenario_from_dict(d).assembly.contacts
    assert len(cs) == 2
    assert all(np.allclose(c.point, [0, 0]) for c in cs)
    assert sorted(tuple(np.round(c.normal, 12)) for c in cs) == [(0, 1), (1, 0)]


def test_concave_part_vertex_on_pusher_tip_two_normals():
    d = block_dict(pusher={"polygon": [[-100, -200], [100, -200], [0, 0]]})
    d["parts"][0]["polygon"] = [[-200, -50], [0, 0], [200, -50], [200, 200], [-200, 200]]
    cs = scenario_from_dict(d).assembly.contacts
    assert len(cs) == 2 and all(np.allclose(c.point, [0, 0]) for c in cs)
    expected = np.array([[-50, 200], [50, 200]]) / np.hypot(50, 200)  # into the part
    got = np.array(sorted(tuple(c.normal) for c in cs))
    assert np.allclose(got, expected)


def test_block_in_l_corner_edges_give_four_contacts_without_duplicates():
    d = block_dict(pusher={"polygon": L_PUSHER})
    cs = scenario_from_dict(d).assembly.contacts
    got = sorted((tuple(c.point), tuple(np.round(c.normal, 12))) for c in cs)
    assert got == [((0, 0), (0, 1)), ((0, 0), (1, 0)), ((0, 100), (1, 0)), ((400, 0), (0, 1))]


def test_partial_edge_overlap_ends_at_the_shorter_edge():
    short = {"name": "short", "polygon": [[400, 0], [500, 0], [500, 50], [400, 50]], "mass": 1,
             "mu_support": 0.3}
    d = block_dict(pusher={"polygon": [[-50, -20], [600, -20], [600, 0], [-50, 0]]})
    d["parts"].append(short)
    cs = [c for c in scenario_from_dict(d).assembly.contacts if c.other == 1]
    assert sorted(tuple(c.point) for c in cs) == [(400, 0), (400, 50)]
    assert all(c.part == 0 and np.allclose(c.normal, [-1, 0]) for c in cs)


@pytest.mark.parametrize("where", ["pusher", "part"])
def test_straight_vertices_do_not_change_contacts(where):
    d = block_dict()
    if where == "pusher":
        d["pusher"]["polygon"] = [[-50, -20], [450, -20], [450, 0], [200, 0], [-50, 0]]
    else:
        d["parts"][0]["polygon"] = [[0, 0], [200, 0], [400, 0], [400, 100], [0, 100]]
    assert contact_set(scenario_from_dict(d)) == contact_set(scenario_from_dict(block_dict()))


def test_side_by_side_blocks_on_a_fence():
    right = {"name": "right", "polygon": [[400, 0], [800, 0], [800, 100], [400, 100]],
             "mass": 1, "mu_support": 0.3}
    d = block_dict(pusher={"polygon": [[-50, -20], [850, -20], [850, 0], [-50, 0]]})
    d["parts"].append(right)
    got = contact_set(scenario_from_dict(d))
    assert got == sorted([
        (0, -1, 0.0, 0.0, 0.0, 1.0, 0.0), (0, -1, 400.0, 0.0, 0.0, 1.0, 0.0),
        (1, -1, 400.0, 0.0, 0.0, 1.0, 0.0), (1, -1, 800.0, 0.0, 0.0, 1.0, 0.0),
        (0, 1, 400.0, 0.0, -1.0, 0.0, 0.0), (0, 1, 400.0, 100.0, -1.0, 0.0, 0.0),
    ])


# --------------------------------------------------------------------------- explicit contacts


def test_explicit_contacts_parse():
    d = block_dict(contact_mu=0.2, contacts=[
        {"part": "block", "other": "pusher", "point": [0, 0], "normal": [0, 3]},
        {"part": "block", "other": "pusher", "point": [250, 0], "normal": [0, 1], "mu": 0.7},
    ])
    a = scenario_from_dict(d).assembly
    assert len(a.contacts) == 2
    c0, c1 = a.contacts
    assert np.allclose(c0.normal, [0, 1]) and c0.mu == 0.2 and c0.other == PUSHER
    assert np.allclose(c1.point, [250, 0]) and c1.mu == 0.7


def test_explicit_part_part_contact():
    top = {"name": "top", "polygon": [[0, 100], [400, 100], [400, 200], [0, 200]], "mass": 1,
           "mu_support": 0.3}
    d = block_dict(contacts=[
        {"part": "block", "other": "pusher", "point": [0, 0], "normal": [0, 1]},
        {"part": "block", "other": "pusher", "point": [400, 0], "normal": [0, 1]},
        {"part": "top", "other": "block", "point": [10, 100], "normal": [0, 1]},
    ])
    d["parts"].append(top)
    c = scenario_from_dict(d).assembly.contacts[2]
    assert (c.part, c.other) == (1, 0) and np.allclose(c.normal, [0, 1])


# --------------------------------------------------------------------------- planning and map


def test_planning_section_parses_in_radians():
    s = scenario_from_dict(block_dict(planning=planning_dict()))
    p = s.planning
    assert isinstance(p, PlanningSpec)
    assert p.planner == "sst" and p.seed == 1 and p.time_limit == 10
    assert p.goal[2] == pytest.approx(np.pi / 2) and p.start[2] == 0
    assert p.goal_tolerance_angle == pytest.approx(np.radians(5))
    assert p.speed_angular == pytest.approx(np.radians(20)) and p.speed_linear == 200
    assert p.workspace.shape == (2, 2) and p.obstacles == ()
    q = planning_dict()
    for k in ("planner", "time_limit", "seed", "obstacles"):
        del q[k]
    p = scenario_from_dict(block_dict(planning=q)).planning
    assert (p.planner, p.time_limit, p.seed, p.obstacles) == ("lattice", 10.0, 0, ())


def test_map_section_parses():
    m = scenario_from_dict(block_dict(map={"region": [[-10, -20], [30, 40]], "resolution": 25,
                                           "length_scale": 188})).map
    assert isinstance(m, MapSpec)
    assert m.region.tolist() == [[-10, -20], [30, 40]] and m.resolution == 25
    assert m.length_scale == 188
    m = scenario_from_dict(block_dict(map={"resolution": 5})).map
    assert m.region is None and m.length_scale is None


# --------------------------------------------------------------------------- bad input


def _set(path, value):
    """Mutator: set a nested key path like ("parts", 0, "mass")."""
    def mutate(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
    return mutate


def _del(path):
    def mutate(d):
        node = d
        for k in path[:-1]:
            node = node[k]
        del node[path[-1]]
    return mutate


def _add_part(**part):
    def mutate(d):
        d["parts"].append({"mass": 1, "mu_support": 0.3, **part})
    return mutate


def _plan(**over):
    return _set(("planning",), planning_dict(**over))


def _cad_far(dx):
    """Mutator: the polygons given in CAD coordinates ``dx`` from the assembly frame's origin,
    the poses moved so that the pusher and parts stay where they were."""
    def mutate(d):
        for poly in [d["pusher"]["polygon"]] + [q["polygon"] for q in d["parts"]]:
            for pt in poly:
                pt[0] += dx
        d["planning"] = planning_dict(start=[500 - dx, 500, 0], goal=[4500 - dx, 3000, 0])
    return mutate


SQUARE_FAR = [[1000, 1000], [1100, 1000], [1100, 1100], [1000, 1100]]

BAD = [
    ("unknown-top", _set(("part",), 1), "part", r"unknown key 'part' \(did you mean 'parts'\?\)"),
    ("unknown-part-key", _set(("parts", 0, "mas"), 1), "parts[0].mas",
     r"unknown key 'mas' \(did you mean 'mass'\?\)"),
    ("missing-mass", _del(("parts", 0, "mass")), "parts[0].mass", "missing required key 'mass'"),
    ("missing-pusher", _del(("pusher",)), "pusher", "missing required key 'pusher'"),
    ("mass-text", _set(("parts", 0, "mass"), "heavy"), "parts[0].mass", "must be a number"),
    ("mass-exp-text", _set(("parts", 0, "mass"), "1e3"), "parts[0].mass", "write 1000.0"),
    ("mass-bool", _set(("parts", 0, "mass"), True), "parts[0].mass", "must be a number"),
    ("mass-inf", _set(("parts", 0, "mass"), float("inf")), "parts[0].mass", "finite"),
    ("mass-nan", _set(("parts", 0, "mass"), float("nan")), "parts[0].mass", "finite"),
    ("mass-zero", _set(("parts", 0, "mass"), 0), "parts[0].mass", "must be positive, got 0"),
    ("mass-negative", _set(("parts", 0, "mass"), -1), "parts[0].mass", "must be positive"),
    ("mu-support-zero", _set(("parts", 0, "mu_support"), 0), "parts[0].mu_support", "positive"),
    ("support-radius", _set(("parts", 0, "support_radius"), -5), "parts[0].support_radius",
     "positive"),
    ("contact-mu", _set(("contact_mu",), -0.1), "contact_mu", "zero or positive"),
    ("tolerance", _set(("contact_tolerance",), 0), "contact_tolerance", "positive"),
    ("gravity", _set(("gravity",), -9.8), "gravity", "positive"),
    ("gravity-no-default", _set(("units",), {"length": "in"}), "gravity",
     "missing required key 'gravity'"),
    ("units-type", _set(("units",), {"length": 3}), "units.length", "non-empty text"),
    ("two-vertices", _set(("parts", 0, "polygon"), [[0, 0], [1, 0]]), "parts[0].polygon",
     "at least 3 vertices"),
    ("bowtie", _set(("parts", 0, "polygon"), [[0, 0], [400, 100], [400, 0], [0, 100]]),
     "parts[0].polygon", "not simple"),
    ("zero-area", _set(("parts", 0, "polygon"), [[0, 0], [100, 0], [200, 0]]),
     "parts[0].polygon", "zero area"),
    ("repeated-vertex", _set(("parts", 0, "polygon"), [[0, 0], [400, 0], [400, 0], [0, 100]]),
     "parts[0].polygon", "coincide"),
    ("point-3d", _set(("parts", 0, "polygon"), [[0, 0], [400, 0, 1], [0, 100]]),
     "parts[0].polygon[1]", "list of 2 numbers"),
    ("pusher-polygon-type", _set(("pusher", "polygon"), "square"), "pusher.polygon",
     r"list of \[x, y\] points"),
    ("parts-empty", _set(("parts",), []), "parts", "non-empty list"),
    ("part-not-mapping", _set(("parts", 0), [1, 2]), "parts[0]", "must be a mapping"),
    ("duplicate-name", _add_part(name="block", polygon=[[0, 100], [10, 100], [10, 110]]),
     "parts[1].name", "duplicate part name 'block'"),
    ("name-pusher", _set(("parts", 0, "name"), "pusher"), "parts[0].name", "names the pusher"),
    ("overlap-parts", _add_part(name="b", polygon=[[100, 50], [200, 50], [200, 150]]),
     "parts[1].polygon", "overlaps part 'block'"),
    ("overlap-pusher", _set(("parts", 0, "polygon"), [[0, -5], [400, -5], [400, 100], [0, 100]]),
     "parts[0].polygon", "overlaps the pusher"),
    ("cm-outside", _set(("parts", 0, "cm"), [500, 50]), "parts[0].cm", "outside the part"),
    ("contacts-word", _set(("contacts",), "automatic"), "contacts", "must be 'auto' or"),
    ("loose-part", _add_part(name="far", polygon=SQUARE_FAR), "contacts",
     "part 'far' is loose"),
    ("not-joined", lambda d: (_add_part(name="far", polygon=SQUARE_FAR)(d),
                              _add_part(name="far2", polygon=[[1100, 1000], [1200, 1000],
                                                              [1200, 1100], [1100, 1100]])(d)),
     "contacts", "part 'far' is not joined to the pusher"),
    ("convex-corners", _add_part(name="corner", polygon=[[400, 100], [500, 100], [500, 200],
                                                         [400, 200]]),
     "contacts", "corner to convex corner at \\(400, 100\\)"),
    ("contact-unknown-part", _set(("contacts",), [{"part": "blok", "other": "pusher",
                                                  "point": [0, 0], "normal": [0, 1]}]),
     "contacts[0].part", r"unknown part 'blok' \(did you mean 'block'\?\)"),
    ("contact-unknown-other", _set(("contacts",), [{"part": "block", "other": "pushr",
                                                   "point": [0, 0], "normal": [0, 1]}]),
     "contacts[0].other", r"did you mean 'pusher'\?"),
    ("contact-same-body", _set(("contacts",), [{"part": "block", "other": "block",
                                               "point": [0, 0], "normal": [0, 1]}]),
     "contacts[0].other", "two different bodies"),
    ("contact-zero-normal", _set(("contacts",), [{"part": "block", "other": "pusher",
                                                 "point": [0, 0], "normal": [0, 0]}]),
     "contacts[0].normal", "zero length"),
    ("contact-off-part", _set(("contacts",), [{"part": "block", "other": "pusher",
                                              "point": [200, 50], "normal": [0, 1]}]),
     "contacts[0].point", "not on the boundary of part 'block'"),
    ("contact-off-pusher", _set(("contacts",), [{"part": "block", "other": "pusher",
                                                "point": [0, 100], "normal": [0, 1]}]),
     "contacts[0].point", "not on the boundary of the pusher"),
    ("contact-mu", _set(("contacts",), [{"part": "block", "other": "pusher", "point": [0, 0],
                                        "normal": [0, 1], "mu": -1}]),
     "contacts[0].mu", "zero or positive"),
    ("contact-key", _set(("contacts",), [{"part": "block", "other": "pusher", "point": [0, 0],
                                         "normal": [0, 1], "muu": 1}]),
     "contacts[0].muu", r"did you mean 'mu'\?"),
    ("start-in-obstacle", _plan(obstacles=[[[400, 400], [600, 400], [600, 600], [400, 600]]]),
     "planning.start", r"hit planning.obstacles\[0\]"),
    ("goal-outside", _plan(goal=[7000, 3000, 0]), "planning.goal", "outside the workspace"),
    ("origin-off-cad", _cad_far(20000.0), "planning.start",
     r"\(the assembly frame's origin\) is outside the workspace .* though the pusher and "
     r"parts are inside: .* polygons are 19950 from it; give the pusher and part "
     r"polygons in a frame whose origin is on or near the pusher"),
    ("goal-sticks-out", _plan(goal=[5800, 3000, 0]), "planning.goal", "stick out"),
    ("start-sticks-out", _plan(start=[10, 500, 0]), "planning.start", "stick out"),
    ("speed-zero", _plan(speed={"linear": 0, "angular": 20}), "planning.speed.linear",
     "positive"),
    ("speed-angular", _plan(speed={"linear": 1, "angular": -20}), "planning.speed.angular",
     "positive"),
    ("speed-missing", _plan(speed={"linear": 1}), "planning.speed.angular", "missing"),
    ("time-limit", _plan(time_limit=0), "planning.time_limit", "positive"),
    ("planner", _plan(planner="rrtt"), "planning.planner", r"unknown planner 'rrtt' \(did you"),
    ("loops", _plan(loops="never"), "planning.loops", r"one of allow, avoid, got 'never'"),
    ("tolerance-negative", _plan(goal_tolerance={"position": -1, "angle": 5}),
     "planning.goal_tolerance.position", "positive"),
    ("tolerance-angle", _plan(goal_tolerance={"position": 1, "angle": -5}),
     "planning.goal_tolerance.angle", "positive"),
    ("workspace-flat", _plan(workspace=[[0, 0], [6000, 0]]), "planning.workspace",
     "xmin < xmax"),
    ("workspace-three", _plan(workspace=[[0, 0], [1, 1], [2, 2]]), "planning.workspace",
     r"\[\[xmin, ymin\]"),
    ("obstacle-bad", _plan(obstacles=[[[0, 0], [1, 1]]]), "planning.obstacles[0]",
     "at least 3"),
    ("seed", _plan(seed=1.5), "planning.seed", "whole number"),
    ("start-short", _plan(start=[1, 2]), "planning.start", "3 numbers"),
    ("planning-key", _plan(goal_tolerence=1), "planning.goal_tolerence",
     r"did you mean 'goal_tolerance'\?"),
    ("map-resolution", _set(("map",), {"resolution": 0}), "map.resolution", "positive"),
    ("map-region", _set(("map",), {"region": [[0, 0], [-1, 5]]}), "map.region", "xmin < xmax"),
    ("map-key", _set(("map",), {"resolutoin": 3}), "map.resolutoin",
     r"did you mean 'resolution'\?"),
]


@pytest.mark.parametrize(("mutate", "key", "message"), [b[1:] for b in BAD],
                         ids=[b[0] for b in BAD])
def test_bad_input_names_file_and_key(mutate, key, message):
    d = block_dict()
    mutate(d)
    pattern = re.escape(f"bad.yaml: {key}: ") + ".*" + message
    with pytest.raises(ScenarioError, match=pattern) as info:
        scenario_from_dict(d, file="bad.yaml")
    err = info.value
    assert err.file == "bad.yaml" and err.key == key
    assert "\n" not in str(err)


def test_top_level_must_be_a_mapping():
    with pytest.raises(ScenarioError, match=r"^x.yaml: the file must be a mapping"):
        scenario_from_dict([1, 2], file="x.yaml")


def test_yaml_syntax_error_gives_line(tmp_path):
    f = tmp_path / "broken.yaml"
    f.write_text("name: x\npusher:\n  polygon: [[0, 0], [1, 0]\nparts: []\n")
    with pytest.raises(ScenarioError, match=r"broken.yaml: YAML syntax error at line \d+"):
        load_scenario(f)


def test_yaml_duplicate_key_rejected(tmp_path):
    f = tmp_path / "dup.yaml"
    f.write_text(yaml.safe_dump(block_dict()) + "name: again\n")
    with pytest.raises(ScenarioError, match=r"dup.yaml: .*duplicate key 'name'"):
        load_scenario(f)


def test_empty_and_missing_files(tmp_path):
    f = tmp_path / "empty.yaml"
    f.write_text("# nothing\n")
    with pytest.raises(ScenarioError, match=r"empty.yaml: the file is empty"):
        load_scenario(f)
    with pytest.raises(ScenarioError, match=r"nope.yaml: cannot read"):
        load_scenario(tmp_path / "nope.yaml")


def test_file_errors_name_the_file(tmp_path):
    d = block_dict()
    d["parts"][0]["mass"] = -2
    f = tmp_path / "neg.yaml"
    f.write_text(yaml.safe_dump(d))
    with pytest.raises(ScenarioError, match=re.escape(f"{f}: parts[0].mass: must be positive")):
        load_scenario(f)


def test_blocked_goal_is_free_but_enclosed(blocked_goal_path):
    s = load_scenario(blocked_goal_path)
    goal = s.planning.goal
    inside = [o for o in s.planning.obstacles
              if (o[:, 0].min() <= goal[0] <= o[:, 0].max())
              and (o[:, 1].min() <= goal[1] <= o[:, 1].max())]
    assert not inside  # the goal point is in no obstacle (the loader checked the footprint)
    walls = s.planning.obstacles
    assert len(walls) == 4
    xs = sorted({float(v) for w in walls for v in w[:, 0]})
    assert xs[0] < goal[0] < xs[-1]


# --------------------------------------------------------------------------- properties


def _translated(d: dict, off: np.ndarray) -> dict:
    d = copy.deepcopy(d)
    d.pop("planning", None)
    d.pop("map", None)
    d["pusher"]["polygon"] = [[x + off[0], y + off[1]] for x, y in d["pusher"]["polygon"]]
    for p in d["parts"]:
        p["polygon"] = [[x + off[0], y + off[1]] for x, y in p["polygon"]]
        if "cm" in p:
            p["cm"] = [p["cm"][0] + off[0], p["cm"][1] + off[1]]
    return d


RAW = {n: yaml.safe_load(shipped_path(n).read_text())
       for n in ("paper_fig9", "paper_fig11", "experiment", "block_friction")}
OFFSET = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(name=st.sampled_from(sorted(RAW)), dx=OFFSET, dy=OFFSET)
def test_translation_moves_contacts_and_keeps_normals(name, dx, dy):
    off = np.array([dx, dy])
    base = scenario_from_dict(_translated(RAW[name], np.zeros(2)))
    moved = scenario_from_dict(_translated(RAW[name], off))
    a, b = base.assembly.contacts, moved.assembly.contacts
    assert len(a) == len(b)
    size = max(abs(dx), abs(dy), 1.0)
    for c, m in zip(a, b, strict=True):
        assert (c.part, c.other, c.mu) == (m.part, m.other, m.mu)
        assert np.allclose(m.point, c.point + off, rtol=0, atol=1e-9 * size)
        assert np.allclose(m.normal, c.normal, rtol=0, atol=1e-9)


@pytest.mark.parametrize("point", [[0, 0], [200, 0], [400, 0]])
def test_explicit_normal_pointing_out_of_the_part_is_an_error(point):
    """A flipped normal would turn pulling the block away from its fence into P."""
    d = block_dict(contacts=[{"part": "block", "other": "pusher", "point": point,
                              "normal": [0, -1], "mu": 0.5}])
    with pytest.raises(ScenarioError, match=r"x\.yaml: contacts\[0\]\.normal: .*points out of "
                                            r"part 'block'.*flip its sign"):
        scenario_from_dict(d, file="x.yaml")
    d["contacts"][0]["normal"] = [0, 1]
    assert scenario_from_dict(d, file="x.yaml").assembly.contacts[0].normal.tolist() == [0, 1]
