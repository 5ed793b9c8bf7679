"""Adaptive COR maps (Section VI) and the velocity sphere (Fig. 10)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import stable_transport.twist_map as tm
from stable_transport.labels import TranslationSet, analyze
from stable_transport.model import PUSHER, Assembly, Contact, Part, Pusher
from stable_transport.twist import cor_twist, twist_cor


def block_assembly(mu: float = 0.5) -> Assembly:
    block = Part("block", [[0, 0], [400, 0], [400, 100], [0, 100]], mass=1.0, mu_support=0.3)
    fence = Pusher([[-50, -20], [450, -20], [450, 0], [-50, 0]])
    contacts = [Contact(0, PUSHER, [0, 0], [0, 1], mu), Contact(0, PUSHER, [400, 0], [0, 1], mu)]
    return Assembly([block], fence, contacts, gravity=9810.0)


# --- a stand-in classifier with analytic regions, to test the grid on its own ---------------

@dataclass(frozen=True)
class _Result:
    labels: np.ndarray
    margin: np.ndarray


class DiskClassifier:
    """ccw: P inside a disk of radius R1 about C, U in the ring out to R2, I outside.
    cw: P on the half plane x > X0, I elsewhere. Records every batch size."""

    C = np.array([130.0, -40.0])
    R1, R2, X0 = 300.0, 420.0, 210.0

    def __init__(self):
        self.calls: list[int] = []

    def labels(self, cor, sense):
        d = np.linalg.norm(cor - self.C, axis=1)
        ccw = np.where(d < self.R1, "P", np.where(d < self.R2, "U", "I"))
        cw = np.where(cor[:, 0] > self.X0, "P", "I")
        return np.where(sense > 0, ccw, cw), np.where(sense > 0, self.R1 - d,
                                                      cor[:, 0] - self.X0)

    def __call__(self, assembly, twists, *, method="facets"):
        cor, sense = twist_cor(twists)
        self.calls.append(len(twists))
        lab, m = self.labels(cor, sense)
        return _Result(labels=lab.astype("<U1"), margin=m)


@pytest.fixture
def fake(monkeypatch):
    f = DiskClassifier()
    monkeypatch.setattr(tm, "analyze", f)
    monkeypatch.setattr(tm, "stable_translations",
                        lambda a: TranslationSet("arc", ((1.0, 2.0),)))
    return f


REGION = np.array([[-800.0, -700.0], [1200.0, 900.0]])


def _neighbour_pairs(m: tm.CorMap):
    """Pairs of leaf cells (same sense) sharing a piece of an edge."""
    c, s = m.cells, m.cell_sense
    eps = 1e-9 * m.settings.size
    same = s[:, None] == s[None, :]
    xs_touch = (np.abs(c[:, None, 2] - c[None, :, 0]) < eps)
    y_overlap = (np.minimum(c[:, None, 3], c[None, :, 3])
                 - np.maximum(c[:, None, 1], c[None, :, 1])) > eps
    ys_touch = (np.abs(c[:, None, 3] - c[None, :, 1]) < eps)
    x_overlap = (np.minimum(c[:, None, 2], c[None, :, 2])
                 - np.maximum(c[:, None, 0], c[None, :, 0])) > eps
    return np.argwhere(same & ((xs_touch & y_overlap) | (ys_touch & x_overlap)))


def test_leaves_tile_the_region_once_per_sense(fake):
    m = tm.cor_map(block_assembly(), region=REGION, resolution=25.0)
    area = np.prod(REGION[1] - REGION[0])
    w = (m.cells[:, 2] - m.cells[:, 0]) * (m.cells[:, 3] - m.cells[:, 1])
    for s in (-1, 1):
        assert w[m.cell_sense == s].sum() == pytest.approx(area, rel=1e-12)
    assert np.all(m.cells[:, :2] >= REGION[0] - 1e-9)
    assert np.all(m.cells[:, 2:] <= REGION[1] + 1e-9)
    # no overlaps: paint each sense on the finest grid and count
    dx, dy = m.settings.cell
    assert dx <= 25.0 and dy <= 25.0
    for s in (-1, 1):
        c = m.cells[m.cell_sense == s]
        i0 = np.rint((c[:, 0] - REGION[0, 0]) / dx).astype(int)
        i1 = np.rint((c[:, 2] - REGION[0, 0]) / dx).astype(int)
        j0 = np.rint((c[:, 1] - REGION[0, 1]) / dy).astype(int)
        j1 = np.rint((c[:, 3] - REGION[0, 1]) / dy).astype(int)
        cover = np.zeros((i1.max(), j1.max()), dtype=int)
        for a, b, c_, d in zip(i0, i1, j0, j1, strict=True):
            cover[a:b, c_:d] += 1
        assert np.all(cover == 1)


def test_each_leaf_is_labelled_at_its_centre(fake):
    m = tm.cor_map(block_assembly(), region=REGION, resolution=25.0)
    centre = (m.cells[:, :2] + m.cells[:, 2:]) / 2
    np.testing.assert_allclose(m.cor[m.cell_sample], centre)
    lab, margin = fake.labels(m.cor, m.sense)
    np.testing.assert_array_equal(m.label, lab)
    np.testing.assert_allclose(m.margin, margin)


def test_disagreeing_neighbours_are_finest_cells(fake):
    m = tm.cor_map(block_assembly(), region=REGION, resolution=25.0)
    dx, dy = m.settings.cell
    finest = np.isclose(m.cells[:, 2] - m.cells[:, 0], dx)
    pairs = _neighbour_pairs(m)
    differ = m.cell_label[pairs[:, 0]] != m.cell_label[pairs[:, 1]]
    assert differ.any()
    assert np.all(finest[pairs[differ, 0]]) and np.all(finest[pairs[differ, 1]])
    # and the grid really is adaptive: far fewer samples than the uniform finest grid
    n_uniform = 2 * np.prod(np.rint((REGION[1] - REGION[0]) / m.settings.cell))
    assert len(m.label) < 0.4 * n_uniform
    assert (~finest).any()


def test_region_areas_match_the_analytic_regions(fake):
    m = tm.cor_map(block_assembly(), region=REGION, resolution=20.0)
    a = m.area()
    f = DiskClassifier
    per = 2 * math.pi * f.R2  # boundary lengths bound the error: half a cell along each
    tol = per * 20.0
    assert a[1]["P"] == pytest.approx(math.pi * f.R1**2, abs=tol)
    assert a[1]["U"] == pytest.approx(math.pi * (f.R2**2 - f.R1**2), abs=2 * tol)
    assert a[-1]["P"] == pytest.approx((REGION[1, 0] - f.X0) * (REGION[1, 1] - REGION[0, 1]),
                                       abs=(REGION[1, 1] - REGION[0, 1]) * 20.0)
    assert a[-1]["U"] == 0.0


def test_one_batched_call_per_level_and_progress(fake):
    seen = []
    m = tm.cor_map(block_assembly(), region=REGION, resolution=25.0,
                   progress=lambda d, t: seen.append((d, t)))
    # one call per round; a split can expose a new disagreement with a big neighbour, so a
    # few catch-up rounds may follow the levels
    assert len(fake.calls) == len(seen) <= 2 * m.settings.levels + 1
    assert sum(fake.calls) == len(m.label)
    done = [d for d, _ in seen]
    assert done == sorted(done) and seen[-1] == (len(m.label), len(m.label))
    # the first call holds the coarse grid of both senses
    n0 = np.ceil((REGION[1] - REGION[0]) / (25.0 * 2**m.settings.levels) - 1e-9)
    assert fake.calls[0] == 2 * int(np.prod(n0))


def test_counts_and_determinism(fake):
    m1 = tm.cor_map(block_assembly(), region=REGION, resolution=30.0)
    m2 = tm.cor_map(block_assembly(), region=REGION, resolution=30.0)
    for f in ("cor_x", "cor_y", "sense", "label", "margin", "cells", "cell_sample"):
        np.testing.assert_array_equal(getattr(m1, f), getattr(m2, f))
    c = m1.counts()
    assert sum(sum(v.values()) for v in c.values()) == len(m1.label)
    assert c[-1]["U"] == 0


def test_default_region_and_resolution():
    a = block_assembly()
    lo, hi = tm.assembly_bounds(a)
    np.testing.assert_allclose([lo, hi], [[-50, -20], [450, 100]])
    assert tm.assembly_size(a) == 500
    assert tm.default_resolution(a) == 25.0  # the paper's resolution at the paper's scale
    np.testing.assert_allclose(tm.default_region(a), [[-800, -770], [1200, 850]])


def test_bad_region_and_resolution_raise(fake):
    with pytest.raises(ValueError, match="region"):
        tm.cor_map(block_assembly(), region=[[0, 0], [0, 10]])
    with pytest.raises(ValueError, match="resolution"):
        tm.cor_map(block_assembly(), resolution=-1)


@settings(max_examples=25, deadline=None)
@given(w=st.floats(50, 3000), h=st.floats(50, 3000), res=st.floats(5, 200))
def test_grid_cells_never_exceed_the_resolution(w, h, res):
    levels, n0, cell = tm._grid(np.array([[0.0, 0.0], [w, h]]), res)
    assert np.all(cell <= res * (1 + 1e-12))
    np.testing.assert_allclose(n0 * 2**levels * cell, [w, h])
    assert levels == 0 or min(n0) >= tm.MIN_COARSE_CELLS


# --- sphere -----------------------------------------------------------------------------------

def test_sphere_points_latitude_and_equator(fake):
    m = tm.cor_map(block_assembly(), region=REGION, resolution=40.0)
    sp = tm.sphere_points(m)
    np.testing.assert_allclose(np.linalg.norm(sp.points, axis=1), 1.0)
    lat = np.degrees(np.arcsin(np.abs(sp.points[:, 2])))
    assert lat.max() == pytest.approx(tm.DEFAULT_LATITUDE_DEG)  # the closest P COR at 40 deg
    np.testing.assert_array_equal(np.sign(sp.points[:, 2]), sp.sense)
    assert np.all(sp.equator[:, 2] == 0)
    ang = np.arctan2(sp.equator[:, 1], sp.equator[:, 0])
    assert ang.min() == pytest.approx(1.0) and ang.max() == pytest.approx(2.0)
    # a point maps back to its COR: (vx, vy, l w) -> COR (-vy/w, vx/w)
    p = m.label == "P"
    w = sp.points[:, 2] / sp.length_scale
    np.testing.assert_allclose(np.column_stack([-sp.points[:, 1] / w, sp.points[:, 0] / w]),
                               m.cor[p], atol=1e-9)


def test_sphere_given_length_scale():
    m = _fake_map(np.array([[300.0, 400.0]]), ["P"])
    sp = tm.sphere_points(m, 500.0)
    np.testing.assert_allclose(sp.points, [[400 / 707.1067811865476, -300 / 707.1067811865476,
                                            500 / 707.1067811865476]])
    assert tm.default_length_scale(m) == pytest.approx(500 * math.tan(math.radians(40)))
    with pytest.raises(ValueError, match="length_scale"):
        tm.sphere_points(m, 0.0)


def test_sphere_without_p_uses_the_size():
    m = _fake_map(np.array([[300.0, 400.0]]), ["I"])
    assert tm.default_length_scale(m) == m.settings.size
    assert tm.sphere_points(m).points.shape == (0, 3)


EMPTY = TranslationSet("empty", ())


def _fake_map(cor, labels, translations=EMPTY):
    n = len(cor)
    settings = tm.MapSettings(region=np.array([[-1e3, -1e3], [1e3, 1e3]]), resolution=10.0,
                              cell=np.array([10.0, 10.0]), levels=0, method="facets", size=77.0)
    return tm.CorMap(cor_x=cor[:, 0], cor_y=cor[:, 1], sense=np.ones(n, dtype=int),
                     label=np.array(labels), margin=np.zeros(n), cells=np.zeros((0, 4)),
                     cell_sample=np.zeros(0, dtype=int), translations=translations,
                     settings=settings)


def test_equator_of_antipodal_and_full_sets():
    anti = TranslationSet("antipodal", ((0.5, 0.5), (0.5 + math.pi, 0.5 + math.pi)))
    sp = tm.sphere_points(_fake_map(np.zeros((0, 2)), [], anti), 1.0)
    np.testing.assert_allclose(np.arctan2(sp.equator[:, 1], sp.equator[:, 0]) % (2 * math.pi),
                               [0.5, 0.5 + math.pi])
    full = TranslationSet("full", ((0.0, 2 * math.pi),))
    assert len(tm.sphere_points(_fake_map(np.zeros((0, 2)), [], full), 1.0).equator) == 360


# --- with the real classifier -----------------------------------------------------------------

@pytest.fixture(scope="module")
def real_map():
    return tm.cor_map(block_assembly(), resolution=50.0)


def test_real_map_labels_agree_with_direct_classification(real_map):
    m = real_map
    direct = analyze(block_assembly(), cor_twist(m.cor, m.sense))
    np.testing.assert_array_equal(m.label, direct.labels)
    assert set(np.unique(m.label)) <= {"P", "U", "I"}
    tr = m.translations
    assert tr.contains(math.pi / 2)[0] and not tr.contains(-math.pi / 2)[0]


def test_real_map_coarse_cells_agree_with_a_uniform_grid(real_map):
    """Cross-check: the labels of big (unsplit) leaves hold at the finest grid inside them."""
    m = real_map
    dx, dy = m.settings.cell
    big = np.flatnonzero(m.cells[:, 2] - m.cells[:, 0] > 1.5 * dx)
    assert big.size
    pts, want, sense = [], [], []
    for k in big:
        x0, y0, x1, y1 = m.cells[k]
        gx, gy = np.meshgrid(np.arange(x0 + dx / 2, x1, dx), np.arange(y0 + dy / 2, y1, dy))
        pts.append(np.column_stack([gx.ravel(), gy.ravel()]))
        want.append(np.full(gx.size, m.cell_label[k]))
        sense.append(np.full(gx.size, m.cell_sense[k]))
    pts, want, sense = np.vstack(pts), np.concatenate(want), np.concatenate(sense)
    got = analyze(block_assembly(), cor_twist(pts, sense)).labels
    assert np.mean(got == want) > 0.99
