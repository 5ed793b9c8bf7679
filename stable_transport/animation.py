"""Animated GIFs of a push, and ``sim.gif``: a MuJoCo run with the parts' drift exaggerated.

:func:`write_sim_gif` draws the physics run from a camera that follows the assembly, each
part's drift in the pusher frame exaggerated ``k`` times (about its centroid; ``k`` printed on
the frame), beside the drift curves with their threshold and a moving time cursor. The plan's
``path.gif`` and ``path.html`` are in :mod:`stable_transport.planners.animation`, on the same
machinery
(:func:`render_gif`).

GIFs are drawn with matplotlib (Agg) and written with Pillow (no external binary). The frame
count is bounded (``max_frames``, at most :data:`MAX_FRAMES`); frames sample the run at
uniform times; only the moving artists are redrawn per frame (blitting on the Agg canvas).
Every frame is quantised to one shared palette without dithering, which keeps files small and
the bytes identical for the same input (Agg rendering and Pillow's GIF encoder are
deterministic; checked by ``tests/test_animation.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import se2
from .model import polygon_centroid

MAX_FRAMES = 400
"""Hard upper bound on the frames of any animation."""
DEFAULT_FRAMES = 160
SIM_FRAMES = 120
PALETTE_COLOURS = 96


@dataclass(frozen=True)
class AnimationInfo:
    """What was written: the file, its frame count and size in bytes, and the frame rate."""

    path: Path
    frames: int
    bytes: int
    fps: float

    def describe(self) -> str:
        return (f"{self.path} ({self.frames} frames at {self.fps:g} fps, "
                f"{self.bytes / 1024:.0f} KiB)")


# --- shared machinery ------------------------------------------------------------------------

def frame_count(max_frames: int, natural: int) -> int:
    """Frames of an animation: ``natural`` (the run's samples), at most ``max_frames``."""
    if not (isinstance(max_frames, (int, np.integer)) and 2 <= max_frames <= MAX_FRAMES):
        raise ValueError(f"max_frames must be a whole number from 2 to {MAX_FRAMES}, "
                         f"got {max_frames!r}")
    return int(max(2, min(max_frames, natural)))


def render_gif(path, fig, animated, update, n: int, fps: float) -> AnimationInfo:
    """Render ``n`` frames and write them as a GIF with Pillow.

    The figure is drawn once without the ``animated`` artists; each frame restores that
    background, lets ``update(j)`` move the artists and draws only them (matplotlib's
    blitting: a full redraw per frame costs ~10x more). Frames are quantised to one palette
    taken from the first, middle and last frames, without dithering.
    """
    from PIL import Image  # noqa: PLC0415

    out = Path(path)
    for a in animated:
        a.set_animated(True)
    canvas = fig.canvas
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def frame(j: int):
        canvas.restore_region(background)
        update(j)
        for a in animated:
            fig.draw_artist(a)
        return Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())

    picks = sorted({0, n // 2, n - 1})
    samples = [frame(j) for j in picks]
    w, h = samples[0].size
    mosaic = Image.new("RGB", (w, h * len(samples)))
    for i, im in enumerate(samples):
        mosaic.paste(im, (0, i * h))
    palette = mosaic.quantize(PALETTE_COLOURS, method=Image.Quantize.MEDIANCUT,
                              dither=Image.Dither.NONE)
    frames = [frame(j).quantize(palette=palette, dither=Image.Dither.NONE)
              for j in range(n)]
    frames[0].save(out, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(round(1000 / fps)), loop=0, optimize=False)
    return AnimationInfo(path=out, frames=n, bytes=out.stat().st_size, fps=fps)


# --- the physics run -----------------------------------------------------------------------------

def exaggerated_part_poses(pusher, parts, polygons, k: float) -> np.ndarray:
    """Part poses (T, n, 3) with each part's drift in the pusher frame scaled by ``k``.

    Drift is taken about the part's centroid ``c``: its centroid's displacement and its
    rotation relative to the pusher since the first sample are multiplied by ``k``; the part
    is drawn rigidly there. ``k = 1`` gives back ``parts``.
    """
    pusher = np.asarray(pusher, float)
    parts = np.asarray(parts, float)
    rel = se2.relative(pusher[:, None, :], parts)  # (T, n, 3) part poses in the pusher frame
    out = np.empty_like(parts)
    for i, poly in enumerate(polygons):
        c = polygon_centroid(poly)
        cen = se2.apply(rel[:, i], c[None])[:, 0]  # centroid in the pusher frame, (T, 2)
        th0 = rel[0, i, 2]
        th = th0 + k * se2.wrap(rel[:, i, 2] - th0)
        ck = cen[0] + k * (cen - cen[0])
        cs, sn = np.cos(th), np.sin(th)
        origin = ck - np.stack([cs * c[0] - sn * c[1], sn * c[0] + cs * c[1]], axis=-1)
        out[:, i] = se2.compose(pusher, np.column_stack([origin, th]))
    return out


def default_exaggeration(max_drift: float, size: float) -> float:
    """``k`` that makes the largest drift about a tenth of the assembly size, within 1..50."""
    if not (max_drift > 0 and size > 0):
        return 1.0
    return float(np.clip(0.1 * size / max_drift, 1.0, 50.0))


def write_sim_gif(path, assembly, times, pusher, parts, drift, *,
                  drift_threshold: float | None = None, part_names=None,
                  exaggerate: float | None = None, units: str | None = None, title: str = "",
                  max_frames: int = SIM_FRAMES, fps: float = 20.0, dpi: float = 72.0
                  ) -> AnimationInfo:
    """Animate a MuJoCo run (:class:`stable_transport.simulation.SimResult` arrays: ``times``
    (T,), ``pusher`` (T, 3), ``parts`` (T, n, 3); ``drift`` (T, n) from its ``Outcome``) and
    write it as a GIF: the followed top view with drift exaggerated ``exaggerate`` times
    (default :func:`default_exaggeration`), and the drift curves with ``drift_threshold``.
    """
    import matplotlib  # noqa: PLC0415
    from matplotlib.patches import Polygon as MplPolygon  # noqa: PLC0415

    from .plotting import new_figure  # noqa: PLC0415

    times = np.asarray(times, float)
    pusher = np.asarray(pusher, float).reshape(-1, 3)
    parts = np.asarray(parts, float).reshape(len(times), -1, 3)
    drift = np.asarray(drift, float).reshape(len(times), -1)
    polys = [np.asarray(p.polygon, float) for p in assembly.parts]
    if not (len(times) == len(pusher) == len(parts) == len(drift) >= 1):
        raise ValueError("times, pusher, parts and drift need the same number of samples")
    if parts.shape[1] != len(polys) or drift.shape[1] != len(polys):
        raise ValueError(f"parts and drift need one column per part ({len(polys)})")
    names = list(part_names) if part_names is not None else [p.name for p in assembly.parts]
    pts = np.vstack(polys + [np.asarray(assembly.pusher.polygon, float)])
    size = float(np.max(np.ptp(pts, axis=0)))
    max_drift = float(np.nanmax(drift)) if drift.size else 0.0
    k = float(exaggerate) if exaggerate is not None else default_exaggeration(max_drift, size)
    n = frame_count(max_frames, len(times))
    idx = np.unique(np.linspace(0, len(times) - 1, n).round().astype(int))
    n = len(idx)
    shown = exaggerated_part_poses(pusher, parts, polys, k)
    centre = pts.mean(axis=0)
    half = 1.0 * size
    u = f" {units}" if units else ""

    fig = new_figure(figsize=(8.6, 4.2), dpi=dpi)
    ax, bx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.0, 1.15]})
    colours = [matplotlib.colormaps["tab10"](i % 10) for i in range(len(polys))]
    ax.set_aspect("equal")
    ax.set_xticks([])  # the camera follows the assembly: no fixed axes to label
    ax.set_yticks([])
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_xlabel(f"drift exaggerated x{k:.3g} (dotted: parts held rigidly)\n"
                  f"view {2 * half:.3g}{u} wide, following the assembly", fontsize=8)
    trail, = ax.plot([], [], "--", color="0.5", lw=0.8)
    push_patch = ax.add_patch(MplPolygon(se2.apply(pusher[0], assembly.pusher.polygon),
                                         closed=True, fc="0.55", ec="k", lw=0.6, zorder=3))
    nominal = [ax.add_patch(MplPolygon(se2.apply(pusher[0], p), closed=True, fill=False,
                                       ec=colours[i], ls=":", lw=0.8, zorder=2))
               for i, p in enumerate(polys)]
    moving = [ax.add_patch(MplPolygon(se2.apply(shown[0, i], p), closed=True, fc=colours[i],
                                      ec="k", lw=0.6, alpha=0.8, zorder=4))
              for i, p in enumerate(polys)]
    label = ax.text(0.01, 0.01, "", transform=ax.transAxes, va="bottom", ha="left", fontsize=7,
                    family="monospace", bbox={"fc": "white", "ec": "0.6", "alpha": 0.85})
    ax.set_title(title, fontsize=9)
    for i, name in enumerate(names):
        bx.plot(times, drift[:, i], color=colours[i], label=f"{name} drift")
    if drift_threshold is not None:
        bx.axhline(drift_threshold, color="r", ls=":", label="threshold")
    cursor = bx.axvline(times[0], color="k", lw=0.8)
    bx.set_xlabel("time since push start (s)")
    bx.set_ylabel("vertex drift in the pusher frame" + (f" ({units})" if units else ""))
    bx.legend(loc="upper left", fontsize=8)
    bx.grid(alpha=0.3)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    rel0 = se2.relative(pusher[0][None, None, :], parts[0][None])[0]  # nominal relative poses

    def update(j: int) -> None:
        s = idx[j]
        for i, p in enumerate(polys):
            moving[i].set_xy(se2.apply(shown[s, i], p))
            nominal[i].set_xy(se2.apply(se2.compose(pusher[s], rel0[i]), p))
        push_patch.set_xy(se2.apply(pusher[s], assembly.pusher.polygon))
        trail.set_data(pusher[: s + 1, 0], pusher[: s + 1, 1])
        c = se2.apply(pusher[s], centre[None])[0]
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
        cursor.set_xdata([times[s], times[s]])
        lines = [f"t = {times[s]:6.2f} s"] + [
            f"{nm[:10]:<10} drift {drift[s, i]:.3g}{u}" for i, nm in enumerate(names)]
        if drift_threshold is not None:
            lines.append(f"threshold {drift_threshold:.3g}{u}")
        label.set_text("\n".join(lines))

    return render_gif(path, fig, [trail, *nominal, push_patch, *moving, cursor, label], update,
                       n, fps)


__all__ = ["MAX_FRAMES", "AnimationInfo", "default_exaggeration",
           "exaggerated_part_poses", "frame_count", "render_gif", "write_sim_gif"]
