"""Issue 21: the facet method and the LP method never disagree P against I, on random rigid
motions (rotation, scale 1e-3..1e4, shift up to 1e7 assembly sizes) of random stacks, rows
and L-pusher assemblies with mu up to 1, listed contacts and ``contacts: auto``; and every
P of either method is P for the exact oracle (tests/exact_oracle.py, floats read as the
rationals they are: a second exact computation, by LPs checked in rational arithmetic,
independent of the facet engine)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from exact_oracle import ExactProblem
from exactness_cases import base_assembly, moved
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stable_transport.errors import StableTransportError
from stable_transport.labels import analyze
from stable_transport.scenario import scenario_from_dict
from stable_transport.twist import cor_twist, translation_twist

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from search_l_pusher import l_pusher_scenario  # noqa: E402


def _auto_row(rng, mu: float, n: int) -> dict:
    """n rectangles in a row on a fence, ``contacts: auto``."""
    parts, x = [], 0.0
    for i in range(n):
        w, h = (float(v) for v in np.round(rng.uniform(0.5, 3.0, 2), 2))
        parts.append({"name": f"p{i}", "polygon": [[x, 0], [x + w, 0], [x + w, h], [x, h]],
                      "mass": 1.0, "mu_support": 0.4})
        x += w
    return {"name": "row", "gravity": 9.81,
            "pusher": {"polygon": [[-1, -1], [x + 1, -1], [x + 1, 0], [-1, 0]]},
            "parts": parts, "contact_mu": mu, "contacts": "auto"}


def _assembly(kind: str, seed: int, mu: float):
    rng = np.random.default_rng(seed)
    if kind == "l_pusher":
        return scenario_from_dict(l_pusher_scenario(rng)).assembly  # mu = 1, moved
    if kind == "auto_row":
        return scenario_from_dict(_auto_row(rng, mu, int(rng.integers(1, 4)))).assembly
    return base_assembly(rng, int(rng.integers(1, 4)), mus=(0.0, mu, 1.0))


def _twists(a, rng, k: int) -> np.ndarray:
    pts = np.vstack([p.polygon for p in a.parts])
    c, size = 0.5 * (pts.min(0) + pts.max(0)), float(np.ptp(pts, axis=0).max())
    t = [translation_twist(rng.uniform(0, 2 * np.pi, k))]
    if a.n_parts == 1:  # 8 corner combinations: the LP method is cheap
        rho = size * np.exp(rng.uniform(np.log(0.3), np.log(20.0), k))
        psi = rng.uniform(0, 2 * np.pi, k)
        t.append(cor_twist(c + rho[:, None] * np.column_stack([np.cos(psi), np.sin(psi)]),
                           rng.choice([-1.0, 1.0], k)))
    return np.vstack(t)


@settings(max_examples=24, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(["l_pusher", "auto_row", "listed"]), seed=st.integers(0, 2**20),
       mu=st.floats(0.0, 1.0), phi=st.floats(0, 2 * np.pi), log_scale=st.floats(-3, 4),
       log_shift=st.floats(0, 7), direction=st.floats(0, 2 * np.pi))
def test_methods_never_disagree_p_against_i_under_rigid_motions(kind, seed, mu, phi,
                                                                 log_scale, log_shift,
                                                                 direction):
    try:
        base = _assembly(kind, seed, mu)
    except StableTransportError:  # a random drawing that auto contacts refuse
        return
    pts = np.vstack([p.polygon for p in base.parts])
    size = float(np.ptp(pts, axis=0).max()) * 10.0 ** log_scale
    shift = size * 10.0 ** log_shift * np.array([np.cos(direction), np.sin(direction)])
    a = moved(base, scale=10.0 ** log_scale, offset=shift, phi=phi)
    t = _twists(a, np.random.default_rng(seed + 1), 4)
    f = analyze(a, t).labels
    lp = analyze(a, t, method="lp").labels
    assert not np.any((f == "P") & (lp == "I")), (t, f, lp)
    assert not np.any((f == "I") & (lp == "P")), (t, f, lp)
    oracle = ExactProblem(a)
    for j in np.flatnonzero((f == "P") | (lp == "P")):
        assert oracle.exact_p(t[j]), ("false P", t[j], f[j], lp[j])


# --------------------------------------------------------------------------- labels anywhere

BOUNDARY = 1e-4
"""Twists whose margin or I gap lies within this of TOL are near a boundary (may flip)."""


def _rigid(raw: dict, phi: float, s: float, o) -> dict:
    """The scenario (planning, map and sweep dropped) under p -> s R(phi) p + o."""
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])

    def P(pts):
        return (np.asarray(pts, float) @ (s * R).T + o).tolist()

    d = {k: v for k, v in raw.items() if k not in ("planning", "map", "sweep")}
    d["pusher"] = {"polygon": P(raw["pusher"]["polygon"])}
    d["parts"] = [dict(p, polygon=P(p["polygon"]),
                       **({"cm": P([p["cm"]])[0]} if "cm" in p else {}),
                       **({"support_radius": p["support_radius"] * s}
                          if "support_radius" in p else {}))
                  for p in raw["parts"]]
    if "contact_tolerance" in raw:
        d["contact_tolerance"] = raw["contact_tolerance"] * s
    if isinstance(raw.get("contacts"), list):
        d["contacts"] = [dict(c, point=P([c["point"]])[0],
                              normal=(R @ np.asarray(c["normal"], float)).tolist())
                         for c in raw["contacts"]]
    return d


def _scenarios():
    root = Path(__file__).resolve().parents[1]
    return sorted((root / "scenarios").glob("*.yaml")) + [
        Path(__file__).parent / "data" / "issue21" / "fence_offsets.yaml"]


@pytest.mark.parametrize("path", _scenarios(), ids=lambda p: p.stem)
@pytest.mark.parametrize(("phi", "scale", "far"), [(0.7, 37.0, 0.0), (2.33, 0.21, 2e5),
                                                   (4.0, 1e-3, 1e7)],
                         ids=["rot 0.7 x37", "rot 2.33 x0.21 far", "rot 4 x1e-3 1e7 sizes"])
def test_labels_unchanged_under_rigid_motions_and_scaling(path, phi, scale, far):
    """Issue 21: every shipped and test scenario, rotated, scaled and moved (CORs and
    translation directions moved with it), keeps every label of a twist farther than
    BOUNDARY from a boundary."""
    import yaml

    from stable_transport.cone import wrench_cone
    from stable_transport.labels import TOL, normalized_corners
    from stable_transport.lp import support_gaps
    from stable_transport.twist import twist_cor

    raw = yaml.safe_load(path.read_text())
    a = scenario_from_dict(_rigid(raw, 0.0, 1.0, np.zeros(2))).assembly
    pts = np.vstack([p.polygon for p in a.parts])
    size = float(np.ptp(pts, axis=0).max())
    o = far * size * scale * np.array([0.6, -0.8])
    b = scenario_from_dict(_rigid(raw, phi, scale, o)).assembly
    rng = np.random.default_rng(4)
    c = pts.mean(axis=0)
    cor = c + size * rng.normal(size=(30, 2)) * 2
    sense = rng.choice([-1.0, 1.0], 30)
    ang = rng.uniform(0, 2 * np.pi, 15)
    t = np.vstack([cor_twist(cor, sense), translation_twist(ang)])
    R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    tb = np.vstack([cor_twist(scale * cor @ R.T + o, sense), translation_twist(ang + phi)])
    ra, rb = analyze(a, t), analyze(b, tb)
    gaps = support_gaps(normalized_corners(a, t), wrench_cone(a).G)
    near = (np.abs(ra.margin - TOL) <= BOUNDARY) | (np.abs(gaps - TOL) <= BOUNDARY)
    differ = np.flatnonzero((ra.labels != rb.labels) & ~near)
    assert not len(differ), (path.name, ra.labels[differ], rb.labels[differ],
                             twist_cor(t[differ]))
