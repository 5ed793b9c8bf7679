"""The perturbation figure on the map (``map --perturb``) and on the planner's certificate
(``plan --perturb``), issue 18 item 4: which P CORs are chosen, the end-to-end commands, their
CSV / JSON, determinism and bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from stable_transport.cli import main

ROOT = Path(__file__).resolve().parents[1]

CORNER = """\
name: block in a frictionless corner
units: {length: mm, mass: kg}
gravity: 9810
pusher:
  polygon: [[-10, -30], [60, -30], [60, -20], [0, -20], [0, 50], [-10, 50]]
parts:
  - name: block
    polygon: [[0, -20], [40, -20], [40, 20], [0, 20]]
    mass: 0.1
    mu_support: 0.5
contact_mu: 0.0
contacts: auto
map:
  region: [[-200, -200], [200, 200]]
  resolution: 50
"""
"""One 40 x 40 mm block in a frictionless L-shaped corner of the pusher: rotations about CORs
below-right (cw) and above-left (ccw) press it into both walls (P), the quickest case of the
simulation (one part)."""


def test_spread_points_is_deterministic_distinct_and_even():
    from stable_transport.simulation.perturb import spread_points

    line = np.column_stack([np.arange(100.0), np.zeros(100)])
    idx = spread_points(line, 3)
    assert np.array_equal(idx, spread_points(line, 3))
    assert len(set(idx.tolist())) == 3 and np.all(np.diff(idx) > 0)
    # each chosen point stands for a third of the line: near 1/6, 1/2, 5/6 of it
    assert np.all(np.abs(idx - np.array([16.5, 49.5, 82.5])) <= 2)
    assert np.array_equal(spread_points(line[:2], 5), [0, 1])
    assert len(spread_points(line, 0)) == 0
    rng = np.random.default_rng(0)
    pts = rng.random((300, 2))
    sel = spread_points(pts, 8)
    assert len(set(sel.tolist())) == 8
    # evenly spread: no point of the set is far from a chosen one (a 8-point cover of the unit
    # square has covering radius >= 0.2; a clumped choice would leave ~1)
    d = np.linalg.norm(pts[:, None] - pts[sel][None], axis=-1).min(axis=1)
    assert d.max() < 0.45


def test_spread_p_cors_takes_only_p_cors_of_both_senses(tmp_path):
    from stable_transport.scenario import load_scenario
    from stable_transport.simulation.perturb import spread_p_cors
    from stable_transport.twist_map import cor_map

    path = tmp_path / "corner.yaml"
    path.write_text(CORNER)
    sc = load_scenario(path)
    m = cor_map(sc.assembly, region=sc.map.region, resolution=sc.map.resolution)
    for k in (1, 2, 5, 8):
        idx = spread_p_cors(m, k)
        assert len(idx) == k and len(set(idx.tolist())) == k
        assert set(m.label[idx].tolist()) == {"P"}
        assert np.array_equal(idx, spread_p_cors(m, k))
        if k >= 2:
            assert set(m.sense[idx].tolist()) == {-1, 1}
            assert abs(int((m.sense[idx] == 1).sum()) - int((m.sense[idx] == -1).sum())) <= 1
    n_p = int(len(np.unique(m.cell_sample[m.cell_label == "P"])))
    assert len(spread_p_cors(m, 10 * n_p)) == n_p  # no more than there are


def test_distinct_twists_merges_faster_copies():
    from stable_transport.simulation.perturb import distinct_twists

    tw, owner = distinct_twists([[1, 0, 0], [2, 0, 0], [0, 1, 0.1], [1, 0, 0]])
    np.testing.assert_array_equal(tw, [[1, 0, 0], [0, 1, 0.1]])
    np.testing.assert_array_equal(owner, [0, 0, 1, 0])
    assert distinct_twists(np.zeros((0, 3)))[0].shape == (0, 3)


def _map(tmp_path, out, *extra):
    path = tmp_path / "corner.yaml"
    path.write_text(CORNER)
    return main(["map", str(path), "--out", str(tmp_path / out), *extra])


def test_map_perturb_end_to_end_is_deterministic(tmp_path, capsys):
    """Two P CORs x 2 perturbations (4 one-part runs): the layer's CSV, the JSON with units,
    the figure; every chosen COR is P in map.csv; a frictionless corner pressed into both walls
    puts the block back at its nominal place (returned, the analytic answer); the same seed
    gives the same bytes, a map without --perturb drops the stale perturb_map.csv."""
    args = ["--perturb", "2", "--perturb-cors", "2", "--seed", "3", "--workers", "0", "--json"]
    assert _map(tmp_path, "a", *args) == 0
    got = json.loads(capsys.readouterr().out)
    assert _map(tmp_path, "b", *args) == 0
    capsys.readouterr()
    a, b = (tmp_path / d / "perturb_map.csv" for d in "ab")
    assert a.read_bytes() == b.read_bytes()
    with open(a, newline="") as fh:
        rows = list(csv.DictReader(fh))
    from stable_transport.simulation.perturb import MAP_CSV_COLUMNS

    assert tuple(rows[0]) == MAP_CSV_COLUMNS and len(rows) == 2
    assert {r["sense"] for r in rows} == {"cw", "ccw"}
    with open(tmp_path / "a" / "map.csv", newline="") as fh:
        labels = {(r["cor_x"], r["cor_y"], r["sense"]): r["label"] for r in csv.DictReader(fh)}
    for r in rows:
        assert labels[(r["cor_x"], r["cor_y"], r["sense"])] == "P"
        assert r["nominal"] == "returned"  # unperturbed: it stays where it is
        assert main(["classify", str(tmp_path / "corner.yaml"), "--cor", r["cor_x"], r["cor_y"],
                     "--sense", r["sense"], "--json"]) == 0
        unique = json.loads(capsys.readouterr().out)["unique"]
        assert r["unique"] == {True: "true", False: "false", None: ""}[unique]
        assert r["runs"] == "2" and r["returned"] == "2" and r["broken"] == "0"
        assert float(r["returned_fraction"]) == 1.0 and float(r["assembled_fraction"]) == 1.0
        assert r["seed"] == "3" and float(r["perturb_angle_deg"]) == 2.0
        assert 0 < float(r["settling_distance_median"]) <= float(r["settling_distance_max"])
    p = got["perturbation"]
    assert p["cors"] == 2 and p["runs"] == 4 and p["returned_fraction"] == 1.0
    assert p["workers"] == 0 and p["seed"] == 3 and len(p["per_cor"]) == 2
    units = got["units"]["perturbation"]
    assert units["perturb_length"] == "mm" and units["per_cor"]["cor_x"] == "mm"
    for key in p:
        assert key in units
    for key in p["per_cor"][0]:
        assert key in units["per_cor"]
    assert str(tmp_path / "a" / "perturb_map.csv") in got["files"]
    png = (tmp_path / "a" / "cor_map.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert _map(tmp_path, "a") == 0
    text = capsys.readouterr().out
    assert not (tmp_path / "a" / "perturb_map.csv").exists() and "Perturbation" not in text


@pytest.mark.parametrize("extra, word", [
    (["--perturb", "0"], "--perturb"),
    (["--perturb", "-3"], "--perturb"),
    (["--perturb", "2", "--perturb-size", "-1", "2"], "--perturb-size"),
    (["--perturb", "2", "--perturb-size", "1", "-2"], "--perturb-size"),
    (["--perturb", "2", "--perturb-size", "0", "0"], "--perturb-size"),
    (["--perturb", "2", "--perturb-cors", "0"], "--perturb-cors"),
    (["--perturb", "2", "--workers", "-1"], "--workers"),
    (["--perturb-size", "1", "2"], "--perturb-size"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
    (["--perturb", "two"], "--perturb"),
])
def test_map_perturb_bad_input_is_one_line_exit_2(tmp_path, capsys, extra, word):
    try:
        rc = _map(tmp_path, "o", *extra)
    except SystemExit as exc:  # argparse's own refusal (not a whole number)
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and word in err and "Traceback" not in err
    assert not (tmp_path / "o" / "map.csv").exists()  # refused before any work


def test_plan_perturb_reports_fractions_with_units_after_the_timed_part(capsys):
    """The straight push of a block on a flat frictionless fence (closed form, no search):
    one distinct twist; the fence cannot push a sideways offset back, nor let the block go
    (nothing pulls it away), so no run breaks. Keys and units of plan --json."""
    scen = str(ROOT / "scenarios" / "block_frictionless.yaml")
    assert main(["plan", scen, "--json", "--perturb", "2", "--perturb-size", "4", "1"]) == 0
    got = json.loads(capsys.readouterr().out)
    p, units = got["perturbation"], got["units"]["perturbation"]
    assert p["twists"] == 1 and p["perturbations_per_twist"] == 2 and p["runs"] == 2
    assert p["perturb_length"] == 4.0 and p["perturb_angle_deg"] == pytest.approx(1.0)
    assert p["broken_fraction"] == 0.0 and p["assembled_fraction"] == 1.0
    assert p["returned_fraction"] + p["displaced_fraction"] == 1.0
    assert p["worst_assembled_fraction"] == 1.0 and p["after_timed_part"] is True
    assert p["per_twist"][0]["segments"] == got["segments"] == 1
    assert p["per_twist"][0]["planned_time"] == pytest.approx(got["duration"])
    for key in p:
        if key != "after_timed_part":
            assert key in units
    assert units["perturb_length"] == "mm" and units["per_twist"]["planned_time"] == "s"
    assert main(["plan", scen]) == 0
    assert "perturbation" not in capsys.readouterr().out
    assert main(["plan", scen, "--perturb", "0"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--perturb" in err
    assert main(["plan", scen, "--perturb", "1", "--perturb-size", "-2", "1"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--perturb-size" in err


def test_map_layer_rows_are_the_same_in_process_and_on_dask(tmp_path):
    """The layer's numbers do not depend on the engine choice (this process, an embedded Dask
    cluster, or ``map --scheduler`` on an existing one): the same seed, the same
    perturb_map.csv bytes."""
    from stable_transport.scenario import load_scenario
    from stable_transport.simulation.perturb import map_robustness, write_perturb_map_csv
    from stable_transport.twist_map import cor_map

    path = tmp_path / "corner.yaml"
    path.write_text(CORNER)
    sc = load_scenario(path)
    m = cor_map(sc.assembly, region=sc.map.region, resolution=sc.map.resolution)
    here = map_robustness(sc.assembly, sc.units, m, 1, 2, seed=4, workers=0)
    there = map_robustness(sc.assembly, sc.units, m, 1, 2, seed=4, workers=2)
    assert here.workers == 0 and there.workers == 2
    write_perturb_map_csv(here, tmp_path / "here.csv")
    write_perturb_map_csv(there, tmp_path / "there.csv")
    assert (tmp_path / "here.csv").read_bytes() == (tmp_path / "there.csv").read_bytes()
    # and through the command line on an existing scheduler (map --scheduler)
    import logging

    # a LocalCluster with Dask's defaults leaves MALLOC_TRIM_THRESHOLD_=65536 in this process's
    # environment (its nannies' pre-spawn setting), which later embedded clusters' workers
    # would inherit (tests/test_sweep_cluster.py checks they have none): put back after
    import os

    import distributed

    before = os.environ.get("MALLOC_TRIM_THRESHOLD_")
    try:
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                      dashboard_address=":0",
                                      silence_logs=logging.CRITICAL) as c:
            assert _map(tmp_path, "s", "--perturb", "1", "--perturb-cors", "2", "--seed", "4",
                        "--scheduler", c.scheduler_address) == 0
    finally:
        if before is None:
            os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)
        else:
            os.environ["MALLOC_TRIM_THRESHOLD_"] = before
    assert (tmp_path / "s" / "perturb_map.csv").read_bytes() == \
        (tmp_path / "here.csv").read_bytes()


def test_map_json_without_perturb_names_every_unit(tmp_path, capsys):
    """``map --json``: one object whose counts add up to map.csv's rows, no layer, and a unit
    for every number."""
    assert _map(tmp_path, "j", "--json") == 0
    got = json.loads(capsys.readouterr().out)
    assert got["perturbation"] is None
    with open(tmp_path / "j" / "map.csv", newline="") as fh:
        n = len(list(csv.DictReader(fh)))
    assert got["cors_tested"] == n == sum(sum(c.values()) for c in got["counts"].values())
    assert got["files"] == [str(tmp_path / "j" / f) for f in ("map.csv", "cor_map.png",
                                                               "sphere.png")]
    for key, value in got.items():
        if isinstance(value, (int, float, list, dict)) and key not in ("files", "units",
                                                                          "perturbation"):
            assert key in got["units"], key
    assert got["units"]["region"] == "mm"


def test_broken_runs_back_at_nominal_are_counted_apart():
    """A run counted broken (slip rate over the window) that ends within the return tolerance
    of nominal settled late (docs/physics.md 7c): counted in broken_back_at_nominal."""
    from stable_transport.simulation.perturb import RETURN_RATIO, _late

    size = 100.0
    tol = RETURN_RATIO * size
    rows = [{"outcome": "broken", "final_deviation": 0.5 * tol},
            {"outcome": "broken", "final_deviation": 3 * tol},
            {"outcome": "returned", "final_deviation": 0.1 * tol},
            {"outcome": "broken", "final_deviation": tol}]
    assert _late(rows, size) == 2


def test_map_perturb_without_p_cors_simulates_nothing(tmp_path, capsys):
    """A flat frictionless fence has no P rotation: the layer is empty (header-only CSV, zero
    runs, fractions null), and the command still succeeds."""
    scen = str(ROOT / "scenarios" / "block_frictionless.yaml")
    assert main(["map", scen, "--out", str(tmp_path / "o"), "--perturb", "3", "--json"]) == 0
    p = json.loads(capsys.readouterr().out)["perturbation"]
    assert p["cors"] == 0 and p["runs"] == 0 and p["returned_fraction"] is None
    from stable_transport.simulation.perturb import MAP_CSV_COLUMNS

    text = (tmp_path / "o" / "perturb_map.csv").read_text()
    assert text == ",".join(MAP_CSV_COLUMNS) + "\n"
