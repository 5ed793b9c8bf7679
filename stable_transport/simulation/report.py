"""Outputs of a run: the poses CSV and the two-panel figure (``simulate --out``)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .. import se2
from ..model import Assembly
from .assess import Outcome
from .run import SimResult

SIM_FILES = ("poses.csv", "poses.png", "model.xml", "sim.gif", "perturb.csv",
             "perturb.png")
"""Every file ``simulate --out`` may write (one set: see :mod:`stable_transport.outputs`)."""


def write_poses_csv(result: SimResult, path: str | Path, outcome: Outcome | None = None) -> None:
    """Poses over time: t, pusher x/y/theta, then per part world x/y/theta, pusher-frame
    rel_x/rel_y/rel_theta and drift (scenario units, radians)."""
    cols = ["t", "pusher_x", "pusher_y", "pusher_theta"]
    for name in result.part_names:
        cols += [f"{name}_{k}" for k in ("x", "y", "theta", "rel_x", "rel_y", "rel_theta")]
        if outcome is not None:
            cols.append(f"{name}_drift")
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for k, t in enumerate(result.times):
            row = [t, *result.pusher[k]]
            for i in range(len(result.part_names)):
                row += [*result.parts[k, i], *result.relative[k, i]]
                if outcome is not None:
                    row.append(outcome.drift[k, i])
            w.writerow([f"{float(v):.9g}" for v in row])


def plot_poses(result: SimResult, assembly: Assembly, outcome: Outcome, path: str | Path) -> None:
    """Two panels: the push seen from above (polygons at a few instants) and drift vs time."""
    import matplotlib
    from matplotlib.patches import Polygon as MplPolygon

    from ..plotting import new_figure, save_figure

    fig = new_figure(figsize=(11, 4.8))
    ax, bx = fig.subplots(1, 2)
    T = len(result.times)
    idx = np.unique(np.linspace(0, T - 1, min(T, 6)).round().astype(int))
    colors = matplotlib.colormaps["tab10"](np.arange(assembly.n_parts) % 10)
    for j, k in enumerate(idx):
        alpha = 0.25 + 0.75 * j / max(1, len(idx) - 1)
        ax.add_patch(MplPolygon(se2.apply(result.pusher[k], assembly.pusher.polygon),
                                closed=True, fc="0.6", ec="0.2", alpha=alpha * 0.6))
        for i, p in enumerate(assembly.parts):
            ax.add_patch(MplPolygon(se2.apply(result.parts[k, i], p.polygon),
                                    closed=True, fc=colors[i], ec="k", alpha=alpha * 0.7))
    ax.plot(result.pusher[:, 0], result.pusher[:, 1], "k--", lw=0.8, label="pusher origin")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.legend(loc="best", fontsize=8)
    ax.set_title(result.description, fontsize=9)
    for i, name in enumerate(result.part_names):
        bx.plot(result.times, outcome.drift[:, i], color=colors[i], label=f"{name} drift")
    bx.axhline(outcome.drift_threshold, color="r", ls=":", label="threshold")
    bx.set_xlabel("time since push start (s)")
    bx.set_ylabel("vertex drift in pusher frame")
    state = "held" if outcome.assembled else f"{outcome.verdict}: {outcome.failure}"
    rate = "" if outcome.slip_rate is None else f"slip {1e3 * outcome.slip_rate:.3g} mm/m, "
    bx.set_title(f"{state}; {rate}max drift {outcome.max_drift:.3g}, "
                 f"{outcome.max_drift_angle:.2f} deg", fontsize=9)
    bx.legend(loc="best", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)


def plot_perturbation(study, assembly: Assembly, path: str | Path, *, unit: str = "",
                      title: str = "") -> None:
    """Two panels of a perturbation study: each run's deviation from the nominal placement at
    the start and at the end (log-log, coloured by outcome, the return tolerance dotted), and
    the settling distances of the runs that did not break."""
    from ..plotting import new_figure, save_figure

    fig = new_figure(figsize=(10, 4.2))
    ax, bx = fig.subplots(1, 2)
    colors = {"returned": "tab:green", "displaced": "tab:orange", "broken": "tab:red"}
    tol = study.summary()["return_tolerance"]
    floor = tol * 1e-3
    for k, c in colors.items():
        rows = [r for r in study.rows if r["outcome"] == k]
        if rows:
            ax.scatter([max(r["initial_deviation"], floor) for r in rows],
                       [max(r["final_deviation"], floor) for r in rows], s=18, color=c,
                       label=f"{k} {len(rows)}/{len(study.rows)}")
    ax.axhline(tol, color="0.3", ls=":", lw=0.8, label="back at nominal")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(f"deviation from nominal at the start ({unit})")
    ax.set_ylabel(f"deviation from nominal at the end ({unit})")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=9)
    settle = [r["settling_distance"] for r in study.rows if r["settling_distance"] is not None]
    if settle:
        bx.hist(np.asarray(settle) / study.size, bins=min(20, max(5, len(settle) // 2)),
                color="tab:blue")
    bx.set_xlabel("settling distance (assembly sizes pushed)")
    bx.set_ylabel("runs")
    bx.set_title(f"{len(study.rows)} perturbations within {study.length:.3g} {unit} and "
                 f"{np.degrees(study.angle):.3g} deg (seed {study.seed})", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
