"""The path figure ``path.png``: workspace, obstacles, assembly footprints, start and goal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.patches import Circle, Rectangle
from matplotlib.patches import Polygon as MplPolygon

from stable_transport import se2
from stable_transport.plotting import new_figure


def _draw_bodies(ax, bodies, pose, *, color, alpha, lw=0.6, zorder=2):
    for k, b in enumerate(bodies):
        pts = se2.apply(pose, b)
        ax.add_patch(MplPolygon(pts, closed=True, facecolor=color if k else "0.35",
                                edgecolor="k", alpha=alpha, lw=lw, zorder=zorder))


def _draw_footprints(ax, bodies, poses, *, color, alpha, lw=0.6, zorder=2):
    """The assembly at every pose of ``poses``, as two collections (pusher, parts): the
    drawing cost hardly grows with the number of footprints."""
    poses = np.asarray(poses, float).reshape(-1, 3)
    for group, face in ((bodies[:1], "0.35"), (bodies[1:], color)):
        polys = [se2.apply(p, b) for p in poses for b in group]
        if polys:
            ax.add_collection(PolyCollection(polys, closed=True, facecolors=face,
                                             edgecolors="k", alpha=alpha, linewidths=lw,
                                             zorder=zorder))


_WARM: list = []
PNG_COMPRESSION = 1
"""zlib level of ``path.png``: the figure is written inside the time limit, and level 1 is
several times faster than the default 6 for a slightly larger file."""


def warm_up() -> None:
    """Draw a tiny figure once (font and renderer set-up), so a timed plot does not pay it."""
    if _WARM:
        return
    fig = new_figure(figsize=(1, 1))
    ax = fig.subplots()
    ax.set_title("x")
    ax.plot([0, 1], [0, 1], label="x")
    ax.legend()
    fig.canvas.draw()
    _WARM.append(True)


def plot_path(path, *, workspace, obstacles, bodies, start, goal, poses=None,
              footprints=None, title: str = "", goal_tolerance: float | None = None) -> Path:
    """Write the path figure (:func:`path_figure`) to ``path`` (PNG) and return it; ``path``
    may be a binary file object (the planner's start-up measure of the figure's cost)."""
    fig = path_figure(workspace=workspace, obstacles=obstacles, bodies=bodies, start=start,
                      goal=goal, poses=poses, footprints=footprints, title=title,
                      goal_tolerance=goal_tolerance)
    out = path if hasattr(path, "write") else Path(path)
    fig.savefig(out, dpi=110, format="png", metadata={"Software": None},
                pil_kwargs={"compress_level": PNG_COMPRESSION})
    return out


def path_figure(*, workspace, obstacles, bodies, start, goal, poses=None, footprints=None,
                title: str = "", goal_tolerance: float | None = None):
    """The path figure, a matplotlib ``Figure`` (shown as is in a notebook).

    ``bodies`` are the pusher's then the parts' polygons in the assembly frame; ``poses``
    (N, 3) the sampled path of the frame origin; ``footprints`` (M, 3) the poses at which to
    draw the assembly (default: about 12 along ``poses``).
    """
    ws = np.asarray(workspace, dtype=float)
    fig = new_figure(figsize=(8, 8 * (ws[1, 1] - ws[0, 1]) / max(ws[1, 0] - ws[0, 0], 1e-9)
                              if ws[1, 0] > ws[0, 0] else 8))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.05, top=0.95)  # fixed margins: one
    ax = fig.subplots()  # draw at savefig (a tight bounding box would draw twice)
    ax.add_patch(Rectangle(ws[0], *(ws[1] - ws[0]), fill=False, lw=1.5, edgecolor="k"))
    if len(obstacles):  # one collection: drawing cost stays small on maps of many obstacles
        ax.add_collection(PolyCollection([np.asarray(o, float) for o in obstacles],
                                         facecolors="0.6", edgecolors="0.2", zorder=1))
    if poses is not None and len(poses):
        poses = np.asarray(poses)
        if footprints is None:
            idx = np.unique(np.linspace(0, len(poses) - 1, 12).round().astype(int))
            footprints = poses[idx]
        _draw_footprints(ax, bodies, footprints, color="tab:blue", alpha=0.25)
        ax.plot(poses[:, 0], poses[:, 1], "-", color="tab:blue", lw=1.2, zorder=3,
                label="path of the assembly frame")
    _draw_bodies(ax, bodies, start, color="tab:green", alpha=0.7, zorder=4)
    _draw_bodies(ax, bodies, goal, color="tab:red", alpha=0.5, zorder=4)
    ax.plot(*np.asarray(start)[:2], "o", color="tab:green", label="start", zorder=5)
    ax.plot(*np.asarray(goal)[:2], "*", color="tab:red", ms=12, label="goal", zorder=5)
    if goal_tolerance:
        ax.add_patch(Circle(np.asarray(goal)[:2], goal_tolerance, fill=False,
                            edgecolor="tab:red", ls="--", zorder=5))
    pad = 0.02 * float(max(ws[1] - ws[0]))
    ax.set_xlim(ws[0, 0] - pad, ws[1, 0] + pad)
    ax.set_ylim(ws[0, 1] - pad, ws[1, 1] + pad)
    ax.set_aspect("equal")
    ax.legend(loc="upper left", fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    return fig
