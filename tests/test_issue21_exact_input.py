"""Issue 21: labels are exact for the contacts as given, or U.

The three inputs of the issue (tests/data/issue21/, written from its text): a CAD export of
two blocks in an L pusher (rotated 2.33 rad, scaled 0.21, 2.6e5 from the origin, mu = 1),
whose merged cone said P (force closure) where the exact answer is I; a fence with
contacts 2e-10 apart and normals 9e-10 rad apart (merged: P; exact: I); and an ill-posed L
corner whose friction edges are opposite up to round-off (exact cone: all of R^3, decided by
the last bits), which must be P or U and flagged, never a confident I. Nothing is merged
now (a merge can enlarge K), and fragile geometry narrows the cone a P must hold in
(cone.p_assembly).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from exact_oracle import ExactProblem

from stable_transport.cone import p_assembly, wrench_cone
from stable_transport.exact import fragility
from stable_transport.labels import analyze, certify, stable_translations
from stable_transport.scenario import load_scenario
from stable_transport.twist import translation_twist

DATA = Path(__file__).parent / "data" / "issue21"
CAD = DATA / "cad_l_pusher.yaml"
FENCE = DATA / "fence_offsets.yaml"
CORNER = DATA / "l_corner_ill_posed.yaml"


def _twist(deg: float) -> np.ndarray:
    return translation_twist([np.radians(deg)])


def _labels(path: Path, deg: float) -> dict[str, str]:
    a = load_scenario(path).assembly
    return {m: str(analyze(a, _twist(deg), method=m).labels[0]) for m in ("facets", "lp")}


def test_cad_l_pusher_is_i_and_flagged():
    """Input 1: I in both methods (was P, force closure, by the facets); flagged fragile."""
    assert _labels(CAD, 43.6057111924) == {"facets": "I", "lp": "I"}
    a = load_scenario(CAD).assembly
    cone = wrench_cone(a)
    assert cone.verification.ok and cone.n_facets == 4 and not cone.full
    note = analyze(a, _twist(43.6057111924)).fragile
    assert "#2 (a-pusher)" in note and "#4 (a-pusher)" in note


def test_fence_with_1e10_offsets_is_i():
    """Input 2: I in both methods (the merged contacts said P with margin 2e-5)."""
    assert _labels(FENCE, 90.0) == {"facets": "I", "lp": "I"}
    a = load_scenario(FENCE).assembly
    assert not fragility(a).any  # nearly parallel, not nearly opposite: exact, not fragile


def test_ill_posed_l_corner_is_p_or_u_and_flagged():
    """Input 3: the exact cone of the floats is all of R^3; the label must be P or U, never
    I, in both methods, with the note naming the contacts."""
    a = load_scenario(CORNER).assembly
    assert wrench_cone(a).full  # force closure through round-off
    for m in ("facets", "lp"):
        res = analyze(a, _twist(310.107), method=m)
        assert str(res.labels[0]) in ("P", "U"), m
        assert "fragile geometry" in res.fragile and "#0 (a-pusher)" in res.fragile
    inner, note = p_assembly(a)
    assert inner is not None and note
    assert not wrench_cone(inner).full  # the narrowed cone no longer rests on round-off


def _sample(a, rng, k):
    from test_classify import random_rotations

    return np.vstack([translation_twist(rng.uniform(0, 2 * np.pi, k // 2)),
                      random_rotations(rng, a, k - k // 2)])


@pytest.mark.parametrize("path", [CAD, CORNER], ids=["cad", "corner"])
def test_no_sampled_twist_is_a_false_p(path):
    """The issue found 229 of 500 sampled twists of input 1 false P. Every P of either
    method is P for the exact oracle (tests/exact_oracle.py: floats read as rationals)."""
    a = load_scenario(path).assembly
    t = _sample(a, np.random.default_rng(21), 60)
    oracle = ExactProblem(a)
    for m in ("facets", "lp"):
        labels = analyze(a, t, method=m).labels
        for j in np.flatnonzero(labels == "P"):
            assert oracle.exact_p(t[j]), (m, t[j])


def test_methods_and_certificate_agree_on_the_inputs():
    """Never P against I between the two methods; the path certificate re-labels with the
    unmerged (and, when fragile, narrowed) contacts."""
    for path in (CAD, FENCE, CORNER):
        a = load_scenario(path).assembly
        t = _sample(a, np.random.default_rng(5), 40)
        f = analyze(a, t).labels
        lp = analyze(a, t, method="lp").labels
        assert not np.any((f == "P") & (lp == "I")) and not np.any((f == "I") & (lp == "P"))
        c = certify(a, t[:6])
        assert not np.any((c.labels == "P") & (c.facet_labels == "I"))
        assert not np.any((c.labels == "I") & (c.facet_labels == "P"))


def test_translations_of_fragile_geometry_come_from_the_narrowed_cone():
    a = load_scenario(CORNER).assembly
    ts = stable_translations(a)
    assert ts.kind != "full"  # the round-off force closure is not believed


def _run(*args, tmp_path):
    env = dict(os.environ, STABLE_TRANSPORT_CACHE=str(tmp_path / "cache"))
    return subprocess.run([sys.executable, "-m", "stable_transport", *args],
                          capture_output=True, text=True, env=env, timeout=300)


def test_cli_json_and_map_warning(tmp_path):
    out = _run("classify", str(CORNER), "--translate", "310.107", "--json", tmp_path=tmp_path)
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert d["label"] in ("P", "U") and "#0 (a-pusher)" in d["fragile"]
    out = _run("classify", str(FENCE), "--translate", "90", "--json", tmp_path=tmp_path)
    assert json.loads(out.stdout)["label"] == "I" and json.loads(out.stdout)["fragile"] is None
    out = _run("map", str(CORNER), "--out", str(tmp_path / "m"), "--resolution", "40",
               "--region", "-200", "-200", "200", "200", tmp_path=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "warning: fragile geometry" in out.stderr


def test_plan_warns_on_fragile_geometry(monkeypatch, capsys):
    """`plan` prints the warning before planning (the planner itself is not run here)."""
    from stable_transport.errors import StableTransportError
    from stable_transport.planners import report

    def fail(*a, **k):
        raise StableTransportError("stop here")

    monkeypatch.setattr(report, "plan", fail)

    class Args:
        scenario = str(CORNER)
        json = False

    report.run_plan_cli(Args())
    assert "warning: fragile geometry" in capsys.readouterr().err


def test_exactly_opposite_friction_edges_are_fragile_too():
    """Found by the random search: friction edges exactly opposite in the exact reading (the
    cone is all of R^3 exactly) but not after any rounding of the same drawing; P came out
    where the exact oracle (float unit edges) said not P. Now flagged and narrowed."""
    a = load_scenario(DATA / "search_exact_opposite.yaml").assembly
    assert wrench_cone(a).full and fragility(a).any
    t = _sample(a, np.random.default_rng(62), 24)
    oracle = ExactProblem(a)
    labels = analyze(a, t).labels
    assert "U" in labels.tolist()
    for j in np.flatnonzero(labels == "P"):
        assert oracle.exact_p(t[j]), t[j]


@pytest.mark.parametrize("name", ["cad_l_pusher", "l_corner_ill_posed",
                                  "search_exact_opposite"])
def test_red_team_facets_equal_an_independent_exact_enumeration(name):
    """A second exact computation of K for the issue's inputs (floats read as the rationals
    they are): every facet by brute force over generator subsets in Fraction arithmetic
    (tests/test_cone_exactness.ExactCone, independent of Normaliz and of exact.py's integer
    columns). The engine's facets (exact tight sets) must be exactly those."""
    from test_cone_exactness import ExactCone, _engine_data, exact_normalized_generators

    from stable_transport.facets import int_matmul

    a = load_scenario(DATA / f"{name}.yaml").assembly
    cone, rows, _, res, _ = _engine_data(a)
    assert cone.verification.ok
    ref = ExactCone(exact_normalized_generators(a))
    assert ref.k == cone.dim
    tight = int_matmul(res.hyperplanes, rows) == 0 if res.hyperplanes else np.zeros((0, 1))
    assert {frozenset(np.flatnonzero(t)) for t in tight} == {key for _, key in ref.facets}
