"""The command line, in-process through ``main`` and as ``python -m stable_transport``."""

from __future__ import annotations

import csv
import importlib
import json
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from scenario_texts import BLOCK_ON_FENCE

from stable_transport.cli import main
from stable_transport.errors import PlanningFailed, SolverError

ROOT = Path(__file__).resolve().parents[1]
BLOCK = str(ROOT / "scenarios" / "block_friction.yaml")

GOOD = BLOCK_ON_FENCE


def _write(tmp_path: Path, text: str, name: str = "s.yaml") -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def _classify_json(capsys, *argv) -> dict:
    rc, out, err = _run(capsys, "classify", BLOCK, *argv, "--json")
    assert rc == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


# --- classify ---------------------------------------------------------------------------------

def test_translation_into_the_fence_is_p_and_away_is_i(capsys):
    into = _classify_json(capsys, "--translate", "90")
    away = _classify_json(capsys, "--translate", "-90")
    assert into["label"] == "P" and away["label"] == "I"
    np.testing.assert_allclose(into["twist"], [0, 1, 0], atol=1e-12)  # degrees -> radians
    np.testing.assert_allclose(away["twist"], [0, -1, 0], atol=1e-12)
    assert into["sense"] == "translation" and into["cor"] is None
    assert into["margin"] > 0 and away["margin"] < 0
    assert into["method"] == "facets" and into["solver_status"] == "ok"


def test_plain_output_is_the_label(capsys):
    assert _run(capsys, "classify", BLOCK, "--translate", "90") == (0, "P\n", "")
    assert _run(capsys, "classify", BLOCK, "--twist", "0", "-2", "0") == (0, "I\n", "")


def test_cor_and_twist_forms_agree(capsys):
    by_cor = _classify_json(capsys, "--cor", "1000", "0", "--sense", "cw")
    assert by_cor["label"] == "P" and by_cor["sense"] == "cw"
    np.testing.assert_allclose(by_cor["twist"], [0, 1000, -1])  # (w cy, -w cx, w)
    np.testing.assert_allclose(by_cor["cor"], [1000, 0])
    by_twist = _classify_json(capsys, "--twist", "0", "1000", "-1")
    assert by_twist["label"] == by_cor["label"]
    assert by_twist["margin"] == pytest.approx(by_cor["margin"])


def test_lp_method_agrees_with_facets(capsys):
    for args in (["--translate", "90"], ["--translate", "-90"],
                 ["--cor", "1000", "0", "--sense", "cw"],
                 ["--cor", "200", "300", "--sense", "ccw"]):
        a = _classify_json(capsys, *args)
        b = _classify_json(capsys, *args, "--method", "lp")
        assert a["label"] == b["label"], args
        assert b["method"] == "lp"


@pytest.mark.parametrize("argv", [
    ["classify", BLOCK, "--cor", "1", "2"],                       # --cor needs --sense
    ["classify", BLOCK, "--translate", "90", "--sense", "cw"],    # --sense only with --cor
    ["classify", BLOCK],                                          # no motion
    ["classify", BLOCK, "--translate", "90", "--twist", "1", "0", "0"],
    ["classify", BLOCK, "--twist", "0", "0", "0"],
    ["classify", BLOCK, "--translate", "nan"],
    ["classify", BLOCK, "--translate", "90", "--method", "magic"],
    ["map", BLOCK],                                               # --out is required
    ["map", BLOCK, "--out", "x", "--region", "0", "0", "-1", "1"],
    ["map", BLOCK, "--out", "x", "--resolution", "0"],
])
def test_usage_errors_exit_2(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err  # issue 12: one line naming the command, not a usage block
    assert len(err.strip().splitlines()) == 1 and err.startswith("stable-transport")
    assert "usage:" not in err and "Traceback" not in err


# --- bad input: one line, exit 2 ----------------------------------------------------------------

BAD = {
    "typo": (GOOD.replace("mu_support", "mu_suport"), "mu_suport"),
    "negative mass": (GOOD.replace("mass: 1.0", "mass: -1.0"), "parts[0].mass"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_in_process(case, tmp_path, capsys):
    text, key = BAD[case]
    path = _write(tmp_path, text)
    rc, out, err = _run(capsys, "classify", path, "--translate", "90")
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert path in err and key in err


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_scenario_subprocess(case, tmp_path):
    text, key = BAD[case]
    path = _write(tmp_path, text)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    r = subprocess.run([sys.executable, "-m", "stable_transport", "classify", path,
                        "--translate", "90"], capture_output=True, text=True, env=env,
                       cwd=tmp_path, timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert path in r.stderr and key in r.stderr


def test_missing_scenario_file(tmp_path, capsys):
    missing = str(tmp_path / "nope.yaml")
    rc, _, err = _run(capsys, "map", missing, "--out", str(tmp_path / "o"))
    assert rc == 2 and missing in err and len(err.strip().splitlines()) == 1


def test_good_tmp_scenario_classifies(tmp_path, capsys):
    path = _write(tmp_path, GOOD)
    assert _run(capsys, "classify", path, "--translate", "90")[:2] == (0, "P\n")


def test_solver_error_is_one_line_exit_1(monkeypatch, capsys):
    mod = importlib.import_module("stable_transport.labels")

    def broken(*a, **k):
        raise SolverError("linear program not solved", solver="HiGHS", status="kError")

    monkeypatch.setattr(mod, "analyze", broken)
    rc, out, err = _run(capsys, "classify", BLOCK, "--translate", "90")
    assert rc == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and "HiGHS" in err


# --- map ----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def mapped(tmp_path_factory):
    out = tmp_path_factory.mktemp("map")
    import io
    from contextlib import redirect_stdout

    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = main(["map", BLOCK, "--out", str(out), "--region", "-600", "-500", "1000", "600",
                   "--resolution", "50", "--length-scale", "150"])
    return rc, buf.getvalue(), out


def test_map_writes_csv_and_figures(mapped):
    rc, text, out = mapped
    assert rc == 0
    for name in ("cor_map.png", "sphere.png"):
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    with open(out / "map.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["cor_x", "cor_y", "sense", "label", "margin"]
    body = rows[1:]
    assert {r[2] for r in body} == {"cw", "ccw"}
    assert {r[3] for r in body} <= {"P", "U", "I"} and "P" in {r[3] for r in body}
    x = np.array([float(r[0]) for r in body])
    y = np.array([float(r[1]) for r in body])
    assert x.min() > -600 and x.max() < 1000 and y.min() > -500 and y.max() < 600
    # the summary paragraph: counts per sense that add up to the CSV rows, the arc, the time
    assert len(text.strip().splitlines()) == 1
    counts = [int(v) for v in __import__("re").findall(r"\b[PUI] (\d+)", text)]
    assert len(counts) == 6 and sum(counts) == len(body)
    assert "63.4 to 116.6 deg" in text and "l = 150" in text and " s;" in text


def test_map_rows_agree_with_classify(mapped, capsys):
    """Cross-check two commands: a few CSV rows, re-labelled one at a time by classify."""
    _, _, out = mapped
    with open(out / "map.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    picks = [next(r for r in rows if r["label"] == lab) for lab in ("P", "U", "I")]
    for r in picks:
        got = _classify_json(capsys, "--cor", r["cor_x"], r["cor_y"], "--sense", r["sense"])
        assert got["label"] == r["label"]
        assert got["margin"] == pytest.approx(float(r["margin"]))


def test_map_is_deterministic(mapped, tmp_path, capsys):
    _, _, out = mapped
    rc, _, _ = _run(capsys, "map", BLOCK, "--out", str(tmp_path), "--region", "-600", "-500",
                    "1000", "600", "--resolution", "50", "--length-scale", "150")
    assert rc == 0
    for name in ("map.csv", "cor_map.png", "sphere.png"):
        assert (tmp_path / name).read_bytes() == (out / name).read_bytes(), name


def test_map_reads_the_scenario_map_section(tmp_path, capsys):
    text = GOOD + "map:\n  region: [[-300, -300], [700, 400]]\n  resolution: 60\n"
    path = _write(tmp_path, text)
    rc, out, err = _run(capsys, "map", path, "--out", str(tmp_path / "o"))
    assert rc == 0, err
    assert "x -300..700, y -300..400 mm" in out
    bad = _write(tmp_path, GOOD + "map:\n  resolution: -5\n", "bad.yaml")
    rc, out, err = _run(capsys, "map", bad, "--out", str(tmp_path / "o2"))
    assert rc == 2 and "map.resolution" in err


# --- plan and simulate: lazily imported ---------------------------------------------------------

def _fake_module(monkeypatch, name: str, func: str, impl):
    mod = types.ModuleType(name)
    setattr(mod, func, impl)
    monkeypatch.setitem(sys.modules, name, mod)
    if name == "stable_transport.planners.report":
        import stable_transport.planners as planners

        monkeypatch.setattr(planners, "report", mod, raising=False)


def test_plan_passes_its_arguments(monkeypatch, capsys):
    seen = {}

    def run(args):
        seen.update(vars(args))
        return 0

    _fake_module(monkeypatch, "stable_transport.planners.report", "run_plan_cli", run)
    rc, _, _ = _run(capsys, "plan", BLOCK, "--out", "o", "--planner", "rrt",
                    "--time-limit", "2.5", "--seed", "7")
    assert rc == 0
    assert seen["scenario"] == BLOCK and seen["out"] == "o" and seen["planner"] == "rrt"
    assert seen["time_limit"] == 2.5 and seen["seed"] == 7


def test_plan_failure_exits_1(monkeypatch, capsys):
    def run(args):
        raise PlanningFailed("no path within 2 s", status="TIMEOUT")

    _fake_module(monkeypatch, "stable_transport.planners.report", "run_plan_cli", run)
    rc, _, err = _run(capsys, "plan", BLOCK, "--out", "o")
    assert rc == 1 and "no path" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("module", ["stable_transport.planners.report",
                                    "stable_transport.planners.plan"])
def test_missing_command_module_exits_2(monkeypatch, capsys, module):
    """The plan command's module, or the planner it imports, missing: one line naming it."""
    monkeypatch.delitem(sys.modules, "stable_transport.planners.report", raising=False)
    monkeypatch.setitem(sys.modules, module, None)  # makes the import fail
    rc, _, err = _run(capsys, "plan", BLOCK, "--out", "o")
    assert rc == 2 and module in err and len(err.strip().splitlines()) == 1


def test_simulate_gets_radians(monkeypatch, capsys):
    seen = {}

    def run(args):
        seen.update(vars(args))
        return 0

    _fake_module(monkeypatch, "stable_transport.simulation", "run_simulate_cli", run)
    rc, _, _ = _run(capsys, "simulate", BLOCK, "--translate", "90", "--duration", "1.5",
                    "--json")
    assert rc == 0
    assert seen["translate"] == 90.0 and seen["duration"] == 1.5 and seen["json"]
    np.testing.assert_allclose(seen["twist_value"], [0, 1, 0], atol=1e-12)
    assert seen["trajectory"] is None and seen["out"] is None
    rc, _, _ = _run(capsys, "simulate", BLOCK, "--trajectory", "t.csv", "--out", "d")
    assert rc == 0 and seen["trajectory"] == "t.csv" and seen["twist_value"] is None
    assert main(["simulate", BLOCK, "--cor", "0", "0", "--sense", "ccw"]) == 0
    np.testing.assert_allclose(seen["twist_value"], [0, 0, 1])
