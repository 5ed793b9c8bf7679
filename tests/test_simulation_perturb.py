"""Perturbation robustness (Section VIII, Fig. 15; issue 18): seeded admissible perturbations,
the three outcomes on cases whose answer is known, determinism, and the Dask path."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from scenario_texts import FENCE_BLOCK

from stable_transport import se2
from stable_transport import simulation as sim
from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher
from stable_transport.simulation.perturb import (
    MotionSpec,
    perturbation_study,
    sample_perturbations,
)
from stable_transport.twist import translation_twist

UNITS = {"length": "mm", "mass": "kg"}
CFG = sim.SimConfig(settle_time=0.05, ramp_time=0.1, travel_ratio=0.5)


def fence() -> Assembly:
    """A 40 x 40 mm block against a straight fence along x = 0 (normal +x), mu 0.5."""
    block = Part("block", [(0, -20), (40, -20), (40, 20), (0, 20)], 0.1, 0.5)
    pusher = Pusher([(-10, -50), (0, -50), (0, 50), (-10, 50)])
    return Assembly((block,), pusher, [Contact(0, PUSHER, (0, -20), (1, 0), 0.5),
                                       Contact(0, PUSHER, (0, 20), (1, 0), 0.5)])


def corner() -> Assembly:
    """The same block in a corner: fence along x = 0 and a wall along y = -20."""
    block = Part("block", [(0, -20), (40, -20), (40, 20), (0, 20)], 0.1, 0.5)
    pusher = Pusher([(-10, -30), (60, -30), (60, -20), (0, -20), (0, 50), (-10, 50)])
    return Assembly((block,), pusher, [Contact(0, PUSHER, (0, -20), (1, 0), 0.5),
                                       Contact(0, PUSHER, (0, 20), (1, 0), 0.5),
                                       Contact(0, PUSHER, (0, -20), (0, 1), 0.5),
                                       Contact(0, PUSHER, (40, -20), (0, 1), 0.5)])


def test_perturbations_are_seeded_inside_the_size_and_never_overlap():
    from stable_transport.examples import block_stack

    a = block_stack(2, mu=0.3)
    q = sample_perturbations(a, 40, 10.0, math.radians(2.0), seed=3)
    assert q.shape == (40, 2, 3)
    assert np.array_equal(q, sample_perturbations(a, 40, 10.0, math.radians(2.0), seed=3))
    assert not np.array_equal(q, sample_perturbations(a, 40, 10.0, math.radians(2.0), seed=4))
    assert np.abs(q[..., 2]).max() <= math.radians(2.0)
    pusher = shapely.Polygon(a.pusher.polygon)
    for k in range(len(q)):
        polys = []
        for i, p in enumerate(a.parts):
            cm = np.asarray(p.cm)
            moved = se2.apply(q[k, i], np.asarray([cm]))[0]  # the CM's shift is the displacement
            assert np.linalg.norm(moved - cm) <= 10.0 + 1e-9
            polys.append(shapely.Polygon(se2.apply(q[k, i], np.asarray(p.polygon))))
        assert polys[0].intersection(pusher).area < 1e-6
        assert polys[1].intersection(pusher).area < 1e-6
        assert polys[0].intersection(polys[1]).area < 1e-6


def test_a_corner_push_returns_a_fence_push_keeps_the_sideways_offset_a_pull_breaks():
    """Analytic: pushed into a corner (translation at 45 deg, into both walls) the block goes
    back to its nominal place; pushed straight at a flat fence (no tangential force) it keeps
    its sideways offset (displaced, final deviation = the start's |dy| when not rotated); pulled
    away it is left behind (broken)."""
    spec = MotionSpec(twist=tuple(translation_twist(math.radians(45.0))[0]))
    st = perturbation_study(corner(), UNITS, spec, 3, 3.0, 0.0, seed=1, config=CFG, workers=0)
    assert [r["outcome"] for r in st.rows] == ["returned"] * 3
    assert all(r["settling_distance"] is not None for r in st.rows)

    spec = MotionSpec(twist=tuple(translation_twist(0.0)[0]))
    st = perturbation_study(fence(), UNITS, spec, 3, 3.0, 0.0, seed=1, config=CFG, workers=0)
    assert [r["outcome"] for r in st.rows] == ["displaced"] * 3
    for q, r in zip(st.starts, st.rows, strict=True):
        assert r["final_deviation"] == pytest.approx(abs(q[0, 1]), abs=0.05)
        assert r["settling_distance"] <= abs(q[0, 0]) + 1.0  # once the gap has closed

    spec = MotionSpec(twist=tuple(translation_twist(math.pi)[0]))
    st = perturbation_study(fence(), UNITS, spec, 2, 3.0, math.radians(2.0), seed=1,
                            config=CFG, workers=0)
    assert [r["outcome"] for r in st.rows] == ["broken"] * 2
    assert st.summary()["broken_fraction"] == 1.0


def test_simulate_perturb_cli_is_deterministic_and_names_units(tmp_path, capsys):
    from stable_transport.cli import main

    scen = tmp_path / "fence.yaml"
    scen.write_text(FENCE_BLOCK)
    argv = ["simulate", str(scen), "--translate", "0", "--duration", "0.6", "--perturb", "2",
            "--perturb-size", "2", "3", "--seed", "5", "--workers", "0", "--json"]
    outs = []
    for k in range(2):
        assert main([*argv, "--out", str(tmp_path / f"o{k}")]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    a, b = ((tmp_path / f"o{k}" / "perturb.csv").read_bytes() for k in range(2))
    assert a == b
    assert (tmp_path / "o0" / "perturb.png").stat().st_size > 1000
    p = outs[0]["perturbation"]
    assert p["perturbations"] == 2 and p["perturb_angle_deg"] == pytest.approx(3.0)
    assert sum(p[f"{k}_count"] for k in ("returned", "displaced", "broken")) == 2
    assert outs[0]["units"]["perturbation"]["perturb_length"] == "mm"
    assert main(["simulate", str(scen), "--translate", "0", "--perturb", "0"]) == 2
    assert "--perturb" in capsys.readouterr().err


def test_dask_run_gives_the_rows_of_the_in_process_run():
    spec = MotionSpec(twist=tuple(translation_twist(0.0)[0]), duration=0.4)
    cfg = replace(CFG, settle_time=0.02)
    here = perturbation_study(fence(), UNITS, spec, 3, 3.0, math.radians(3.0), seed=2,
                              config=cfg, workers=0)
    there = perturbation_study(fence(), UNITS, spec, 3, 3.0, math.radians(3.0), seed=2,
                               config=cfg, workers=2)
    assert there.workers == 2 and here.workers == 0
    assert there.rows == here.rows


def test_twist_robustness_reports_fractions_per_twist():
    """The certificate / map figure: per twist, fractions from the same seeded starts; a push
    into the corner returns, a pull away breaks (as in the single studies above)."""
    from stable_transport.simulation.perturb import twist_robustness

    tw = translation_twist(np.radians([45.0, 225.0]))
    cfg = replace(CFG, travel_ratio=0.4)
    fr = twist_robustness(corner(), UNITS, tw, 2, length=3.0, angle=0.0, seed=1, config=cfg,
                          workers=0)
    np.testing.assert_array_equal(fr, [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
