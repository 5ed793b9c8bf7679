"""Tests of the certified control set (stable_transport/control_set.py).

Most tests use an analytic stand-in classifier (a spherical cap of P twists on the velocity
sphere), so the cone can be checked against the exact P set; one test runs the real classifier.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from stable_transport import control_set as csm
from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher

ELL = 100.0
HALF_40 = math.radians(40)


def box(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def simple_assembly(mass=1.0) -> Assembly:
    """One 100 x 100 block pushed by a flat pusher along +x (two frictional contacts)."""
    part = Part("block", box(0, 0, 100, 100), mass=mass, mu_support=0.5)
    pusher = Pusher(box(-20, -10, 0, 110))
    contacts = (Contact(0, PUSHER, (0, 0), (1, 0), 0.5), Contact(0, PUSHER, (0, 100), (1, 0), 0.5))
    return Assembly((part,), pusher, contacts)


@dataclass(frozen=True)
class _TS:
    kind: str
    intervals: tuple

    def contains(self, angles):
        a = np.mod(np.asarray(angles, dtype=float), 2 * np.pi)
        out = np.zeros(a.shape, bool)
        for s, e in self.intervals:
            out |= np.mod(a - s, 2 * np.pi) <= (e - s) + 1e-12
        return out


@dataclass(frozen=True)
class _Cls:
    labels: np.ndarray
    margin: np.ndarray


class CapAnalyzer:
    """P iff the scaled twist is within ``half`` radians of ``axis`` (margin = cos gap)."""

    def __init__(self, axis=(1.0, 0.0, 0.0), half=HALF_40, ell=ELL, reverse=False):
        self.axis = np.asarray(axis, float) / np.linalg.norm(axis)
        self.half, self.ell, self.reverse = half, ell, reverse
        self.calls = 0

    def margin(self, twists):
        t = np.atleast_2d(twists)
        s = np.column_stack([t[:, 0], t[:, 1], self.ell * t[:, 2]])
        s = s / np.linalg.norm(s, axis=1, keepdims=True)
        cosang = s @ self.axis
        if self.reverse:
            cosang = np.abs(cosang)
        return cosang - math.cos(self.half)

    def analyze(self, assembly, twists):
        self.calls += 1
        m = self.margin(twists)
        return _Cls(np.where(m > 0, "P", "I"), m)

    def stable_translations(self, assembly):
        a = math.atan2(self.axis[1], self.axis[0])
        h = math.acos(min(1.0, math.cos(self.half) / math.hypot(*self.axis[:2])))
        iv = ((a - h, a + h),)
        if self.reverse:
            iv = iv + ((a + math.pi - h, a + math.pi + h),)
        return _TS("arc", iv)


class EmptyAnalyzer(CapAnalyzer):
    def stable_translations(self, assembly):
        return _TS("empty", ())


class LineAnalyzer(CapAnalyzer):
    """Only the translations +-x are P."""

    def margin(self, twists):
        t = np.atleast_2d(twists)
        s = np.column_stack([t[:, 0], t[:, 1], self.ell * t[:, 2]])
        s = s / np.linalg.norm(s, axis=1, keepdims=True)
        return np.where(np.abs(np.abs(s[:, 0]) - 1) < 1e-12, 0.1, -0.1)

    def stable_translations(self, assembly):
        return _TS("antipodal", ((0.0, 0.0), (math.pi, math.pi)))


def build(an, **kw):
    kw.setdefault("speed_linear", 200.0)
    kw.setdefault("speed_angular", math.radians(20))
    return csm.build_control_set(simple_assembly(), length_scale=ELL, analyzer=an, **kw)


def test_cone_lies_inside_cap_and_is_certified():
    an = CapAnalyzer()
    cs = build(an)
    assert cs.kind == "cone" and not cs.reverse and cs.motion_model == "Dubins-like"
    assert cs.certified_margin >= csm.DEFAULT_MIN_MARGIN
    # every generator is inside the P cap, and the polygon is convex and contains c (0, 0)
    assert np.all(an.margin(cs.generators) > 0)
    assert csm._in_polygon(cs.polygon, np.zeros((1, 2)), 0)[0]
    # dense random twists of the cone (convex combinations of generators) are all P
    rng = np.random.default_rng(0)
    w = rng.dirichlet(np.ones(len(cs.generators)) * 0.3, size=5000)
    s = w @ csm._scaled(cs.generators, ELL)
    t = np.column_stack([s[:, 0], s[:, 1], s[:, 2] / ELL])
    assert np.all(an.margin(t) > 0)
    assert np.all(cs.contains(t))


def test_turning_radius_and_coverage_match_the_cap():
    cs = build(CapAnalyzer())
    # the cap's tightest COR: rotation part tan(40 deg) of the chart -> radius ell / tan(40)
    r_exact = ELL / math.tan(math.radians(40))
    for r in cs.min_turning_radius:
        assert r_exact <= r < 1.25 * r_exact
    # the inscribed polygon covers most, not all, of the cap
    assert 0.7 < cs.coverage <= 1.0


def test_reverse_motion_detected():
    cs = build(CapAnalyzer(reverse=True))
    assert cs.reverse and cs.motion_model == "Reeds-Shepp-like"
    u = np.array([[0.1, 0.5, 0.2], [0.1, 0.5, 0.9]])
    t = cs.control(u)
    assert t[0, 0] < 0 < t[1, 0]  # reverse selected by u[:, 2] < 0.5


def test_no_p_translation_raises():
    with pytest.raises(csm.NoStableMotion, match="no pushing motion is P"):
        build(EmptyAnalyzer())


def test_antipodal_translations_give_a_line():
    cs = build(LineAnalyzer())
    assert cs.kind == "line" and cs.reverse
    np.testing.assert_allclose(cs.generators, [[1, 0, 0], [-1, 0, 0]], atol=1e-12)
    t = cs.control([[0.3, 0.3, 0.9], [0.3, 0.3, 0.1]])
    np.testing.assert_allclose(t, [[200, 0, 0], [-200, 0, 0]], atol=1e-9)
    assert cs.min_turning_radius == (math.inf, math.inf)
    assert cs.full_rate_turns().shape == (0, 3)  # no turns at all


class RayAnalyzer(LineAnalyzer):
    """Only the translation +y is P (a degenerate arc): straight pushes forwards only."""

    def margin(self, twists):
        t = np.atleast_2d(twists)
        s = np.column_stack([t[:, 0], t[:, 1], self.ell * t[:, 2]])
        s = s / np.linalg.norm(s, axis=1, keepdims=True)
        return np.where(np.abs(s[:, 1] - 1) < 1e-12, 0.5, -0.1)

    def stable_translations(self, assembly):
        return _TS("arc", ((math.pi / 2, math.pi / 2),))


def test_single_p_direction_gives_forward_only_line():
    cs = build(RayAnalyzer())
    assert cs.kind == "line" and not cs.reverse and len(cs.generators) == 1
    t = cs.control([[0.3, 0.3, 0.1], [0.3, 0.3, 0.9]])
    np.testing.assert_allclose(t, [[0, 200, 0], [0, 200, 0]], atol=1e-9)
    assert cs.contains([[0, 1, 0]])[0] and not cs.contains([[0, -1, 0]])[0]


def test_memoized_per_content():
    an = CapAnalyzer(half=math.radians(35))
    a = build(an)
    calls = an.calls
    b = csm.build_control_set(simple_assembly(), speed_linear=50, speed_angular=0.1,
                              length_scale=ELL, analyzer=an)  # a new, equal assembly
    assert an.calls == calls
    np.testing.assert_array_equal(a.generators, b.generators)
    assert b.speed_linear == 50
    assert csm.assembly_key(simple_assembly()) != csm.assembly_key(simple_assembly(mass=2.0))


@settings(max_examples=60, deadline=None)
@given(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1))
def test_controls_respect_speed_limits_and_stay_in_cone(u0, u1, u2):
    cs = build(CapAnalyzer())
    t = cs.control([[u0, u1, u2]])[0]
    v, w = math.hypot(t[0], t[1]), abs(t[2])
    assert v <= 200 * (1 + 1e-9) and w <= math.radians(20) * (1 + 1e-9)
    assert math.isclose(v, 200, rel_tol=1e-9) or math.isclose(w, math.radians(20), rel_tol=1e-9)
    assert cs.contains(t[None], tol=1e-7)[0]


def test_scale_to_speed():
    t = csm.scale_to_speed([[1, 0, 0], [0, 0, -2], [3, 4, 1]], 10, 0.5)
    np.testing.assert_allclose(t, [[10, 0, 0], [0, 0, -0.5], [1.5, 2, 0.5]])


def test_nearest_certified_twist_qp():
    cs = build(CapAnalyzer())
    # a twist already in the cone maps to itself (up to speed scaling)
    inside = cs.control([[0.2, 0.3, 1.0]])[0]
    np.testing.assert_allclose(csm.nearest_certified_twist(cs, inside), inside, rtol=1e-5,
                               atol=1e-6)
    # a sideways translation maps to a boundary twist of the cone, at full speed
    out = csm.nearest_certified_twist(cs, [0.0, 1.0, 0.0])
    assert cs.contains(out[None], tol=1e-6)[0]
    assert out[1] > 0 and math.isclose(math.hypot(out[0], out[1]), 200, rel_tol=1e-6) or \
        math.isclose(abs(out[2]), math.radians(20), rel_tol=1e-6)


def test_speed_validation():
    with pytest.raises(ValueError, match="positive"):
        build(CapAnalyzer(), speed_linear=0.0)


def _have_classifier():
    try:
        import stable_transport.labels  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(not _have_classifier(), reason="stable_transport.labels not landed")
def test_real_classifier_cone_is_p():
    from stable_transport.labels import analyze

    asm = simple_assembly()
    cs = csm.build_control_set(asm, speed_linear=200, speed_angular=0.3)
    assert cs.kind in ("cone", "line")
    rng = np.random.default_rng(1)
    u = rng.uniform(size=(400, 3))
    t = cs.control(u)
    res = analyze(asm, t)
    assert set(np.asarray(res.labels).astype(str)) <= {"P"}
    assert np.all(np.asarray(res.margin) > 0)


def test_admissible_restricts_the_certified_samples():
    """``admissible`` rejecting sharp clockwise turns (scaled |l w| above 0.2 of the sphere
    norm, clockwise) gives a cone whose clockwise turns are wider, whose generators all pass
    the predicate, and every twist the build tested went through it."""
    seen = []

    def mild_cw(tw):
        tw = np.atleast_2d(tw)
        seen.append(len(tw))
        s = np.column_stack([tw[:, 0], tw[:, 1], ELL * tw[:, 2]])
        return s[:, 2] >= -0.2 * np.linalg.norm(s, axis=1)

    an = CapAnalyzer()
    full = build(an)
    cut = build(an, admissible=mild_cw)
    assert cut.min_turning_radius[0] > 1.5 * full.min_turning_radius[0]
    assert cut.min_turning_radius[1] == pytest.approx(full.min_turning_radius[1], rel=0.2)
    assert np.all(mild_cw(cut.generators * (1 - 1e-9)))
    assert sum(seen) > 500
