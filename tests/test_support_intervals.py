"""Intervals of mass, support friction and contact friction (docs/derivations.md Section 5),
and the scenario's support-model keys and their bad input.

* A box label P must be P for every value of a brute-force grid of the box (its corners
  and interior points), an I must be I for every value; P at every grid value (the grid
  holds the box's corners) must be a box P (the reduction is exact for P). Same for the
  translation set. Both support models.
* Bad input: support area outside the part, not holding the CM, not simple; an interval
  with lo > hi or a non-positive end; an unknown model: one line naming the key path,
  exit 2.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from exactness_cases import base_assembly, random_twists
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scenario_texts import BLOCK_ON_FENCE

from stable_transport.cli import main
from stable_transport.errors import ScenarioError
from stable_transport.labels import analyze, stable_translations
from stable_transport.model import Assembly
from stable_transport.scenario import scenario_from_dict
from stable_transport.uniqueness import uniqueness

SEEDS = st.integers(0, 2**32 - 1)


def _settings(n: int):
    return settings(max_examples=n, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


def boxed(a: Assembly, rng, model: str):
    """Random intervals around the assembly's values: the box, and its grid of values."""
    parts, axes = [], []
    for p in a.parts:
        m = (p.mass * rng.uniform(0.5, 1.0), p.mass * rng.uniform(1.0, 2.0))
        u = (p.mu_support * rng.uniform(0.6, 1.0), p.mu_support * rng.uniform(1.0, 1.5))
        parts.append(dataclasses.replace(p, mass=0.5 * sum(m), mass_range=m,
                                         mu_support=0.5 * sum(u), mu_support_range=u,
                                         support_model=model))
        axes += [np.linspace(*m, 3), np.linspace(*u, 2)]
    mu = (rng.uniform(0.0, 0.3), rng.uniform(0.3, 0.9))
    contacts = [dataclasses.replace(c, mu=0.5 * sum(mu), mu_range=mu) for c in a.contacts]
    axes.append(np.linspace(*mu, 3))
    box = Assembly(parts, a.pusher, contacts, a.gravity)
    grid = []
    for vals in itertools.product(*axes):
        ps = [dataclasses.replace(p, mass=vals[2 * i], mu_support=vals[2 * i + 1],
                                  mass_range=None, mu_support_range=None)
              for i, p in enumerate(parts)]
        cs = [dataclasses.replace(c, mu=vals[-1], mu_range=None) for c in contacts]
        grid.append(Assembly(ps, a.pusher, cs, a.gravity))
    return box, grid


@_settings(8)
@given(seed=SEEDS, n=st.integers(1, 2), model=st.sampled_from(["paper", "footprint"]))
def test_box_labels_against_brute_force_grid(seed, n, model):
    rng = np.random.default_rng(seed)
    a = base_assembly(rng, n)
    box, grid = boxed(a, rng, model)
    t = random_twists(rng, a, 30, 8)
    lb = analyze(box, t).labels
    res = [analyze(g, t) for g in grid]
    G = np.array([r.labels for r in res])
    all_p = (G == "P").all(axis=0)
    assert not np.any((lb == "P") & ~all_p), "a box P that some value of the box denies"
    # an I is proven for the box (K at the highest friction, the union of the scaled sets);
    # each value's own test is only sufficient, so it may say U there, never P
    assert not np.any((lb == "I") & (G == "P").any(axis=0)), "a box I where a value is P"
    # the grid holds every corner of the box: P at all of them is P over the box (away from
    # the TOL band, where the box's threshold differs from the values' normalizations)
    clear = (np.abs(np.array([r.margin for r in res])) > 1e-4).all(axis=0)
    assert np.array_equal((lb == "P") & clear, all_p & clear)
    # translations: the box's P directions are P for every value
    ts = stable_translations(box)
    ang = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    inside = ts.contains(ang)
    for g in grid[:: max(1, len(grid) // 12)]:
        assert not np.any(inside & ~stable_translations(g).contains(ang, atol=1e-6))


def test_uniqueness_over_a_contact_friction_box_is_not_claimed():
    rng = np.random.default_rng(5)
    a = base_assembly(rng, 1)
    box, _ = boxed(a, rng, "paper")
    t = random_twists(rng, a, 40, 8)
    lab = analyze(box, t).labels
    u = uniqueness(box, t, labels=lab)
    assert all(x is None for x in u.unique)
    assert all("interval" in r for r, x in zip(u.reason, lab, strict=True) if x == "P")


# --------------------------------------------------------------------------- scenario keys

FENCE = [[-50, -20], [450, -20], [450, 0], [-50, 0]]
BLOCK = [[0, 0], [400, 0], [400, 100], [0, 100]]


def block(**part) -> dict:
    p = {"name": "block", "polygon": BLOCK, "mass": 1.0, "mu_support": 0.3, **part}
    return {"name": "b", "units": {"length": "mm", "mass": "kg"}, "pusher": {"polygon": FENCE},
            "parts": [p], "contact_mu": 0.5}


def test_support_keys_and_intervals_load():
    s = scenario_from_dict({**block(support_area="disk", mass=[0.5, 1.5]),
                            "support_model": "footprint", "contact_mu": [0.2, 0.6]})
    p = s.assembly.parts[0]
    assert p.support_model == "footprint" and p.support_area == "disk"
    assert p.mass == 1.0 and p.mass_range == (0.5, 1.5)
    assert all(c.mu_range == (0.2, 0.6) and c.mu == pytest.approx(0.4)
               for c in s.assembly.contacts)
    feet = [[20, 10], [380, 10], [380, 90], [20, 90]]
    s = scenario_from_dict(block(support_model="footprint", support_area=feet))
    assert s.assembly.parts[0].support_radius == pytest.approx(np.hypot(180, 40))
    assert scenario_from_dict(block()).assembly.parts[0].support_model == "paper"


BAD = {
    "area outside": (block(support_area=[[0, 0], [500, 0], [500, 100], [0, 100]]),
                     "parts[0].support_area", "outside the part"),
    "area misses CM": (block(support_area=[[0, 0], [100, 0], [100, 100], [0, 100]]),
                       "parts[0].support_area", "centre of mass"),
    "area not simple": (block(support_area=[[0, 0], [400, 100], [400, 0], [0, 100]]),
                        "parts[0].support_area", "not simple"),
    "area word": (block(support_area="circle"), "parts[0].support_area", "disk"),
    "mass lo > hi": (block(mass=[2.0, 1.0]), "parts[0].mass", "lo > hi"),
    "mass non-positive": (block(mass=[0.0, 1.0]), "parts[0].mass[0]", "positive"),
    "mu_s three": (block(mu_support=[0.1, 0.2, 0.3]), "parts[0].mu_support", "2 numbers"),
    "contact mu lo > hi": ({**block(), "contact_mu": [0.6, 0.2]}, "contact_mu", "lo > hi"),
    "contact mu negative": ({**block(), "contact_mu": [-0.1, 0.2]}, "contact_mu[0]",
                            "zero or positive"),
    "model": ({**block(), "support_model": "exact"}, "support_model", "paper, footprint"),
    "part model": (block(support_model=3), "parts[0].support_model", "paper, footprint"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_support_and_interval_input(case):
    data, key, what = BAD[case]
    with pytest.raises(ScenarioError) as exc:
        scenario_from_dict(data, file="s.yaml")
    msg = str(exc.value)
    assert key in msg and what in msg and "\n" not in msg


@pytest.mark.parametrize("text,key", [
    (BLOCK_ON_FENCE.replace("mass: 1.0", "mass: [2.0, 1.0]"), "parts[0].mass"),
    (BLOCK_ON_FENCE.replace("mu_support: 0.3", "mu_support: 0.3\n    support_area: "
                            "[[0, 0], [50, 0], [50, 50], [0, 50]]"), "parts[0].support_area"),
])
def test_bad_input_is_one_line_exit_2(text, key, tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    rc = main(["classify", str(path), "--translate", "90"])
    out, err = capsys.readouterr()
    assert rc == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and key in err and str(path) in err


def test_classify_json_names_the_support_models(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(BLOCK_ON_FENCE + "support_model: footprint\n")
    assert main(["classify", str(path), "--cor", "200", "-2000", "--sense", "cw",
                 "--json"]) == 0
    out = capsys.readouterr().out
    import json

    data = json.loads(out)
    assert data["support_models"] == {"block": "footprint"} and data["label"] in "PIU"
