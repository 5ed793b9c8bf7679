"""Figures: COR maps (Figs. 9 and 11) and the unit velocity sphere (Figs. 10 and 12).

Plotting is kept apart from the mechanics: these functions only draw what
:mod:`stable_transport.twist_map` computed. Figures are built on
:class:`matplotlib.figure.Figure` directly (no pyplot state, safe under Agg and on machines
without a display); :func:`save_figure` writes a PNG.

Built for speed (issue 13: a whole ``map`` command in about a second): the label regions are
one raster per panel (the finest-cell grid, drawn with ``imshow``) instead of one patch per
cell, the layout is fixed (no constrained layout), and the sphere is projected onto a plain
2-D axes (the 3-D axes' default view, elevation 30 and azimuth -60 degrees, drawn
orthographically with its three back panes and grid), so ``mpl_toolkits.mplot3d`` is never
imported.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import matplotlib.colors as mcolors
import numpy as np
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import FancyArrow, Patch, Polygon, Wedge

from .model import Assembly
from .twist_map import LABELS, CorMap, SpherePoints, assembly_bounds

LABEL_COLORS = {"P": "#2ca02c", "U": "#f2c94c", "I": "#d9d9d9"}
LABEL_NAMES = {"P": "P (stable for every support distribution)",
               "U": "U (undecided)",
               "I": "I (stable for no support distribution)"}
SENSE_NAMES = {-1: "clockwise CORs", 1: "counter-clockwise CORs"}
SENSE_COLORS = {-1: "#1f77b4", 1: "#ff7f0e"}
PUSHER_COLOR = "#555555"
PART_COLOR = "#9ecae1"
TRANSLATION_COLOR = "#6a1b9a"
MARGIN_CMAP = mcolors.ListedColormap(
    matplotlib.colormaps["Greens"](np.linspace(0.3, 1.0, 256)), name="margin")
"""P cells by margin: the upper 70% of matplotlib's Greens, so the smallest margins stay green."""


def draw_assembly(ax, assembly: Assembly, *, contacts: bool = True) -> None:
    """The pusher (dark), the parts (light, CM marked) and the pushing contacts."""
    ax.add_patch(Polygon(assembly.pusher.polygon, closed=True, facecolor=PUSHER_COLOR,
                         edgecolor="black", linewidth=0.8, zorder=3))
    ax.add_collection(PolyCollection([p.polygon for p in assembly.parts], facecolors=PART_COLOR,
                                     edgecolors="black", linewidths=0.8, zorder=3))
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
        for t in sorted({a, b}):
            ax.add_patch(FancyArrow(center[0], center[1], length * math.cos(t),
                                    length * math.sin(t), **style))


def label_rasters(cor_map: CorMap, values=None, fill=-1):
    """Per rotation sense (cw, ccw), the finest-cell raster (ny, nx) of the leaf cells:
    label codes (index into ``twist_map.LABELS``) or, with ``values`` (one per leaf cell),
    those values; cells no leaf covers hold ``fill``. Row 0 is the bottom of the region."""
    s = cor_map.settings
    reg, cell = np.asarray(s.region, float), np.asarray(s.cell, float)
    nx, ny = (np.rint((reg[1] - reg[0]) / cell)).astype(int)
    cells = cor_map.cells
    i0 = np.rint((cells[:, 0] - reg[0, 0]) / cell[0]).astype(int)
    j0 = np.rint((cells[:, 1] - reg[0, 1]) / cell[1]).astype(int)
    i1 = np.rint((cells[:, 2] - reg[0, 0]) / cell[0]).astype(int)
    if values is None:
        code = {lab: k for k, lab in enumerate(LABELS)}
        values = np.array([code[x] for x in cor_map.cell_label.tolist()], dtype=np.int8)
    values = np.asarray(values)
    out = []
    for sense in (-1, 1):
        r = np.full((ny, nx), fill, dtype=values.dtype)
        sel = np.flatnonzero(cor_map.cell_sense == sense)
        # leaves are aligned squares of 2^k finest cells (twist_map): one step per size
        side = (i1 - i0)[sel]
        for size in np.unique(side):
            m = sel[side == size]
            view = r.reshape(ny // size, size, nx // size, size)
            view[j0[m] // size, :, i0[m] // size, :] = values[m][:, None, None]
        out.append(r)
    return out


PERTURB_CMAP = mcolors.ListedColormap(
    matplotlib.colormaps["Purples"](np.linspace(0.15, 1.0, 256)), name="returned")
"""Perturbation layer markers by the fraction returned to nominal (light: none, dark: all)."""
BROKEN_COLOR = "#d62728"


def draw_perturbation(ax, layer: dict, sense: int, norm) -> object:
    """The ``map --perturb`` layer on one panel: a circle per perturbed P COR of ``sense``,
    coloured by the fraction of its runs that returned to nominal, labelled
    "returned / assembled" in percent, a red cross over it when any run broke and a red ring
    when the unperturbed push broke too. Returns the
    scatter (for the colorbar), or None when the panel has none."""
    sel = np.flatnonzero(np.asarray(layer["sense"]) == sense)
    if not len(sel):
        return None
    cor = np.asarray(layer["cor"], float)[sel]
    ret = np.asarray(layer["returned"], float)[sel]
    asm = np.asarray(layer["assembled"], float)[sel]
    broken = np.asarray(layer["broken"])[sel] > 0
    sc = ax.scatter(cor[:, 0], cor[:, 1], c=ret, cmap=PERTURB_CMAP, norm=norm, s=70,
                    edgecolors="black", linewidths=0.9, zorder=7)
    if broken.any():
        ax.scatter(cor[broken, 0], cor[broken, 1], marker="x", s=110, color=BROKEN_COLOR,
                   linewidths=2.0, zorder=8)
    nominal = np.asarray(layer.get("nominal_broken", np.zeros(len(layer["sense"]), bool)))[sel]
    if nominal.any():
        ax.scatter(cor[nominal, 0], cor[nominal, 1], marker="o", s=260, facecolors="none",
                   edgecolors=BROKEN_COLOR, linewidths=1.6, zorder=8)
    for (x, y), r, a in zip(cor, ret, asm, strict=True):
        ax.annotate(f"{100 * r:.0f}/{100 * a:.0f}", (x, y), xytext=(6, 5),
                    textcoords="offset points", fontsize=7, zorder=9,
                    bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.75))
    return sc


def plot_cor_map(cor_map: CorMap, assembly: Assembly, ax: Sequence | None = None, *,
                 margin: bool = False, units: str | None = None,
                 title: str | None = None, perturb: dict | None = None) -> Figure:
    """Fig. 9/11 style: P/U/I COR regions, clockwise and counter-clockwise side by side.

    ``ax`` is an optional pair of Axes (cw, ccw). With ``margin=True`` the P cells are shaded by
    the classifier's margin (a colorbar is added; infinite margins take the top colour).
    The stable translation directions are drawn as arrows from the assembly's centre.
    ``perturb`` (:meth:`stable_transport.simulation.perturb.MapRobustness.layer`) adds the
    perturbation layer (:func:`draw_perturbation`, with its own colorbar).
    """
    if ax is None:
        fig = Figure(figsize=(13, 6))
        fig.subplots_adjust(left=0.06 if not margin else 0.05,
                            right=0.98 if not margin else 0.95,
                            bottom=0.125 if perturb is None else 0.16,
                            top=0.905 if title else 0.95, wspace=0.16 if not margin else 0.12)
        axes = fig.subplots(1, 2, sharex=True, sharey=True)
    else:
        axes = list(ax)
        if len(axes) != 2:
            raise ValueError("plot_cor_map draws two panels (cw, ccw): pass two Axes")
        fig = axes[0].figure
    region = cor_map.settings.region
    extent = (region[0, 0], region[1, 0], region[0, 1], region[1, 1])
    size = cor_map.settings.size
    center = assembly_bounds(assembly).mean(axis=0)
    label_cmap = mcolors.ListedColormap([LABEL_COLORS[x] for x in LABELS]).with_extremes(
        under=(1, 1, 1, 0))
    rasters = label_rasters(cor_map)
    norm = mappable = perturb_mappable = None
    perturb_norm = mcolors.Normalize(vmin=0.0, vmax=1.0)
    if margin:
        p = cor_map.cell_label == "P"
        m = cor_map.cell_margin[p]
        finite = m[np.isfinite(m)]
        vmax = float(finite.max()) if finite.size else 1.0
        vmax = vmax if vmax > 0 else 1.0
        norm = mcolors.Normalize(vmin=0.0, vmax=vmax)  # P margins are positive
        vals = np.where(p, np.nan_to_num(cor_map.cell_margin, posinf=vmax, neginf=0.0), np.nan)
        margin_rasters = label_rasters(cor_map, vals.astype(float), fill=np.nan)
    for k, (a, sense) in enumerate(zip(axes, (-1, 1), strict=True)):
        a.imshow(rasters[k], cmap=label_cmap, vmin=0, vmax=len(LABELS) - 1, origin="lower",
                 extent=extent, interpolation="nearest", resample=False, zorder=1,
                 aspect="auto")
        if margin:
            mappable = a.imshow(np.ma.masked_invalid(margin_rasters[k]), cmap=MARGIN_CMAP,
                                norm=norm, origin="lower", extent=extent,
                                interpolation="nearest", resample=False, zorder=2,
                                aspect="auto")
        draw_assembly(a, assembly)
        draw_translations(a, cor_map.translations, center, 0.6 * size)
        if perturb is not None:
            sc = draw_perturbation(a, perturb, sense, perturb_norm)
            perturb_mappable = sc if sc is not None else perturb_mappable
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
    if perturb is not None:
        n = int(perturb.get("n", 0))
        handles += [Line2D([], [], marker="o", color="none", markerfacecolor=PERTURB_CMAP(0.6),
                           markeredgecolor="black",
                           label=f"perturbed P COR ({n} runs): % returned / % assembled"),
                    Line2D([], [], marker="x", color="none", markeredgecolor=BROKEN_COLOR,
                           markeredgewidth=2.0, label="some run broke")]
        if np.asarray(perturb.get("nominal_broken", ())).any():
            handles.append(Line2D([], [], marker="o", color="none", markersize=11,
                                  markerfacecolor="none", markeredgecolor=BROKEN_COLOR,
                                  label="unperturbed push broke too"))
    fig.legend(handles=handles, loc="lower center",
               ncols=len(handles) if perturb is None else (len(handles) + 1) // 2,
               fontsize="small", bbox_to_anchor=(0.5, 0.005))
    if perturb_mappable is not None:
        fig.colorbar(perturb_mappable, ax=list(axes), shrink=0.7, fraction=0.04, pad=0.02,
                     label="fraction of perturbed runs back at nominal")
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes), shrink=0.7, fraction=0.04, pad=0.03,
                     label="margin of P CORs")
    if title:
        fig.suptitle(title)
    return fig


# --------------------------------------------------------------------------- the sphere

VIEW_ELEV_DEG, VIEW_AZIM_DEG = 30.0, -60.0
"""The view of the sphere (that of matplotlib's 3-D axes by default)."""
_PANE = (0.95, 0.95, 0.95, 0.5)
_GRID = "#b0b0b0"
_TICKS = np.linspace(-1.0, 1.0, 9)


class _View:
    """Orthographic projection for the view (elev, azim): screen right, up, and depth
    (towards the viewer) of 3-D points."""

    def __init__(self, elev_deg: float = VIEW_ELEV_DEG, azim_deg: float = VIEW_AZIM_DEG):
        e, a = math.radians(elev_deg), math.radians(azim_deg)
        self.eye = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
        self.right = np.array([-math.sin(a), math.cos(a), 0.0])
        self.up = np.cross(self.eye, self.right)

    def __call__(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        return np.stack([p @ self.right, p @ self.up], axis=-1)

    def depth(self, p) -> np.ndarray:
        return np.asarray(p, dtype=float) @ self.eye


def _box(ax, view: _View, labels) -> None:
    """The three back panes of the cube [-1, 1]^3 with their grid lines, ticks and axis
    labels (``(text, subscript or None)`` per axis)."""
    back = -np.sign(view.eye)  # the pane of each axis lies on the side away from the viewer
    panes, grid = [], []
    for axis in range(3):
        u, v = [k for k in range(3) if k != axis]
        corners = []
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            p = np.zeros(3)
            p[axis], p[u], p[v] = back[axis], su, sv
            corners.append(p)
        panes.append(view(np.array(corners)))
        for t in _TICKS:
            for a_, b_ in ((u, v), (v, u)):
                seg = np.zeros((2, 3))
                seg[:, axis] = back[axis]
                seg[:, a_] = t
                seg[:, b_] = [-1.0, 1.0]
                grid.append(view(seg))
    ax.add_collection(PolyCollection(panes, facecolors=[_PANE], edgecolors="0.75",
                                     linewidths=0.8, zorder=0))
    ax.add_collection(LineCollection(grid, colors=_GRID, linewidths=0.8, alpha=0.5, zorder=0))
    # tick labels on the front edges, as the 3-D axes put them: x along (t, -1, -1) for the
    # default view, y along (1, t, -1), z along the right vertical edge (1, 1, t)
    front = -back
    edges = {0: np.array([0.0, front[1], back[2]]), 1: np.array([front[0], 0.0, back[2]]),
             2: np.array([front[0], back[1], 0.0])}
    centre = view(np.zeros(3))
    for axis, name in enumerate(labels):
        mid = edges[axis]
        pts = np.repeat(mid[None], len(_TICKS), axis=0)
        pts[:, axis] = _TICKS
        push = view(mid) - centre
        push = 0.13 * push / max(float(np.linalg.norm(push)), 1e-12)
        for t, xy in zip(_TICKS, view(pts), strict=True):
            ax.text(*(xy + push), f"{t:.2f}", ha="center", va="center", fontsize=8,
                    color="0.15")
        at = view(mid) + (4.2 if axis == 2 else 3.2) * push
        base, sub = name
        ax.text(*at, base, ha="center", va="center", fontsize=10,
                rotation=90 if axis == 2 else 0, style="italic" if sub else "normal")
        if sub:  # a subscript without mathtext (its parser is a slow first use)
            ax.annotate(sub, at, xytext=(4.0, -3.5), textcoords="offset points", fontsize=7,
                        style="italic", ha="center", va="center")


def plot_sphere(points: SpherePoints, ax=None, *, title: str | None = None) -> Figure:
    """The unit velocity sphere vx^2 + vy^2 + (l w)^2 = 1 with the P twists (Fig. 10).

    Rotations are dots coloured by sense; P translations are drawn on the equator. The
    sphere is drawn in the 3-D axes' default view, projected onto a plain 2-D ``ax``.
    """
    if ax is None:
        fig = Figure(figsize=(7, 7))
        fig.subplots_adjust(left=0.02, right=0.98, bottom=0.02, top=0.93 if title else 0.98)
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    view = _View()
    _box(ax, view, (("v", "x"), ("v", "y"),
                    (f"\u2113\u03c9  (\u2113 = {points.length_scale:.4g})", None)))
    u = np.linspace(0, 2 * np.pi, 37)
    v = np.linspace(0, np.pi, 19)
    X = np.stack([np.outer(np.cos(u), np.sin(v)), np.outer(np.sin(u), np.sin(v)),
                  np.outer(np.ones_like(u), np.cos(v))], axis=-1)  # (37, 19, 3)
    wire = [view(X[i]) for i in range(X.shape[0])] + [view(X[:, j]) for j in range(X.shape[1])]
    ax.add_collection(LineCollection(wire, colors="0.85", linewidths=0.4, zorder=1))
    eq = view(np.column_stack([np.cos(u), np.sin(u), np.zeros_like(u)]))
    ax.plot(eq[:, 0], eq[:, 1], color="0.4", linestyle="--", linewidth=0.8, zorder=2,
            label="equator (translations)")
    groups = [(points.points[points.sense == s], 6, SENSE_COLORS[s], f"P, {SENSE_NAMES[s]}")
              for s in (-1, 1) if np.any(points.sense == s)]
    if len(points.equator):
        groups.append((points.equator, 10, TRANSLATION_COLOR, "P translations"))
    for p, size, color, label in groups:
        order = np.argsort(view.depth(p), kind="stable")  # far points first
        xy = view(p[order])
        ax.scatter(xy[:, 0], xy[:, 1], s=size, color=color, label=label, zorder=3,
                   linewidths=0)
    lim = 1.85
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_axis_off()
    handles = [Line2D([], [], color="0.4", linestyle="--", linewidth=0.8,
                      label="equator (translations)")]
    handles += [Line2D([], [], linestyle="", marker="o", markersize=3.5 if s < 8 else 4.5,
                       color=c, label=lab) for _, s, c, lab in groups]
    ax.legend(handles=handles, loc="upper left", fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def new_figure(**kwargs) -> Figure:
    """A :class:`~matplotlib.figure.Figure` on its own Agg canvas (what every figure and
    animation of this package draws on): no pyplot state, no backend switch for the caller."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | Path, *, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` (PNG by suffix) and return the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi, metadata={"Software": None} if path.suffix == ".png" else None)
    return path
