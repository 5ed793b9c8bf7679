"""MuJoCo physics check (issue 5): short, coarse pushes whose outcome is not in doubt."""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scenario_texts import FENCE_BLOCK

from stable_transport import se2
from stable_transport import simulation as sim
from stable_transport.labels import classify
from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher, polygon_area
from stable_transport.twist import translation_twist

UNITS = {"length": "mm", "mass": "kg"}
FAST = sim.QUICK  # 2 ms steps, 0.1 s settling, half an assembly size of travel


def fence(mu: float) -> Assembly:
    """A 40 x 40 mm, 0.1 kg block against a straight fence along x = 0 (normal +x)."""
    block = Part("block", [(0, -20), (40, -20), (40, 20), (0, 20)], 0.1, 0.5)
    pusher = Pusher([(-10, -50), (0, -50), (0, 50), (-10, 50)])
    contacts = [Contact(0, PUSHER, (0, -20), (1, 0), mu), Contact(0, PUSHER, (0, 20), (1, 0), mu)]
    return Assembly((block,), pusher, contacts)


FENCE_YAML = FENCE_BLOCK


def args(scenario, **kw) -> argparse.Namespace:
    base = dict(scenario=str(scenario), twist=None, cor=None, sense=None, translate=None,
                trajectory=None, out=None, duration=None, json=True)
    base.update(kw)
    return argparse.Namespace(**base)


# ------------------------------------------------------------------------------ the three pushes


def test_p_translation_into_frictional_fence_stays_assembled():
    a = fence(0.5)
    twist = translation_twist(math.radians(10))[0]  # 10 deg off the normal, cone is 26.6 deg
    assert classify(a, twist)[0] == "P"
    out, res = sim.check_push(a, twist, units=UNITS, config=FAST)
    assert out.assembled, out
    assert out.failure is None
    assert out.max_drift < 0.25 * out.drift_threshold
    assert out.max_penetration < 0.1 * out.drift_threshold
    assert res.touching_pusher.all()
    # the pusher really moved half an assembly size along the twist
    travelled = np.linalg.norm(res.pusher[-1, :2] - res.pusher[0, :2])
    assert travelled == pytest.approx(0.5 * res.size, rel=0.05)


def test_i_translation_pulled_away_separates():
    a = fence(0.5)
    twist = translation_twist(math.pi)[0]  # the fence moves away from the block
    assert classify(a, twist)[0] == "I"
    out, res = sim.check_push(a, twist, units=UNITS, config=FAST)
    assert not out.assembled
    assert out.failure == "separated from the pusher"
    assert res.stopped_early
    assert not res.touching_pusher[-1].any()


def test_i_translation_sideways_along_frictionless_fence_slides():
    a = fence(0.0)
    twist = translation_twist(math.radians(45))[0]
    assert classify(a, twist)[0] == "I"
    out, res = sim.check_push(a, twist, units=UNITS, config=FAST)
    assert not out.assembled
    assert out.failure == "slid along the pusher"
    rel = res.relative[-1, 0]
    assert rel[1] < -out.drift_threshold  # it lags behind along the fence (-y in pusher frame)
    assert abs(rel[0] - res.relative[0, 0, 0]) < 0.1 * out.drift_threshold  # still on the fence


def test_trajectory_csv_of_two_p_segments_stays_assembled(tmp_path, capsys):
    scen = tmp_path / "fence.yaml"
    scen.write_text(FENCE_YAML)
    # two straight segments, 0 deg then 15 deg off the fence normal, 20 mm/s, from (100, 50, 30 deg)
    th = math.radians(30)
    v1 = np.array([20.0, 0.0, 0.0])
    v2 = 20.0 * np.array([math.cos(math.radians(15)), math.sin(math.radians(15)), 0.0])
    p0 = np.array([100.0, 50.0, th])
    p1 = sim.compose(p0, sim.se2_exp(v1, 1.0))
    p2 = sim.compose(p1, sim.se2_exp(v2, 1.0))
    rows = [(0.0, *p0, *v1), (1.0, *p1, *v2), (2.0, *p2, *v2)]
    csv_path = tmp_path / "traj.csv"
    from stable_transport.scenario import load_scenario
    from stable_transport.trajectory import csv_metadata

    sc = load_scenario(scen)  # the metadata line: without it the CSV is refused (issue 20)
    csv_path.write_text(csv_metadata(sc.assembly, sc.units) + "\n"
                        "t,x,y,theta,vx,vy,w,label\n"
                        + "".join(",".join(f"{v:.10g}" for v in r) + ",P\n" for r in rows))
    out_dir = tmp_path / "out"
    rc = sim.run_simulate_cli(args(scen, trajectory=str(csv_path), out=str(out_dir)))
    assert rc == 0
    report = json.loads(capsys.readouterr().out)
    assert report["assembled"] is True and report["failure"] is None
    assert report["max_drift"] < report["drift_threshold"]
    assert report["max_drift_angle"] < 2.0
    assert (out_dir / "poses.csv").stat().st_size > 0
    assert (out_dir / "poses.png").read_bytes()[:4] == b"\x89PNG"
    # the pusher ended where the CSV ends (poses.csv holds the pusher pose over time)
    last = (out_dir / "poses.csv").read_text().strip().splitlines()[-1].split(",")
    assert np.allclose([float(x) for x in last[1:4]], p2, atol=1e-6)


# ------------------------------------------------------------------------------ building blocks


@settings(max_examples=40, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2), st.floats(-3, 3), st.floats(0, 2))
def test_se2_exp_matches_many_small_steps(vx, vy, w, t):
    xi = np.array([vx, vy, w])
    exact = sim.se2_exp(xi, t)
    pose = np.zeros(3)
    n = 2000
    for _ in range(n):  # first-order steps in the body frame converge to exp(t xi)
        pose = sim.compose(pose, xi * (t / n))
    assert np.allclose(exact, pose, atol=5e-3)
    # exp((s + t) xi) = exp(s xi) o exp(t xi), and relative() undoes compose()
    a, b = sim.se2_exp(xi, 0.3), sim.se2_exp(xi, t)
    assert np.allclose(sim.compose(a, b), sim.se2_exp(xi, 0.3 + t), atol=1e-9)
    back = sim.relative(a, sim.compose(a, b))  # angles come back wrapped to [-pi, pi)
    assert np.allclose(back[:2], b[:2], atol=1e-9)
    assert abs(math.remainder(back[2] - b[2], 2 * math.pi)) < 1e-9


def test_point_at_cor_stays_fixed():
    xi = np.array([2.0, -1.0, 0.5])  # COR (-vy/w, vx/w) = (2, 4)
    t = np.linspace(0, 5, 7)
    poses = sim.compose(np.zeros(3), sim.se2_exp(xi, t))
    cor_world = se2.apply(poses, np.array([[2.0, 4.0]]))[:, 0]
    assert np.allclose(cor_world, [2.0, 4.0])


def test_convex_pieces_of_an_l_shape():
    """Two convex pieces whose union is the L and whose every edge lies on the L's boundary:
    they overlap in the corner square instead of meeting along an internal cut (a cut ending
    at the reflex corner gave a part's corner there a contact normal along the cut)."""
    import shapely

    ell = np.array([(0, 0), (4, 0), (4, 1), (1, 1), (1, 3), (0, 3)], dtype=float)
    pieces = sim.convex_pieces(ell)
    assert len(pieces) == 2
    assert all(sim.is_convex(p) for p in pieces)
    whole = shapely.Polygon(ell)
    union = shapely.union_all([shapely.Polygon(p) for p in pieces])
    assert union.symmetric_difference(whole).area == pytest.approx(0.0, abs=1e-12)
    for p in pieces:
        for a, b in zip(p, np.roll(p, -1, axis=0), strict=True):
            mid = shapely.points([a, b, (a + b) / 2])
            assert np.all(shapely.distance(whole.boundary, mid) < 1e-12), (a, b)
    assert sum(polygon_area(p) for p in pieces) == pytest.approx(polygon_area(ell) + 1.0)
    square = np.array([(0, 0), (1, 0), (1, 1), (0, 1)], dtype=float)
    assert len(sim.convex_pieces(square)) == 1


def test_model_units_and_nonconvex_parts():
    # an L-shaped part (mesh pieces) in an L-shaped pusher corner, in cm and grams
    ell = [(0, 0), (6, 0), (6, 2), (2, 2), (2, 5), (0, 5)]
    part = Part("ell", ell, 150.0, 0.4)
    pusher = Pusher([(-1, -1), (8, -1), (8, 0), (0, 0), (0, 7), (-1, 7)])
    contacts = [Contact(0, PUSHER, (0, 0), (0, 1), 0.3), Contact(0, PUSHER, (6, 0), (0, 1), 0.3),
                Contact(0, PUSHER, (0, 0), (1, 0), 0.3), Contact(0, PUSHER, (0, 5), (1, 0), 0.3)]
    a = Assembly((part,), pusher, contacts)
    sm = sim.build_model(a, {"length": "cm", "mass": "g"}, FAST)
    assert sm.length_scale == 0.01 and sm.size == pytest.approx(math.hypot(6, 5) * 0.01)
    # the L part is two convex prisms: the overlapping rectangles of its arms (boxes)
    assert sm.xml.count('name="part0_g') == 2 and sm.xml.count('type="box"') >= 4
    assert sm.model.body_mass[sm.model.body("part0").id] == pytest.approx(0.150)
    out, res = sim.check_push(a, translation_twist(math.radians(45))[0],
                              units={"length": "cm", "mass": "g"}, config=FAST)
    assert out.assembled, out
    assert res.settle_shift < out.drift_threshold


def test_bad_input_exits_2(tmp_path, capsys):
    scen = tmp_path / "fence.yaml"
    scen.write_text(FENCE_YAML)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y\n0,0,0\n")
    assert sim.run_simulate_cli(args(scen, trajectory=str(bad))) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "missing column" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert sim.run_simulate_cli(args(scen, twist=[0.0, 0.0, 0.0])) == 2
    assert "--twist" in capsys.readouterr().err
    assert sim.run_simulate_cli(args(scen)) == 2
    assert "exactly one" in capsys.readouterr().err
    assert sim.run_simulate_cli(args(tmp_path / "missing.yaml", translate=0.0)) == 2


def test_summary_output(tmp_path, capsys):
    scen = tmp_path / "fence.yaml"
    scen.write_text(FENCE_YAML)
    rc = sim.run_simulate_cli(args(scen, translate=180.0, json=False, duration=0.5))
    assert rc == 0
    text = capsys.readouterr().out
    assert "broke (separated from the pusher)" in text and "max drift" in text


def _scenario(name):
    from pathlib import Path

    from stable_transport.scenario import load_scenario

    return load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / f"{name}.yaml")


def _run_trajectory(sc, times, poses, twists):
    sm = sim.build_model(sc.assembly, sc.units)
    res = sim.simulate(sm, sim.trajectory_motion(sm, times, poses, twists))
    return sim.assess(res, sc.assembly)


def test_planned_trajectory_stays_assembled(tmp_path):
    """Issue 5: a trajectory from the planner (open floor, frictionless fixture: every P push
    is guaranteed) keeps the assembly together in MuJoCo."""
    from stable_transport.planners.plan import plan

    sc = _scenario("open_floor")
    plan(sc, planner="kpiece1", time_limit=60, seed=1, steps=1000, out_dir=tmp_path)
    from stable_transport.trajectory import read_trajectory

    tf = read_trajectory(tmp_path / "trajectory.csv", assembly=sc.assembly, units=sc.units)
    out = _run_trajectory(sc, tf.times, tf.poses, tf.twists)
    assert out.assembled, out
    assert out.max_drift < 0.25 * 0.02 * sim.assembly_size(sc.assembly)


def test_trajectory_of_i_twists_breaks():
    """A deliberately bad trajectory: a P push, then a pull away from the fixture (I)."""
    from stable_transport import analyze, translation_twist
    from stable_transport.se2 import compose, exp

    sc = _scenario("open_floor")
    good, bad = translation_twist(np.radians([45.0, 225.0]))
    assert analyze(sc.assembly, np.vstack([good, bad])).labels.tolist() == ["P", "I"]
    v = 5.0
    twists = np.vstack([good * v, bad * v])
    p0 = np.array([50.0, 50.0, 0.0])
    p1 = compose(p0, exp(twists[0], 4.0))
    times = np.array([0.0, 4.0, 8.0])
    poses = np.vstack([p0, p1, compose(p1, exp(twists[1], 4.0))])
    out = _run_trajectory(sc, times, poses, np.vstack([twists, twists[-1:]]))
    assert not out.assembled
    assert out.failure


# ------------------------------------------------------------------------------ support friction


def _slip_rate(res) -> float:
    """Slip along the fence per distance pushed, over the last two thirds of the push."""
    rel = res.relative[:, 0]
    h = len(rel) // 3
    return float(-(rel[-1, 1] - rel[h, 1]) / np.linalg.norm(res.pusher[-1, :2] - res.pusher[h, :2]))


def test_fence_holds_below_the_cone_and_slides_at_the_coulomb_rate():
    """Issue 9: a 1 kg block on a mu = 0.5 fence (cone 26.57 deg) with Coulomb support
    friction: 26 deg holds, 30 deg slides at sin(a) - mu cos(a) per distance pushed."""
    a = fence(0.5)
    cfg = sim.SimConfig(settle_time=0.1, ramp_time=0.1, travel_ratio=1.0, stop_factor=0)
    sm = sim.build_model(a, UNITS, cfg)
    held = _slip_rate(sim.push(sm, translation_twist(math.radians(26.0))[0])[1])
    assert abs(held) < 5e-4  # < 0.5 mm per metre
    res = sim.push(sm, translation_twist(math.radians(30.0))[0])[1]
    coulomb = math.sin(math.radians(30)) - 0.5 * math.cos(math.radians(30))
    assert _slip_rate(res) == pytest.approx(coulomb, rel=0.05)


@pytest.mark.parametrize("kind", sim.SUPPORTS)
def test_pressure_distributions_are_centred_at_the_cm(kind):
    from shapely.geometry import Point, Polygon

    ell = Part("ell", [(0, 0), (6, 0), (6, 2), (2, 2), (2, 5), (0, 5)], 1.0, 0.4)
    off = Part("off", [(10, 0), (14, 0), (14, 3), (10, 3)], 1.0, 0.4, cm=(11.5, 1.2))
    asm = Assembly((ell, off), Pusher([(-1, -1), (20, -1), (20, 0), (-1, 0)]),
                   [Contact(0, PUSHER, (0, 0), (0, 1)), Contact(1, PUSHER, (10, 0), (0, 1))])
    pd = sim.pressure_distribution(asm, kind, seed=4)
    np.testing.assert_allclose(pd.centres(), asm.cms, atol=1e-9)
    for pts, w, part in zip(pd.points, pd.weights, asm.parts, strict=True):
        assert w.sum() == pytest.approx(1.0) and np.all(w >= 0)
        poly = Polygon(part.polygon).buffer(1e-9)
        assert all(poly.covers(Point(*p)) for p in pts)
        assert len(pts) == {"dipod": 2, "tripod": 3}.get(kind, len(pts))
    again = sim.pressure_distribution(asm, kind, seed=4)
    assert all(np.array_equal(a, b) for a, b in zip(pd.weights, again.weights, strict=True))


@pytest.mark.parametrize("kind", sim.SUPPORTS)
def test_pressure_on_the_support_models_area(kind):
    """``on="model"`` (issue 17): every support point lies on the area the part's support
    model certifies -- the disk of radius r about the CM for paper and footprint+disk, the
    polygon for footprint, the support_area polygon when given -- with weights >= 0 summing to
    1 and first moment at the CM; seeded (same seed, same points and weights)."""
    from shapely.geometry import Point, Polygon

    ell = [(0, 0), (6, 0), (6, 2), (2, 2), (2, 5), (0, 5)]
    feet = [(0, 0), (6, 0), (6, 1), (1, 1), (1, 5), (0, 5)]  # an L of feet under the ell
    bar = [(10, 0), (24, 0), (24, 2), (10, 2)]
    parts = (Part("paper", ell, 1.0, 0.4),
             Part("fp", bar, 1.0, 0.4, cm=(15.0, 1.2), support_model="footprint"),
             Part("feet", [(x + 30, y) for x, y in ell], 1.0, 0.4, cm=(30.6, 1.5),
                  support_model="footprint", support_area=[(x + 30, y) for x, y in feet]),
             Part("disk", [(x + 40, y) for x, y in bar], 1.0, 0.4, support_model="footprint",
                  support_area="disk"))
    asm = Assembly(parts, Pusher([(-1, -1), (60, -1), (60, 0), (-1, 0)]),
                   [Contact(i, PUSHER, (x0, 0), (0, 1)) for i, x0 in enumerate((0, 10, 30, 40))])
    pd = sim.pressure_distribution(asm, kind, seed=7, on="model")
    np.testing.assert_allclose(pd.centres(), asm.cms, atol=1e-9)
    outside = []
    for pts, w, part in zip(pd.points, pd.weights, asm.parts, strict=True):
        assert w.sum() == pytest.approx(1.0) and np.all(w >= 0)
        if part.name in ("paper", "disk"):
            d = np.linalg.norm(pts - part.cm, axis=1)
            assert np.all(d <= part.support_radius * (1 + 1e-9))
        else:
            area = Polygon(part.support_area if part.name == "feet" else part.polygon)
            assert all(area.buffer(1e-9).covers(Point(*p)) for p in pts)
        poly = Polygon(part.polygon).buffer(1e-9)
        outside.append(sum(wk for p, wk in zip(pts, w, strict=True)
                           if not poly.covers(Point(*p))))
    if kind in ("uniform", "random"):  # the disk's grid puts weight beyond the polygon
        assert outside[0] > 0.05 and outside[3] > 0.05
    assert outside[1] == 0 and outside[2] == 0
    again = sim.pressure_distribution(asm, kind, seed=7, on="model")
    assert all(np.array_equal(a, b) for a, b in zip(pd.points, again.points, strict=True))
    assert all(np.array_equal(a, b) for a, b in zip(pd.weights, again.weights, strict=True))
    on_part = sim.pressure_distribution(asm, kind, seed=7)  # default: under the part
    for pts, part in zip(on_part.points, asm.parts, strict=True):
        area = Polygon(part.support_area if part.name == "feet" else part.polygon)
        assert all(area.buffer(1e-9).covers(Point(*p)) for p in pts)
    with pytest.raises(ValueError, match="support area"):
        sim.pressure_distribution(asm, kind, on="disk")
    with pytest.raises(ValueError, match="support_on"):
        sim.SimConfig(support_on="floor")


def test_support_wrench_of_a_translation_and_of_a_spin():
    """Analytic: translation -> f_max against the motion through the CM; spin of a uniform
    square about its centre -> torque f_max x mean distance a (sqrt 2 + ln(1 + sqrt 2)) / 6."""
    sq = Part("sq", [(-1, -1), (1, -1), (1, 1), (-1, 1)], 2.0, 0.5)
    asm = Assembly((sq,), Pusher([(-3, -3), (3, -3), (3, -2), (-3, -2)]),
                   [Contact(0, PUSHER, (-1, -1), (0, 1)), Contact(0, PUSHER, (1, -1), (0, 1))])
    sm = sim.build_model(asm, {"length": "m", "mass": "kg"},
                         sim.SimConfig(support_grid=40))
    fr = sm.friction
    f_max = 0.5 * 2.0 * 9.81
    w = fr.wrenches(np.zeros((1, 3)), np.array([[0.3, -0.4, 0.0]]), 1)[0]
    np.testing.assert_allclose(w, [-0.6 * f_max, 0.8 * f_max, 0.0], rtol=1e-6, atol=1e-9)
    w = fr.wrenches(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), 1)[0]
    mean_r = 2.0 * (math.sqrt(2) + math.log(1 + math.sqrt(2))) / 6
    assert w[2] == pytest.approx(-f_max * mean_r, rel=2e-3)
    np.testing.assert_allclose(w[:2], 0.0, atol=1e-9)


def test_contact_floor_is_still_available():
    out, _ = sim.check_push(fence(0.5), translation_twist(0.0)[0], units=UNITS,
                            config=replace(sim.CONTACT_FLOOR, settle_time=0.1, ramp_time=0.1,
                                           travel_ratio=0.5))
    assert out.assembled


def test_cli_floor_support_and_engine_options(tmp_path, capsys, monkeypatch):
    from stable_transport.cli import main
    from stable_transport.simulation import dart

    scen = tmp_path / "fence.yaml"
    scen.write_text(FENCE_YAML)
    assert main(["simulate", str(scen), "--translate", "0", "--duration", "0.3", "--json",
                 "--support", "tripod", "--support-seed", "3"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["support"] == "tripod" and rep["support_seed"] == 3 and rep["assembled"]
    assert rep["support_on"] == "part"
    assert main(["simulate", str(scen), "--translate", "0", "--duration", "0.3", "--json",
                 "--support", "random", "--support-on", "model"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["support"] == "random" and rep["support_on"] == "model" and rep["assembled"]
    monkeypatch.setattr(dart, "available", lambda: False)
    assert main(["simulate", str(scen), "--translate", "0", "--engine", "dart"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "pip install" in err and "[dart]" in err


# ------------------------------------------------------------------------------ one verdict


def _fence06(tmp_path):
    from scenario_texts import BLOCK_ON_FENCE

    from stable_transport.scenario import load_scenario

    path = tmp_path / "fence06.yaml"
    path.write_text(BLOCK_ON_FENCE.replace("contact_mu: 0.5", "contact_mu: 0.6"))
    return path, load_scenario(path)


def test_slow_sliding_past_the_cone_edge_is_not_held(tmp_path, capsys):
    """Issue 18: the 400 x 100 block on a mu 0.6 fence pushed at 58.8 deg (31.2 deg from the
    fence normal, 0.24 deg past the cone edge; label I, margin -0.004) slides at Coulomb's
    rate sin - mu cos = 4.81 mm/m, about 4 mm over the protocol's 2 sizes: under the 2 % drift
    threshold, so it used to be reported held. The verdict sees the rate: sliding."""
    from stable_transport.cli import main
    from stable_transport.labels import margin

    path, sc = _fence06(tmp_path)
    tw = translation_twist(math.radians(58.8))
    assert classify(sc.assembly, tw).tolist() == ["I"]
    assert float(margin(sc.assembly, tw)[0]) == pytest.approx(-0.004, abs=5e-4)
    out, _ = sim.check_push(sc.assembly, tw[0], units=sc.units)
    a = math.radians(90 - 58.8)
    coulomb = math.sin(a) - 0.6 * math.cos(a)
    assert out.max_drift < out.drift_threshold  # the drift alone would call it held
    assert out.slip_rate == pytest.approx(coulomb, rel=0.05)
    assert out.verdict == "sliding" and not out.assembled
    assert out.failure == "slid along the pusher"
    assert main(["simulate", str(path), "--translate", "58.8", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["verdict"] == "sliding" and rep["assembled"] is False
    assert rep["slip_rate_mm_per_m"] == pytest.approx(1e3 * coulomb, rel=0.05)
    assert rep["units"]["slip_rate_mm_per_m"].startswith("mm per m")


def test_inside_the_cone_the_verdict_is_held_with_a_small_rate(tmp_path):
    """The same block 1 deg inside the cone (60 deg: 30 deg from the normal, cone 30.96): held,
    slip rate far under the 1 mm/m limit (engine creep only)."""
    _, sc = _fence06(tmp_path)
    out, _ = sim.check_push(sc.assembly, translation_twist(math.radians(60.0))[0],
                            units=sc.units, config=replace(sim.DEFAULT_CONFIG, travel_ratio=1.0))
    assert out.verdict == "held" and out.assembled
    assert out.slip_rate < 0.2 * out.slip_rate_limit


def test_every_number_of_simulate_json_names_its_unit(tmp_path, capsys):
    """Issue 19 item 4: every number of ``simulate --json`` has its unit in ``units`` (angles
    in degrees say so in the name as well)."""
    from stable_transport.cli import main

    scen = tmp_path / "fence.yaml"
    scen.write_text(FENCE_YAML)
    assert main(["simulate", str(scen), "--translate", "0", "--duration", "0.5", "--json",
                 "--out", str(tmp_path / "out")]) == 0
    rep = json.loads(capsys.readouterr().out)

    def numbers(d, units):
        for k, v in d.items():
            if isinstance(v, dict) and k != "units":
                yield from numbers(v, units.get(k, {}))
            elif isinstance(v, (int, float)) and not isinstance(v, bool):
                yield k, units.get(k)

    missing = [k for k, u in numbers(rep, rep["units"]) if not u]
    assert missing == []
    assert rep["units"]["max_drift"] == "mm" and rep["length_unit"] == "mm"
    assert rep["max_drift_angle_deg"] == rep["max_drift_angle"]
    assert rep["units"]["push_time_s"] == "s"


def test_a_part_corner_in_the_fixture_s_inside_corner_gets_no_diagonal_normal():
    """Fig. 11, twist (-143.2, 1402.3, -1) (COR (1402, 143) cw; U, footprint I): the parts'
    support friction puts a net force along the pusher's x that the frictionless wall and
    floor cannot balance, so quasi-statically the assembly slides off the wall (about 23
    units over the push). With the L fixture cut along an internal diagonal ending at the
    inside corner, the holder's corner there got contact normals along that diagonal, which
    pulled it onto the wall, and the push was reported held (drift 0.14). The fixture's
    pieces now overlap instead (:func:`convex_pieces`): it breaks, drift about 22."""
    from stable_transport.scenario import load_scenario

    root = Path(__file__).resolve().parents[1]
    sc = load_scenario(root / "scenarios" / "paper_fig11.yaml")
    tw = np.array([-143.19897, 1402.27584, -1.0])
    assert classify(sc.assembly, tw[None]).tolist() == ["U"]  # (footprint model: I)
    out, _ = sim.check_push(sc.assembly, tw, units=sc.units)
    assert not out.assembled
    assert out.max_drift > out.drift_threshold
