"""Animations: ``path.gif``, ``path.html`` and ``sim.gif`` (Pillow, no external binary).

Frame counts are bounded and as asked, files are real GIFs of the reported size, the same
input gives the same bytes, and the drift exaggeration is exact (analytic check).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from stable_transport import animation as sa
from stable_transport import se2
from stable_transport.model import polygon_centroid
from stable_transport.planners import animation as an
from stable_transport.planners.plan import plan
from stable_transport.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def planned():
    sc = load_scenario(ROOT / "scenarios" / "open_floor.yaml")
    return sc, plan(sc, planner="rrt", time_limit=60, seed=1, steps=1000).trajectory


def test_path_gif_frames_size_and_bytes(planned, tmp_path):
    sc, traj = planned
    a = an.write_path_gif(tmp_path / "a.gif", traj, sc, max_frames=24)
    an.write_path_gif(tmp_path / "b.gif", traj, sc, max_frames=24)
    assert a.frames == 24 and a.bytes == (tmp_path / "a.gif").stat().st_size > 0
    assert (tmp_path / "a.gif").read_bytes() == (tmp_path / "b.gif").read_bytes()
    with Image.open(a.path) as im:
        assert im.format == "GIF" and im.n_frames == 24
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(23)
        last = np.asarray(im.convert("RGB"))
    assert (first != last).any()  # the assembly moved
    assert "24 frames" in a.describe()


def test_frames_follow_the_path(planned):
    _, traj = planned
    fr = an.path_frames(traj, 50)
    assert fr["t"][0] == 0 and fr["t"][-1] == pytest.approx(traj.duration)
    np.testing.assert_allclose(fr["poses"][0], traj.start, atol=1e-12)
    np.testing.assert_allclose(fr["poses"][-1], traj.end, atol=1e-9)
    assert set(fr["label"]) == {"P"}


def test_frame_count_is_bounded(planned, tmp_path):
    sc, traj = planned
    with pytest.raises(ValueError, match="max_frames"):
        an.write_path_gif(tmp_path / "x.gif", traj, sc, max_frames=sa.MAX_FRAMES + 1)


def test_path_html_is_self_contained(planned, tmp_path):
    sc, traj = planned
    info = an.write_path_html(tmp_path / "path.html", traj, sc, max_frames=100)
    text = info.path.read_text()
    assert info.frames == 100 and info.bytes < 60_000
    assert "<svg" in text and "<script>" in text
    assert not re.search(r"https?://|<script src|<link|@import", text)  # no network
    frames = json.loads(re.search(r"const F=(\[.*?\]);", text).group(1))
    assert len(frames) == 100
    t, x, y, deg, seg = frames[0]
    assert (t, x, y, deg, seg) == pytest.approx((0, *traj.start[:2],
                                                 math.degrees(traj.start[2]), 0))


def _synthetic_run(assembly, T=40):
    """The pusher translates along x; part 1 slides 0.3 units along y and turns 0.02 rad."""
    n = assembly.n_parts
    times = np.linspace(0, 2, T)
    pusher = np.column_stack([10 * times, np.zeros(T), np.full(T, 0.3)])
    rel = np.zeros((T, n, 3))
    rel[:, -1, 1] = 0.3 * times / 2
    rel[:, -1, 2] = 0.02 * times / 2
    parts = se2.compose(pusher[:, None, :], rel)
    drift = np.zeros((T, n))
    drift[:, -1] = np.abs(rel[:, -1, 1]) + 0.02 * times / 2 * 10
    return times, pusher, parts, drift, rel


def test_sim_gif_frames_and_bytes(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "experiment.yaml")
    times, pusher, parts, drift, _ = _synthetic_run(sc.assembly)
    kw = dict(drift_threshold=0.34, units="cm", title="synthetic", max_frames=12)
    a = sa.write_sim_gif(tmp_path / "a.gif", sc.assembly, times, pusher, parts, drift, **kw)
    sa.write_sim_gif(tmp_path / "b.gif", sc.assembly, times, pusher, parts, drift, **kw)
    assert a.frames == 12 and a.bytes == (tmp_path / "a.gif").stat().st_size
    assert (tmp_path / "a.gif").read_bytes() == (tmp_path / "b.gif").read_bytes()
    with Image.open(a.path) as im:
        assert im.n_frames == 12
    with pytest.raises(ValueError, match="one column per part"):
        sa.write_sim_gif(tmp_path / "c.gif", sc.assembly, times, pusher, parts[:, :1],
                         drift, max_frames=4)


def test_drift_exaggeration_is_exact():
    sc = load_scenario(ROOT / "scenarios" / "experiment.yaml")
    times, pusher, parts, _, rel = _synthetic_run(sc.assembly)
    polys = [np.asarray(p.polygon, float) for p in sc.assembly.parts]
    np.testing.assert_allclose(sa.exaggerated_part_poses(pusher, parts, polys, 1.0), parts,
                               atol=1e-12)
    k = 7.0
    shown = sa.exaggerated_part_poses(pusher, parts, polys, k)
    got = se2.relative(pusher[:, None, :], shown)[:, -1]  # in the pusher frame
    c = polygon_centroid(polys[-1])
    cen_true = se2.apply(rel[:, -1], c[None])[:, 0]
    cen_shown = se2.apply(got, c[None])[:, 0]
    np.testing.assert_allclose(cen_shown - cen_true[0], k * (cen_true - cen_true[0]),
                               atol=1e-9)
    np.testing.assert_allclose(got[:, 2], k * rel[:, -1, 2], atol=1e-12)
    np.testing.assert_allclose(shown[:, 0], parts[:, 0], atol=1e-12)  # the still part stays
    assert sa.default_exaggeration(0.0, 10.0) == 1.0
    assert sa.default_exaggeration(0.01, 10.0) == 50.0
    assert sa.default_exaggeration(5.0, 10.0) == 1.0
