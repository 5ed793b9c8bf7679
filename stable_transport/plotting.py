"""Figures: COR maps (Figs. 9 and 11) and the unit velocity sphere (Figs. 10 and 12).

Plotting is kept apart from the mechanics: these functions only draw what
:mod:`stable_transport.twist_map` computed. Figures are built on
:class:`matplotlib.figure.Figure` directly (no pyplot state, safe under Agg and on machines
without a display); :func:`save_figure` writes a PNG.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib.colors as mcolors
import mpl_toolkits.mplot3d  # noqa: F401  (registers the "3d" projection)
import numpy as np
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrow, Patch, Polygon, Wedge

from .model import Assembly
from .twist_map import CorMap, SpherePoints, assembly_bounds

LABEL_COLORS = {"P": "#2ca02c", "U": "#f2c94c", "I": "#d9d9d9"}
LABEL_NAMES = {"P": "P (stable for every support distribution)",
               "U": "U (undecided)",
               "I": "I (stable for no support distribution)"}
SENSE_NAMES = {-1: "clockwise CORs", 1: "counter-clockwise CORs"}
SENSE_COLORS = {-1: "#1f77b4", 1: "#ff7f0e"}
PUSHER_COLOR = "#555555"
PART_COLOR = "#9ecae1"
TRANSLATION_COLOR = "#6a1b9a"


def _rect_verts(cells: np.ndarray) -> np.ndarray:
    """(K, 4) rows x0, y0, x1, y1 -> (K, 4, 2) rectangle vertices."""
    x0, y0, x1, y1 = cells.T
    return np.stack([np.column_stack([x0, y0]), np.column_stack([x1, y0]),
                     np.column_stack([x1, y1]), np.column_stack([x0, y1])], axis=1)


def draw_assembly(ax, assembly: Assembly, *, contacts: bool = True) -> None:
    """The pusher (dark), the parts (light, CM marked) and the pushing contacts."""
    ax.add_patch(Polygon(assembly.pusher.polygon, closed=True, facecolor=PUSHER_COLOR,
                         edgecolor="black", linewidth=0.8, zorder=3))
    for part in assembly.parts:
        ax.add_patch(Polygon(part.polygon, closed=True, facecolor=PART_COLOR,
                             edgecolor="black", linewidth=0.8, zorder=3))
    cms = assembly.cms
    ax.plot(cms[:, 0], cms[:, 1], "k+", markersize=7, zorder=4)
    if contacts and assembly.contacts:
        pts = np.array([c.point for c in assembly.contacts])
        ax.plot(pts[:, 0], pts[:, 1], "o", color="crimson", markersize=2.5, zorder=5)


def draw_translations(ax, translations, center: np.ndarray, length: float) -> None:
    """Stable translation directions as arrows (and a wedge for an arc) from ``center``."""
    kind = getattr(translations, "kind", "empty")
    intervals = getattr(translations, "intervals", ())
    style = dict(color=TRANSLATION_COLOR, width=0.012 * length, head_width=0.08 * length,
                 head_length=0.1 * length, length_includes_head=True, zorder=6)
    if kind == "full":
        ax.add_patch(Wedge(center, length, 0, 360, color=TRANSLATION_COLOR, alpha=0.18,
                           zorder=5))
        return
    for a, b in intervals:
        if b > a:
            ax.add_patch(Wedge(center, length, math.degrees(a), math.degrees(b),
                               color=TRANSLATION_COLOR, alpha=0.18, zorder=5))
        for t in {a, b}:
            ax.add_patch(FancyArrow(center[0], center[1], length * math.cos(t),
                                    length * math.sin(t), **style))


def plot_cor_map(cor_map: CorMap, assembly: Assembly, ax: Sequence | None = None, *,
                 margin: bool = False, units: str | None = None,
                 title: str | None = None) -> Figure:
    """Fig. 9/11 style: P/U/I COR regions, clockwise and counter-clockwise side by side.

    ``ax`` is an optional pair of Axes (cw, ccw). With ``margin=True`` the P cells are shaded by
    the classifier's margin (a colorbar is added; infinite margins take the top colour).
    The stable translation directions are drawn as arrows from the assembly's centre.
    """
    if ax is None:
        fig = Figure(figsize=(13, 6), layout="constrained")
        axes = fig.subplots(1, 2, sharex=True, sharey=True)
    else:
        axes = list(ax)
        if len(axes) != 2:
            raise ValueError("plot_cor_map draws two panels (cw, ccw): pass two Axes")
        fig = axes[0].figure
    region = cor_map.settings.region
    size = cor_map.settings.size
    center = assembly_bounds(assembly).mean(axis=0)
    labels = cor_map.cell_label
    senses = cor_map.cell_sense
    verts = _rect_verts(cor_map.cells)
    norm = None
    if margin:
        m = cor_map.cell_margin[labels == "P"]
        finite = m[np.isfinite(m)]
        vmax = float(finite.max()) if finite.size else 1.0
        vmax = vmax if vmax > 0 else 1.0
        norm = mcolors.Normalize(vmin=-0.3 * vmax, vmax=vmax)  # the smallest margins still green
    mappable = None
    for a, sense in zip(axes, (-1, 1), strict=True):
        sel = senses == sense
        colors = np.array([mcolors.to_rgba(LABEL_COLORS[x]) for x in labels[sel]]).reshape(-1, 4)
        a.add_collection(PolyCollection(verts[sel], facecolors=colors, edgecolors="none",
                                        zorder=1))
        if margin:
            p = sel & (labels == "P")
            mvals = np.nan_to_num(cor_map.cell_margin[p], posinf=norm.vmax, neginf=0.0)
            pc = PolyCollection(verts[p], array=mvals, cmap="Greens", norm=norm,
                                edgecolors="none", zorder=2)
            a.add_collection(pc)
            mappable = pc
        draw_assembly(a, assembly)
        draw_translations(a, cor_map.translations, center, 0.6 * size)
        a.set_xlim(region[0, 0], region[1, 0])
        a.set_ylim(region[0, 1], region[1, 1])
        a.set_aspect("equal")
        a.set_title(SENSE_NAMES[sense])
        unit = f" [{units}]" if units else ""
        a.set_xlabel(f"COR x{unit}")
        a.set_ylabel(f"COR y{unit}")
    handles = [Patch(color=LABEL_COLORS[k], label=LABEL_NAMES[k]) for k in ("P", "U", "I")]
    handles += [Patch(facecolor=PUSHER_COLOR, edgecolor="black", label="pusher"),
                Patch(facecolor=PART_COLOR, edgecolor="black", label="part"),
                Patch(color=TRANSLATION_COLOR, alpha=0.6, label="stable translations")]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), fontsize="small")
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes), shrink=0.7, label="margin of P CORs")
    if title:
        fig.suptitle(title)
    return fig


def plot_sphere(points: SpherePoints, ax=None, *, title: str | None = None) -> Figure:
    """The unit velocity sphere vx^2 + vy^2 + (l w)^2 = 1 with the P twists (Fig. 10).

    Rotations are dots coloured by sense; P translations are drawn on the equator.
    """
    if ax is None:
        fig = Figure(figsize=(7, 7), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    else:
        fig = ax.figure
    u = np.linspace(0, 2 * np.pi, 37)
    v = np.linspace(0, np.pi, 19)
    ax.plot_wireframe(np.outer(np.cos(u), np.sin(v)), np.outer(np.sin(u), np.sin(v)),
                      np.outer(np.ones_like(u), np.cos(v)), color="0.85", linewidth=0.4)
    ax.plot(np.cos(u), np.sin(u), np.zeros_like(u), color="0.4", linestyle="--", linewidth=0.8,
            label="equator (translations)")
    for sense in (-1, 1):
        sel = points.sense == sense
        if sel.any():
            p = points.points[sel]
            ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=6, color=SENSE_COLORS[sense],
                       depthshade=False, label=f"P, {SENSE_NAMES[sense]}")
    if len(points.equator):
        e = points.equator
        ax.scatter(e[:, 0], e[:, 1], e[:, 2], s=10, color=TRANSLATION_COLOR, depthshade=False,
                   label="P translations")
    ax.set_xlabel("$v_x$")
    ax.set_ylabel("$v_y$")
    ax.set_zlabel(rf"$\ell\omega$  ($\ell$ = {points.length_scale:.4g})")
    ax.set_xlim(-1, 1)
    ax.set_ylim(-1, 1)
    ax.set_zlim(-1, 1)
    ax.set_box_aspect((1, 1, 1))
    ax.legend(loc="upper left", fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def save_figure(fig: Figure, path: str | Path, *, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (PNG by suffix) and return the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi, metadata={"Software": None} if path.suffix == ".png" else None)
    return path
