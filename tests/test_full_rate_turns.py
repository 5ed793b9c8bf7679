"""The full-rate turns (``ControlSet.full_rate_turns``) and the steering that uses them.

They are the twists at both speed limits at once at the ends of each sense's arc of body
directions inside the cone: checked against a dense independent sampling of the directions,
against the cone itself, and through the steering: with them its words are never slower.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import floor_steering, planning_floor
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stable_transport import control_set as csm
from stable_transport.planners import plan as plan_mod
from stable_transport.planners.steering import Steering


@pytest.fixture(scope="module")
def floor():
    return planning_floor("open_floor")


def _directions(cs, sense: float, n: int):
    a = 2 * math.pi * np.arange(n) / n
    t = np.column_stack([cs.speed_linear * np.cos(a), cs.speed_linear * np.sin(a),
                         np.full(n, sense * cs.speed_angular)])
    return a, cs.contains(t, tol=0.0)


def test_full_rate_turns_are_the_ends_of_the_arcs(floor):
    _, cs, _ = floor
    f = cs.full_rate_turns()
    assert len(f) >= 2
    np.testing.assert_allclose(np.hypot(f[:, 0], f[:, 1]), cs.speed_linear, rtol=1e-12)
    np.testing.assert_allclose(np.abs(f[:, 2]), cs.speed_angular, rtol=1e-12)
    assert cs.contains(f, tol=0.0).all()
    for sense in (1.0, -1.0):
        mine = np.sort(np.mod(np.arctan2(f[f[:, 2] * sense > 0, 1],
                                         f[f[:, 2] * sense > 0, 0]), 2 * math.pi))
        n = 200_000  # an independent look: where the dense sampling enters or leaves the cone
        a, ok = _directions(cs, sense, n)
        ends = []
        for k in np.flatnonzero(ok != np.roll(ok, -1)):
            ends.append(a[k] if ok[k] else a[(k + 1) % n])
        ends = np.sort(np.mod(ends, 2 * math.pi))
        assert len(mine) == len(ends)
        np.testing.assert_allclose(mine, ends, atol=2 * 2 * math.pi / n)


def test_a_little_beyond_each_end_leaves_the_cone(floor):
    _, cs, _ = floor
    for t in cs.full_rate_turns():
        a = math.atan2(t[1], t[0])
        beyond = [np.array([cs.speed_linear * math.cos(a + d), cs.speed_linear * math.sin(a + d),
                            t[2]]) for d in (1e-4, -1e-4)]
        inside = cs.contains(np.array(beyond), tol=0.0)
        assert inside.sum() == 1  # one side is the arc, the other is out of the cone


def test_steering_turns_add_only_new_twists(floor):
    _, cs, _ = floor
    turns, _ = plan_mod._turns_and_pushes(cs)
    both = plan_mod._steering_turns(cs, turns)
    np.testing.assert_array_equal(both[:len(turns)], turns)
    assert len(both) == len(turns) + len(cs.full_rate_turns())
    assert len(plan_mod._steering_turns(cs, both)) == len(both)  # nothing added twice


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-math.pi, math.pi),
       st.floats(-1, 1), st.floats(-1, 1), st.floats(-math.pi, math.pi))
def test_words_are_never_slower_with_them(floor, x0, y0, t0, x1, y1, t1):
    """In free floor the words with the full-rate turns are a superset: the fastest one is at
    most as slow as without them (and exists whenever one did)."""
    sc, cs, bodies = floor
    plain, world = floor_steering(sc, cs, bodies)
    spec = sc.planning
    rich = Steering(plan_mod._steering_turns(cs, plain.turns), plain.pushes, plain.dt,
                    world.motion_free, contains=cs.contains,
                    scale=lambda t: csm.scale_to_speed(t, spec.speed_linear,
                                                       spec.speed_angular))
    (wx0, wy0), (wx1, wy1) = spec.workspace
    c = np.array([(wx0 + wx1) / 2, (wy0 + wy1) / 2])
    r = 0.12 * min(wx1 - wx0, wy1 - wy0)  # near the middle: the words stay on the floor
    a = (*(c + r * np.array([x0, y0])), t0)
    b = (*(c + r * np.array([x1, y1])), t1)
    old, new = plain.steer(a, b), rich.steer(a, b)
    if old is None:
        return
    assert new is not None
    assert sum(t for _, t in new) <= sum(t for _, t in old) + 1e-9
