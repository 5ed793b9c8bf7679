"""Planned versus executed (issue 19): ``simulate --trajectory T --out DIR`` writes the executed
pusher and part poses as trajectory CSVs that ``export`` turns into TUM files; their absolute
pose error against the plan, computed here and (when evo is installed) by ``evo_ape``."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from stable_transport import se2
from stable_transport.cli import main
from stable_transport.labels import classify, margin
from stable_transport.scenario import load_scenario
from stable_transport.simulation.executed import se2_log
from stable_transport.trajectory import Trajectory, read_trajectory
from stable_transport.twist import translation_twist

ROOT = Path(__file__).resolve().parents[1]
_BESIDE = Path(sys.executable).parent / "evo_ape"
EVO_APE = shutil.which("evo_ape") or (str(_BESIDE) if _BESIDE.is_file() else None)
"""evo's APE tool (``pip install evo``; not a test extra: it pulls pandas and seaborn)."""


def _read_tum(path: Path) -> np.ndarray:
    rows = [line.split() for line in path.read_text().splitlines() if not line.startswith("#")]
    return np.array(rows, dtype=float)


def _ape(ref: np.ndarray, est: np.ndarray) -> np.ndarray:
    """Translation errors (m) of rows with equal stamps (no alignment: same frame)."""
    common, i, j = np.intersect1d(ref[:, 0], est[:, 0], return_indices=True)
    assert len(common) == len(ref)
    return np.linalg.norm(ref[i, 1:4] - est[j, 1:4], axis=1)


def test_se2_log_inverts_exp():
    rng = np.random.default_rng(0)
    xi = rng.normal(size=(50, 3)) * [3.0, 3.0, 1.0]
    np.testing.assert_allclose(se2_log(se2.exp(xi, 1.0)), xi, atol=1e-10)


@pytest.fixture
def replayed(tmp_path):
    """A two-segment plan of the friction_open_floor fixture (translations at 45 and 20 deg,
    both P), its scenario with the goal at the plan's end, replayed with --out."""
    text = (ROOT / "scenarios" / "friction_open_floor.yaml").read_text()
    sc = load_scenario(ROOT / "scenarios" / "friction_open_floor.yaml")
    tw = translation_twist(np.radians([45.0, 20.0])) * 2.0  # 2 cm/s
    assert classify(sc.assembly, tw).tolist() == ["P", "P"]
    traj = Trajectory(start=np.array([17.0, 17.0, 0.0]), twists=tw, durations=[3.0, 2.0],
                      labels=["P", "P"], margins=margin(sc.assembly, tw), dt=0.1)
    end = traj.end
    text = text.replace("goal: [150, 100, 90]",
                        f"goal: [{end[0]:.10g}, {end[1]:.10g}, {math.degrees(end[2]):.10g}]")
    scen = tmp_path / "fixture.yaml"
    scen.write_text(text)
    sc = load_scenario(scen)
    plan = traj.write_csv(tmp_path / "plan.csv", assembly=sc.assembly, units=sc.units)
    out = tmp_path / "sim"
    assert main(["simulate", str(scen), "--trajectory", str(plan), "--out", str(out)]) == 0
    return scen, sc, plan, out


def test_executed_trajectories_export_to_tum_and_match_the_plan(replayed, tmp_path):
    scen, sc, plan, out = replayed
    names = ["executed_pusher.csv", "executed_part0.csv", "executed_part1.csv"]
    assert all((out / n).is_file() for n in names)
    planned = read_trajectory(plan, assembly=sc.assembly, units=sc.units)
    tums = {}
    for src in [plan, *(out / n for n in names)]:
        ex = read_trajectory(src, assembly=sc.assembly, units=sc.units)  # the one reader
        np.testing.assert_allclose(ex.times, planned.times, atol=1e-9)  # the plan's rows
        dest = tmp_path / (src.stem + ".tum")
        assert main(["export", str(src), "--scenario", str(scen), "--format", "tum",
                     "--out", str(dest)]) == 0
        tums[src.stem] = _read_tum(dest)
    ref = tums["plan"]
    assert _ape(ref, tums["executed_pusher"]).max() < 1e-9  # the pusher follows the plan
    for k in (0, 1):
        err = _ape(ref, tums[f"executed_part{k}"])
        # the run held: every part's frame within the drift threshold (2 % of 16.97 cm)
        assert 0 < err.max() < 0.02 * 0.1697
    # the same errors from the simulator's own record: the part's pose in the pusher frame
    rel = np.loadtxt(out / "poses.csv", delimiter=",", skiprows=1)
    head = (out / "poses.csv").read_text().splitlines()[0].split(",")
    rx, ry = rel[:, head.index(f"{sc.assembly.parts[0].name}_rel_x")], \
        rel[:, head.index(f"{sc.assembly.parts[0].name}_rel_y")]
    recorded = 0.01 * np.hypot(rx, ry)  # cm -> m
    assert _ape(ref, tums["executed_part0"]).max() == pytest.approx(recorded.max(), rel=0.2)


@pytest.mark.skipif(EVO_APE is None, reason="evo is not installed (pip install evo)")
def test_evo_ape_agrees_with_our_ape(replayed, tmp_path):
    scen, sc, plan, out = replayed
    files = {}
    for src in (plan, out / "executed_part0.csv"):
        files[src.stem] = tmp_path / (src.stem + ".tum")
        assert main(["export", str(src), "--scenario", str(scen), "--format", "tum",
                     "--out", str(files[src.stem])]) == 0
    res = tmp_path / "ape.zip"
    subprocess.run([EVO_APE, "tum", str(files["plan"]), str(files["executed_part0"]),
                    "--pose_relation", "trans_part", "--t_max_diff", "1e-6", "--no_warnings",
                    "--save_results", str(res)], capture_output=True, text=True, check=True)
    with zipfile.ZipFile(res) as z:
        got = json.loads(z.read("stats.json"))  # evo prints 6 decimals; its file has all
    ours = _ape(_read_tum(files["plan"]), _read_tum(files["executed_part0"]))
    assert got["max"] == pytest.approx(ours.max(), rel=1e-6)
    assert got["rmse"] == pytest.approx(float(np.sqrt(np.mean(ours ** 2))), rel=1e-6)
