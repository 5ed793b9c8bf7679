"""Hand-derived single-part cases (docs/derivations.md, Section 2) through the public API.

A W x H rectangle, CM at its centre, rests on a flat fence (the pusher, below y = 0); its bottom
edge is modelled by two point contacts at its ends, normals (0, 1) into the part, friction mu.
With d = (cos t, sin t) the support wrench of a translation is f_max (d, c x d), a force
through the CM. Hand results:

* frictionless: only t = 90 deg is P (a degenerate arc);
* friction mu: P iff t in [90 - h, 90 + h], h = min(atan mu, atan(W / H)): the force must lie
  in the sum of the friction cones (atan mu) and its line through the CM must cross the edge
  between the contacts (atan(W/H): the torque condition, binding only when mu > W/H);
* a COR at distance D >> size from the CM, direction psi, moves the CM in direction
  psi + 90 deg (cw) or psi - 90 deg (ccw) and takes that translation's label when it is
  strictly inside or outside the arc; on the degenerate frictionless arc the far cw COR on +x
  is U (its support polyhedron holds the P translation wrench but also wrenches with x force);
* a frictionless channel (fences below and above) gives the antipodal pair +-y; a frictional
  channel is force closure (every twist P, margin +inf).
"""

from __future__ import annotations

import numpy as np
import pytest

from stable_transport.labels import classify, margin, stable_translations
from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher
from stable_transport.twist import cor_twist, translation_twist

ANGLE_TOL = 1e-6
SHRINK_TOL = 5e-6
"""The library's P test wants a margin above TOL = 1e-6 (normalized wrench units), so its arc
may lie inside the true arc by ~1-2e-6 rad (never outside: that would be unsound)."""
OFFSET = np.array([3.0, -2.0])  # the assembly frame origin is away from the part


def fence_block(W: float, H: float, mu: float, *, top: bool = False, mass: float = 1.3,
                mu_s: float = 0.4) -> Assembly:
    """The rectangle on a fence (and, with ``top``, under a second fence: a channel)."""
    o = OFFSET
    block = Part("block", o + np.array([[-W / 2, 0], [W / 2, 0], [W / 2, H], [-W / 2, H]]),
                 mass=mass, mu_support=mu_s)
    contacts = [Contact(0, PUSHER, o + [-W / 2, 0], [0, 1], mu),
                Contact(0, PUSHER, o + [W / 2, 0], [0, 1], mu)]
    if top:
        contacts += [Contact(0, PUSHER, o + [-W / 2, H], [0, -1], mu),
                     Contact(0, PUSHER, o + [W / 2, H], [0, -1], mu)]
        pusher = Pusher(o + np.array([[-W, -1], [W, -1], [W, H + 1], [-W, H + 1], [-W, H],
                                      [W / 2, H], [W / 2, 0], [-W, 0]]))
    else:
        pusher = Pusher(o + np.array([[-W, -1], [W, -1], [W, 0], [-W, 0]]))
    return Assembly([block], pusher, contacts, gravity=9.81)


def half_width(W, H, mu):
    return min(np.arctan(mu), np.arctan(W / H))


CASES = [(2.0, 1.0, 0.5), (1.0, 4.0, 0.5), (3.0, 3.0, 0.2), (40.0, 10.0, 1.5)]
"""(W, H, mu): friction cone binding, torque binding (mu > W/H), square, large mu."""


@pytest.mark.parametrize("method", ["facets", "lp"])
def test_frictionless_fence_single_direction(method):
    a = fence_block(2.0, 1.0, 0.0)
    ts = stable_translations(a, method=method)
    assert ts.kind == "arc"
    assert len(ts.intervals) == 1
    lo, hi = ts.intervals[0]
    assert abs(lo - np.pi / 2) < ANGLE_TOL and abs(hi - np.pi / 2) < ANGLE_TOL
    ang = np.r_[np.pi / 2, np.pi / 2 + np.array([-1e-2, 1e-2, 1.0, -1.0, np.pi, 2.0, 4.0])]
    assert classify(a, translation_twist(ang)).tolist() == ["P"] + ["I"] * 7
    assert bool(ts.contains(np.pi / 2, atol=1e-9)) and not ts.contains(np.pi / 2 + 1e-2).any()


@pytest.mark.parametrize("method", ["facets", "lp"])
@pytest.mark.parametrize(("W", "H", "mu"), CASES)
def test_friction_fence_arc(W, H, mu, method):
    a = fence_block(W, H, mu)
    h = half_width(W, H, mu)
    ts = stable_translations(a, method=method)
    assert ts.kind == "arc" and len(ts.intervals) == 1
    lo, hi = ts.intervals[0]
    # inside the hand-derived arc (sound), and within SHRINK_TOL of its endpoints
    assert 0.0 <= lo - (np.pi / 2 - h) < SHRINK_TOL, (lo, np.pi / 2 - h)
    assert 0.0 <= (np.pi / 2 + h) - hi < SHRINK_TOL, (hi, np.pi / 2 + h)


@pytest.mark.parametrize(("W", "H", "mu"), CASES)
def test_translation_labels_inside_and_outside_the_arc(W, H, mu):
    a = fence_block(W, H, mu)
    h = half_width(W, H, mu)
    rng = np.random.default_rng(7)
    ang = rng.uniform(0, 2 * np.pi, 400)
    off = np.abs(np.angle(np.exp(1j * (ang - np.pi / 2))))  # angular distance from +y
    keep = np.abs(off - h) > 1e-4
    ang, off = ang[keep], off[keep]
    labels = classify(a, translation_twist(ang))
    np.testing.assert_array_equal(labels, np.where(off < h, "P", "I"))
    ts = stable_translations(a)
    np.testing.assert_array_equal(ts.contains(ang), off < h)
    # margins: positive inside, negative outside
    m = margin(a, translation_twist(ang))
    assert np.all((m > 0) == (off < h))


@pytest.mark.parametrize(("W", "H", "mu"), CASES + [(2.0, 1.0, 0.0)])
def test_far_cors_take_the_perpendicular_translation_label(W, H, mu):
    a = fence_block(W, H, mu)
    h = half_width(W, H, mu)
    c = a.parts[0].cm
    D = 1e4 * max(W, H)
    rng = np.random.default_rng(11)
    psi = rng.uniform(0, 2 * np.pi, 300)
    sense = rng.choice([-1.0, 1.0], 300)
    cm_dir = psi - sense * np.pi / 2  # cw (-1): psi + 90 deg, ccw: psi - 90 deg
    off = np.abs(np.angle(np.exp(1j * (cm_dir - np.pi / 2))))
    keep = np.abs(off - h) > 1e-2
    cor = c + D * np.column_stack([np.cos(psi), np.sin(psi)])[keep]
    labels = classify(a, cor_twist(cor, sense[keep]))
    want = classify(a, translation_twist(cm_dir[keep]))
    np.testing.assert_array_equal(want, np.where(off[keep] < h, "P", "I"))
    np.testing.assert_array_equal(labels, want)


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_far_cor_on_x_axis(mu):
    """A COR at distance D along +x from the CM: cw moves the CM in +y, ccw in -y."""
    a = fence_block(2.0, 1.0, mu)
    c = a.parts[0].cm
    cor = c + [2e4, 0.0]
    cw, ccw = classify(a, cor_twist(np.vstack([cor, cor]), [-1, 1]))
    assert ccw == "I"
    # with friction +y is inside the arc: P. Frictionless, +y is the whole (degenerate)
    # arc: the far rotation's support polyhedron holds wrenches with an x force: U.
    assert cw == ("P" if mu > 0 else "U")


def test_frictionless_channel_is_antipodal():
    a = fence_block(3.0, 1.0, 0.0, top=True)
    for method in ("facets", "lp"):
        ts = stable_translations(a, method=method)
        assert ts.kind == "antipodal"
        (a0, b0), (a1, b1) = sorted(np.mod(ts.intervals, 2 * np.pi).tolist())
        assert abs(a0 - np.pi / 2) < ANGLE_TOL and abs(b0 - np.pi / 2) < ANGLE_TOL
        assert abs(a1 - 3 * np.pi / 2) < ANGLE_TOL and abs(b1 - 3 * np.pi / 2) < ANGLE_TOL
    ang = np.array([np.pi / 2, 3 * np.pi / 2, 0.0, np.pi, np.pi / 2 + 1e-2, 1.0])
    assert classify(a, translation_twist(ang)).tolist() == ["P", "P", "I", "I", "I", "I"]


def test_frictional_channel_is_force_closure():
    a = fence_block(3.0, 1.0, 0.3, top=True)
    ts = stable_translations(a)
    assert ts.kind == "full"
    rng = np.random.default_rng(3)
    t = rng.normal(size=(50, 3))
    assert set(classify(a, t).tolist()) == {"P"}
    assert np.all(np.isinf(margin(a, t)) & (margin(a, t) > 0))


@pytest.mark.parametrize("method", ["facets", "lp"])
@pytest.mark.parametrize(("W", "H", "mu", "top"),
                         [(2.0, 1.0, 0.0, False), (2.0, 1.0, 0.5, False), (3.0, 1.0, 0.0, True)])
def test_translation_intervals_are_normalized(W, H, mu, top, method):
    """TranslationSet's documented invariant: start in [0, 2 pi), start <= end."""
    ts = stable_translations(fence_block(W, H, mu, top=top), method=method)
    for lo, hi in ts.intervals:
        assert 0.0 <= lo < 2 * np.pi and lo <= hi, ts


@pytest.mark.parametrize("d_over_r", [1.001, 1.5, 10.0, 1e3])
@pytest.mark.parametrize("below", [True, False])
def test_frictionless_cors_on_the_vertical_through_the_cm_are_i(d_over_r, below):
    """A COR straight below/above the CM moves the CM along +-x; every support force of the
    polyhedron then has f_x of that sign (angles within pi/2 - alpha_min of +-x), while
    frictionless fence forces have f_x = 0: I for every d > r (both senses). Inside the
    support disk the conservative bound holds f_x = 0 wrenches: not I."""
    a = fence_block(2.0, 1.0, 0.0)
    c, r = a.parts[0].cm, a.parts[0].support_radius
    cor = c + [0.0, (-1.0 if below else 1.0) * d_over_r * r]
    assert classify(a, cor_twist(np.vstack([cor, cor]), [-1, 1])).tolist() == ["I", "I"]
    inside = c + [0.0, (-1.0 if below else 1.0) * 0.5 * r]
    assert "I" not in classify(a, cor_twist(np.vstack([inside, inside]), [-1, 1])).tolist()


def cradle(top: bool, W: float = 2.0, H: float = 1.0) -> Assembly:
    """The rectangle held by frictionless point contacts at the midpoints of its bottom, left
    and right edges (and, with ``top``, its top edge): every contact force passes through the
    CM, so the generatable forces through the CM are f_y >= 0 (any f_y with ``top``)."""
    o = OFFSET
    block = Part("block", o + np.array([[-W / 2, 0], [W / 2, 0], [W / 2, H], [-W / 2, H]]),
                 mass=2.0, mu_support=0.3)
    contacts = [Contact(0, PUSHER, o + [0, 0], [0, 1]),
                Contact(0, PUSHER, o + [-W / 2, H / 2], [1, 0]),
                Contact(0, PUSHER, o + [W / 2, H / 2], [-1, 0])]
    if top:
        contacts.append(Contact(0, PUSHER, o + [0, H], [0, -1]))
    pusher = Pusher(o + np.array([[-W, -1], [W, -1], [W, H], [W / 2, H], [W / 2, 0],
                                  [-W / 2, 0], [-W / 2, H], [-W, H]]))
    return Assembly([block], pusher, contacts)


@pytest.mark.parametrize("method", ["facets", "lp"])
def test_half_plane_of_translations(method):
    """D = {d_y >= 0}: a closed half-plane, one arc of exactly pi (case 3, not antipodal)."""
    a = cradle(top=False)
    ts = stable_translations(a, method=method)
    assert ts.kind == "arc" and len(ts.intervals) == 1, ts
    lo, hi = ts.intervals[0]
    assert 0.0 <= lo < SHRINK_TOL and 0.0 <= np.pi - hi < SHRINK_TOL, ts
    ang = np.array([0.1, np.pi / 2, np.pi - 0.1, -0.1, np.pi + 0.1, 1.5 * np.pi])
    assert classify(a, translation_twist(ang)).tolist() == ["P", "P", "P", "I", "I", "I"]


@pytest.mark.parametrize("method", ["facets", "lp"])
def test_all_translations_without_force_closure(method):
    """Contact forces through the CM in every direction: every translation is P (kind
    'full') although the cone K is only 2-dimensional (no moment about the CM)."""
    a = cradle(top=True)
    ts = stable_translations(a, method=method)
    assert ts.kind == "full", ts
    ang = np.linspace(0, 2 * np.pi, 13)
    assert set(classify(a, translation_twist(ang)).tolist()) == {"P"}
    # a rotation needs a moment about the CM that no contact provides: never P
    c = a.parts[0].cm
    labels = classify(a, cor_twist(c + np.array([[5.0, 0.0], [0.0, 30.0]]), [-1, 1]))
    assert "P" not in labels.tolist()


@pytest.mark.parametrize("method", ["facets", "lp"])
def test_no_stable_translation(method):
    """One frictionless contact off the CM's vertical: its force never passes through the CM."""
    W, H = 2.0, 1.0
    block = Part("block", [[-W / 2, 0], [W / 2, 0], [W / 2, H], [-W / 2, H]], mass=1.0,
                 mu_support=0.5)
    a = Assembly([block], Pusher([[-W, -1], [W, -1], [W, 0], [-W, 0]]),
                 [Contact(0, PUSHER, [-W / 2, 0], [0, 1])])
    ts = stable_translations(a, method=method)
    assert ts.kind == "empty" and ts.intervals == ()
    assert set(classify(a, translation_twist(np.linspace(0, 6, 7))).tolist()) == {"I"}
