"""Issue 20, High-1 and High-2: cache entries forged by a writer (digest, facet count and
checksum recomputed, ``cache.encode_entry``) are proven or re-certified on load, never
believed: the labels and the plan summary are those of a clean run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from stable_transport import cache
from stable_transport.cone import prove_facets, wrench_cone
from stable_transport.facets import array_digest
from stable_transport.labels import analyze, stable_translations
from stable_transport.model import assembly_key
from stable_transport.scenario import load_scenario
from stable_transport.twist import cor_twist

ROOT = Path(__file__).resolve().parents[1]
FIG9 = ROOT / "scenarios" / "paper_fig9.yaml"
CORRIDOR = ROOT / "scenarios" / "corridor.yaml"


@pytest.fixture
def store(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("STABLE_TRANSPORT_CACHE", str(d))
    return d


def _forged_cone(cone, keep):
    """Only the facets ``keep``, with the verification record and digest made to match."""
    A = cone.A[keep]
    ver = cone.verification.replace(n_facets=len(A),
                                    digest=array_digest(cone.T, cone.G, cone.U, cone.N, A))
    return dataclasses.replace(cone, A=A, verification=ver)


def _write(store, kind, key, version, obj):
    f = cache.entry_path(kind, key, version, store)
    f.parent.mkdir(parents=True, exist_ok=True)
    f.write_bytes(cache.encode_entry(cache.dataclass_entry(obj), kind=kind, key=key,
                                     version=version))
    return f


def test_forged_cone_entry_does_not_change_labels(store):
    """The issue: an entry with some facets kept, digest, count and checksum recomputed,
    turned COR (-200, -1400) cw from I to P and widened the stable translations from 123.7
    to 138.4 deg. Now the exact recomputation rejects it."""
    a = load_scenario(FIG9).assembly
    cone = wrench_cone(a)
    twist = cor_twist([-200.0, -1400.0], -1)
    want = analyze(a, twist).labels[0]
    width = stable_translations(a).width
    assert want == "I"
    # find a subset of the facets that the old checks accepted and that says P there
    from stable_transport.cone import check_cone

    rng = np.random.default_rng(0)
    forged = None
    for _ in range(200):
        keep = np.sort(rng.choice(len(cone.A), size=len(cone.A) // 2, replace=False))
        f = _forged_cone(cone, keep)
        if check_cone(f) is None:
            b = load_scenario(FIG9).assembly
            b._cache[("wrench_cone", True)] = f
            if analyze(b, twist).labels[0] == "P":
                forged = f
                break
    assert forged is not None, "no forged subset says P (the test would prove nothing)"
    assert cache.cone_problem(forged, a, prove=False) is None  # the old load checks pass
    assert "not the" in prove_facets(forged, a)
    fresh = load_scenario(FIG9).assembly
    _write(store, cache.CONE_KIND, assembly_key(fresh), cache.CONE_VERSION, forged)
    notes = []
    with cache.notes_to(notes.append):
        got = cache.cached_wrench_cone(fresh)
    assert any("discarded" in n for n in notes), notes
    assert got.n_facets == cone.n_facets
    assert analyze(fresh, twist).labels[0] == want
    assert stable_translations(fresh).width == pytest.approx(width)


def test_clean_cone_entry_is_proven_and_used(store):
    a = load_scenario(FIG9).assembly
    cone = wrench_cone(a)
    assert prove_facets(cone, a) is None
    _write(store, cache.CONE_KIND, assembly_key(a), cache.CONE_VERSION, cone)
    notes = []
    with cache.notes_to(notes.append):
        got = cache.cached_wrench_cone(load_scenario(FIG9).assembly)
    assert notes == [] and got.n_facets == cone.n_facets


@pytest.fixture(scope="module")
def corridor_cs():
    from stable_transport.control_set import build_control_set

    s = load_scenario(CORRIDOR)
    return s, build_control_set(s.assembly, speed_linear=1.0, speed_angular=1.0,
                                min_margin=s.planning.min_margin)


@pytest.mark.parametrize("forge", ["coverage and turning radius", "coverage", "radius",
                                   "certified margin", "n_certified"])
def test_forged_control_set_is_recertified(store, corridor_cs, monkeypatch, forge):
    """High-2: `coverage=1.0, min_turning_radius=(0.001, 0.001)` was accepted and printed."""
    import stable_transport.planners.plan as plan_mod
    from stable_transport import control_set as csm

    s, cs = corridor_cs
    change = {"coverage and turning radius": dict(coverage=1.0,
                                                  min_turning_radius=(0.001, 0.001)),
              "coverage": dict(coverage=min(1.0, cs.coverage + 0.05)),
              "radius": dict(min_turning_radius=(cs.min_turning_radius[0] * 0.5,
                                                 cs.min_turning_radius[1])),
              "certified margin": dict(certified_margin=cs.certified_margin * 1.5),
              "n_certified": dict(n_certified=cs.n_certified + 1)}[forge]
    bad = dataclasses.replace(cs, **change)
    assert cache.control_set_problem(bad, s.planning.min_margin) is None  # old checks pass
    key = f"{s.content_hash}-m{s.planning.min_margin!r}"
    _write(store, cache.CONTROL_SET_KIND, key, plan_mod.CACHE_VERSION, bad)
    monkeypatch.setattr(csm, "build_control_set", lambda *a, **k: cs)  # a fast rebuild
    notes = []
    with cache.notes_to(notes.append):
        got = plan_mod.cached_control_set(s.assembly, 1.0, 1.0, s.content_hash,
                                          min_margin=s.planning.min_margin)
    assert any("discarded" in n for n in notes), notes
    assert got.coverage == cs.coverage and got.min_turning_radius == cs.min_turning_radius


def test_clean_control_set_is_recertified_and_used(store, corridor_cs, monkeypatch):
    import stable_transport.planners.plan as plan_mod
    from stable_transport import control_set as csm

    s, cs = corridor_cs
    key = f"{s.content_hash}-m{s.planning.min_margin!r}"
    _write(store, cache.CONTROL_SET_KIND, key, plan_mod.CACHE_VERSION, cs)
    monkeypatch.setattr(csm, "build_control_set", lambda *a, **k: pytest.fail("rebuilt"))
    notes = []
    with cache.notes_to(notes.append):
        plan_mod.cached_control_set(s.assembly, 1.0, 1.0, s.content_hash,
                                    min_margin=s.planning.min_margin)
    assert notes == []
