"""benchmarks/footprint_u_reasons.py (issue 17): its inner polytope is made of real support
wrenches, so "inherent U" rests on wrenches inside the exact set W.

Cross-check of two methods: every inner wrench's value in its direction is the dense LP's
optimum over real pressure distributions, so it can never exceed the footprint model's
certified direct bound of h_W in that direction, and never the bound in any other direction;
and the LP's weights form a real distribution (>= 0, sum 1, first moment at the CM)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher
from stable_transport.support.footprint import footprint_support_values

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from footprint_u_reasons import InnerSet  # noqa: E402


def _assembly():
    bar = Part("bar", [(0, 0), (300, 0), (300, 60), (0, 60)], 1.0, 0.3, cm=(120.0, 25.0),
               support_model="footprint")
    return Assembly((bar,), Pusher([(-10, -10), (310, -10), (310, 0), (-10, 0)]),
                    [Contact(0, PUSHER, (0, 0), (0, 1)), Contact(0, PUSHER, (300, 0), (0, 1))])


@pytest.mark.parametrize("cor", [(120.0, 1500.0), (-400.0, 30.0), (150.0, 30.0), (310.0, -5.0)])
@pytest.mark.parametrize("sense", [-1.0, 1.0])
def test_inner_wrenches_are_real_and_under_the_certified_bound(cor, sense):
    a = _assembly()
    part = a.parts[0]
    S = InnerSet(part)
    tw = np.array([sense * cor[1], -sense * cor[0], sense])
    rng = np.random.default_rng(3)
    dirs = rng.normal(size=(24, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    inner = S.wrenches(tw, dirs)  # (3, 24)
    bound = footprint_support_values(a, 0, tw[None], dirs)[0]  # (24,)
    vals = dirs @ inner  # (24 directions, 24 wrenches)
    assert np.all(vals <= bound[:, None] + 1e-9)
    # its own direction's value is the best of the inner set's (the LP optimum)
    assert np.all(np.diag(vals) >= vals.max(axis=1) - 1e-9)
    # the LP's last solution is a real pressure distribution: the grid points lie on the part,
    # the weights are >= 0, sum to 1 and put the first moment at the CM
    x = np.asarray(S.h.getSolution().col_value)
    assert np.all(x >= -1e-9) and x.sum() == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(x @ S.g, part.cm, atol=1e-7)
    lo, hi = part.polygon.min(0), part.polygon.max(0)
    assert np.all((S.g >= lo - 1e-9) & (S.g <= hi + 1e-9))
    # a normalized friction force has at most unit length
    assert np.all(np.linalg.norm(inner[:2], axis=0) <= 1 + 1e-9)
