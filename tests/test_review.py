"""Regressions from the pre-release review (end-to-end runs of every command as a new user).

Each test names the symptom it guards against; all are fast (no planning search, no long
simulation).
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stable_transport as stp
from stable_transport import se2
from stable_transport.cli import main
from stable_transport.scenario import load_scenario
from stable_transport.trajectory import Trajectory, read_trajectory

ROOT = Path(__file__).resolve().parents[1]
SCEN = ROOT / "scenarios"


def _one_line(err: str, *needles: str) -> str:
    err = err.strip()
    assert err and "\n" not in err and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


def test_plan_animate_without_out_is_a_usage_error(capsys):
    """``plan --animate`` without ``--out`` ran and wrote nothing, silently."""
    with pytest.raises(SystemExit) as ex:
        main(["plan", str(SCEN / "open_floor.yaml"), "--animate"])
    assert ex.value.code == 2
    _one_line(capsys.readouterr().err, "--animate", "--out")


def test_dart_refuses_the_contact_floor(capsys):
    """``simulate --engine dart --floor contact`` pushed parts that felt no support friction at
    all (DART has no floor) and reported them 'stayed assembled'."""
    pytest.importorskip("dartpy")
    rc = main(["simulate", str(SCEN / "block_friction.yaml"), "--translate", "50",
               "--engine", "dart", "--floor", "contact"])
    assert rc == 2
    _one_line(capsys.readouterr().err, "--floor", "coulomb")


def test_dart_summary_names_the_engine_once(capsys):
    """The summary line read ``... (translate) [dart]: broke ... [dart, coulomb floor, ...]``."""
    pytest.importorskip("dartpy")
    rc = main(["simulate", str(SCEN / "block_friction.yaml"), "--translate", "50",
               "--engine", "dart", "--duration", "0.1"])
    assert rc == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert first.count("dart") == 1, first


def test_closed_pipe_exits_quietly(monkeypatch, capsys):
    """``stable-transport classify ... | head`` printed ``[Errno 32] Broken pipe`` (exit 1)."""

    class Closed(io.StringIO):
        def write(self, s):
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr("sys.stdout", Closed())
    rc = main(["classify", str(SCEN / "block_frictionless.yaml"), "--translate", "90"])
    assert rc == 141
    assert capsys.readouterr().err == ""


def _csv_for(scenario, labels=("P", "P")) -> str:
    traj = Trajectory(start=np.array([100.0, 50.0, 0.5]),
                      twists=np.array([[0.0, 20.0, 0.0], [0.0, 19.0, 0.0]]),
                      durations=np.array([1.0, 1.0]), labels=np.array(labels),
                      margins=np.array([0.3, 0.3]), dt=0.25)
    return traj.csv_text(assembly=scenario.assembly, units=scenario.units)


def test_foreign_trajectory_message_fits_export(tmp_path, capsys):
    """export of another scenario's CSV said '... or simulate the file's own scenario'."""
    other = load_scenario(SCEN / "block_frictionless.yaml")
    csv = tmp_path / "t.csv"
    csv.write_text(_csv_for(other))
    rc = main(["export", str(csv), "--scenario", str(SCEN / "block_friction.yaml"),
               "--format", "tum", "--out", str(tmp_path / "t.tum")])
    assert rc == 2
    err = _one_line(capsys.readouterr().err, "t.csv", "another assembly")
    assert "simulate" not in err


def test_export_names_the_line_of_the_file(tmp_path, capsys):
    """export said ``row k+2`` (one off when the CSV has its metadata line); the reader says
    ``line N``: both now name the file's own line numbers."""
    sc = load_scenario(SCEN / "block_friction.yaml")  # no planning section: no start check
    text = _csv_for(sc, labels=("P", "I"))
    csv = tmp_path / "t.csv"
    csv.write_text(text)
    rc = main(["export", str(csv), "--scenario", str(SCEN / "block_friction.yaml"),
               "--format", "tum", "--out", str(tmp_path / "t.tum")])
    assert rc == 2
    err = _one_line(capsys.readouterr().err, "labelled I")
    n = int(err.split("line ")[1].split(":")[0])
    assert text.splitlines()[n - 1].split(",")[9] == "I"
    assert read_trajectory(csv).header_line == 2


def test_one_assembly_hash_everywhere(tmp_path, capsys):
    """The CSV's metadata hash (control_set.assembly_key) and the export JSON's assembly_hash
    (scenario.content_hash, a second JSON-based sha256) were two different hashes."""
    path = SCEN / "block_friction.yaml"
    sc = load_scenario(path)
    csv = tmp_path / "t.csv"
    csv.write_text(_csv_for(sc))
    assert main(["export", str(csv), "--scenario", str(path), "--format", "json",
                 "--out", str(tmp_path / "t.json")]) == 0
    doc = json.loads((tmp_path / "t.json").read_text())
    meta = read_trajectory(csv, assembly=sc.assembly).assembly_hash
    assert doc["assembly_hash"] == sc.content_hash
    assert sc.content_hash.startswith(meta)


def test_straight_push_plan_is_deterministic_in_json_and_summary(capsys):
    """The closed-form straight push (no search) printed 'the run may differ' and
    ``"deterministic": false``; a zero-length plan said 'deterministic' in the summary but
    false in the JSON."""
    path = str(SCEN / "block_frictionless.yaml")
    assert main(["plan", path, "--seed", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["deterministic"] is True
    assert main(["plan", path, "--seed", "1"]) == 0
    assert "reproducibility: deterministic" in capsys.readouterr().out


def test_margin_colour_bar_starts_at_zero():
    """``map --margin`` drew a colour bar down to -0.3 x the largest margin for P cells, whose
    margins are all positive."""
    from stable_transport.plotting import plot_cor_map
    from stable_transport.twist_map import cor_map

    sc = load_scenario(SCEN / "paper_fig9.yaml")
    m = cor_map(sc.assembly, region=np.array([[-1500.0, -1500.0], [1500.0, 1500.0]]),
                resolution=300.0)
    fig = plot_cor_map(m, sc.assembly, margin=True)
    shaded = [im for ax in fig.axes for im in ax.get_images() if im.get_cmap().name == "margin"]
    assert shaded and all(im.norm.vmin == 0.0 for im in shaded)
    assert np.all(m.cell_margin[m.cell_label == "P"] > 0)


@settings(max_examples=50, deadline=None)
@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(-7, 7),
       st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=1, max_size=5))
def test_se2_apply_places_points_as_compose_does(x, y, th, pts):
    """One point placement (se2.apply) replaced four copies (geometry.place,
    collision.transform, simulation's _apply, animation.apply_pose)."""
    p = np.array(pts, float)
    got = se2.apply([x, y, th], p)
    want = se2.compose([x, y, th], np.column_stack([p, np.zeros(len(p))]))[:, :2]
    np.testing.assert_allclose(got, want, atol=1e-9)
    batch = se2.apply(np.array([[x, y, th], [0.0, 0.0, 0.0]]), p)
    assert batch.shape == (2, len(p), 2)
    np.testing.assert_allclose(batch[0], got)
    np.testing.assert_allclose(batch[1], p)


def test_public_api_has_the_certificate_and_uniqueness():
    """``certify`` (the plan's independent re-check) and ``uniqueness`` (classify --json's
    ``unique``) were reachable only through their modules."""
    sc = stp.load_scenario(SCEN / "paper_fig9.yaml")
    twist = stp.translation_twist(math.radians(45))
    cert = stp.certify(sc.assembly, twist)
    assert isinstance(cert, stp.Certificate) and cert.certified and cert.agree.all()
    uq = stp.uniqueness(sc.assembly, twist)
    assert isinstance(uq, stp.Uniqueness) and uq.unique.shape == (1,)


def test_no_module_switches_the_callers_matplotlib_backend():
    """planners/plotting.py called ``matplotlib.use("Agg")`` at import and four other writers
    used pyplot's global figures; every figure is now a Figure on its own Agg canvas
    (``stable_transport.plotting.new_figure``), as stable_transport/plotting.py always did."""
    offenders = [str(p.relative_to(ROOT)) for d in ("stable_transport", "planners")
                 for p in sorted((ROOT / d).rglob("*.py"))
                 if "matplotlib.use(" in p.read_text() or "import matplotlib.pyplot" in
                 p.read_text()]
    assert offenders == []


def test_benchmark_summary_reports_the_lower_bound_and_ratio():
    """Issue 8 asks the benchmark to report duration, lower bound and their ratio; the
    database had the bound but summary.csv and the printed table did not."""
    from stable_transport.planners.benchmark_db import Experiment, RunRecord
    from stable_transport.planners.benchmark_report import SUMMARY_COLUMNS, summary_rows

    runs = tuple(RunRecord("control_SST", {"solved": s, "duration": d, "lower bound": 20.0,
                                           "time": 1.0})
                 for s, d in ((True, 22.0), (True, 26.0), (False, None)))
    props = {"time": "REAL", "solved": "BOOLEAN", "duration": "REAL", "lower bound": "REAL"}
    e = Experiment(name="x", parameters={}, run_properties=props,
                   progress_properties={}, planners={"control_SST": {}}, runs=runs,
                   time_limit=1.0, run_count=3, total_time=3.0, seed=1, host="h", date="d",
                   setup="s")
    row = summary_rows([e])[0]
    assert {"lower_bound", "ratio_median"} <= set(SUMMARY_COLUMNS)
    assert row["lower_bound"] == 20.0 and row["ratio_median"] == pytest.approx(1.2)
