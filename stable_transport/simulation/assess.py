"""Assessment of a run: one verdict (held / sliding / broken), its rate and drift, the failure mode.

A part's drift is the largest displacement of its polygon's vertices, in the pusher frame, from
their pose at the start of the push (so rotation counts too), and its drift angle the change of
its orientation in the pusher frame. The *distance pushed* is the path length of the fastest
vertex of the nominal assembly carried by the pusher (what ``speed_ratio`` and ``travel_ratio``
refer to); the *slip rate* is the least-squares slope of every vertex's displacement vector in
the pusher frame against the distance pushed, over the last ``rate_window`` (half) of the push
after the start ramp, its largest norm over all vertices (length per length; 1e-3 = 1 mm/m).

The verdict (issue 18: one test, used by ``simulate``, its JSON, the hold limit of
benchmarks/sim_agreement.py and everything that asks ``assembled``):

* ``broken``: some part's drift exceeded ``drift_ratio`` x assembly size (2 %) or its drift
  angle ``drift_angle_deg`` (2 degrees) during the push;
* ``sliding``: not broken, but the slip rate exceeds ``slip_rate_limit`` (1 mm/m): the
  assembly is coming apart slowly and breaks if pushed far enough (a push just past the
  friction-cone edge slides at Coulomb's rate, a few mm/m, and may stay under 2 % over the
  protocol's 2 sizes);
* ``held``: neither. ``assembled`` is ``verdict == "held"``.

Failure modes (Section VII), judged at the last sample for ``broken`` and from the rates for
``sliding``: ``parts separated``, ``separated from the pusher``, ``rotated about a corner``,
``slid along the pusher``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import se2
from ..model import Assembly
from .build import SimModel, build_model
from .config import DEFAULT_CONFIG, SimConfig
from .motion import twist_motion
from .run import SimResult, _vertex_shift, simulate

VERDICTS = ("held", "sliding", "broken")
"""The verdicts of a push, from best to worst."""


@dataclass(frozen=True)
class Outcome:
    """The verdict of a push and its figures: lengths in scenario units, angles in degrees,
    the slip rate in length per length pushed."""

    assembled: bool
    """``verdict == "held"``."""
    max_drift: float
    max_drift_angle: float
    """Largest drift angle (degrees)."""
    failure: str | None
    drift_threshold: float
    drift_angle_threshold: float
    """Drift angle threshold (degrees)."""
    max_penetration: float
    drift: np.ndarray = field(repr=False)
    """(T, n) vertex drift of each part over time (scenario units)."""
    drift_angle: np.ndarray = field(repr=False)
    """(T, n) |orientation change| in the pusher frame (degrees)."""
    verdict: str = "held"
    """``held``, ``sliding`` or ``broken`` (module docstring)."""
    final_drift: float = 0.0
    """Largest part drift at the end of the push (scenario units)."""
    slip_rate: float | None = None
    """Largest vertex slip rate over the rate window (length per length pushed); None when the
    push is too short to measure it (fewer than 3 samples after the ramp)."""
    slip_rate_limit: float = 1e-3
    distance_pushed: float = 0.0
    """Path length of the fastest nominal vertex (scenario units)."""
    distance: np.ndarray = field(default=None, repr=False)
    """(T,) distance pushed at each sample (scenario units)."""

    def summary(self) -> dict:
        """The JSON-ready figures (their units: :meth:`field_units`; fixed units are in the
        names). ``max_drift_angle``, ``drift_angle_threshold``: the former names of the
        ``*_deg`` figures, kept for compatibility."""
        rate = None if self.slip_rate is None else 1e3 * self.slip_rate
        out = {"verdict": self.verdict, "assembled": self.assembled, "failure": self.failure,
               "max_drift": self.max_drift, "final_drift": self.final_drift,
               "drift_threshold": self.drift_threshold,
               "slip_rate_mm_per_m": rate,
               "slip_rate_limit_mm_per_m": 1e3 * self.slip_rate_limit,
               "distance_pushed": self.distance_pushed,
               "max_drift_angle_deg": self.max_drift_angle,
               "drift_angle_threshold_deg": self.drift_angle_threshold,
               "max_penetration": self.max_penetration,
               "max_drift_angle": self.max_drift_angle,
               "drift_angle_threshold": self.drift_angle_threshold}
        if rate is None:
            out["slip_rate_mm_per_m_reason"] = ("the push is too short to measure a rate "
                                                "(fewer than 3 samples after the ramp)")
        return out

    @staticmethod
    def field_units(length_unit: str) -> dict:
        """The unit of every number of :meth:`summary`."""
        per = "mm per m pushed (1e-3 length per length)"
        lu = length_unit
        return {"max_drift": lu, "final_drift": lu, "drift_threshold": lu,
                "distance_pushed": lu, "max_penetration": lu,
                "slip_rate_mm_per_m": per, "slip_rate_limit_mm_per_m": per,
                "max_drift_angle_deg": "deg", "drift_angle_threshold_deg": "deg",
                "max_drift_angle": "deg", "drift_angle_threshold": "deg"}


def distance_pushed(result: SimResult, assembly: Assembly) -> np.ndarray:
    """(T,) path length travelled by the fastest vertex of the nominal assembly (carried rigidly
    by the pusher) up to each sample, in scenario units."""
    verts = np.vstack([np.asarray(p.polygon) for p in assembly.parts])
    world = se2.apply(result.pusher, verts)  # (T, V, 2)
    if len(world) < 2:
        return np.zeros(len(world))
    seg = np.linalg.norm(np.diff(world, axis=0), axis=-1)
    cum = np.vstack([np.zeros((1, seg.shape[1])), np.cumsum(seg, axis=0)])
    return cum[:, int(np.argmax(cum[-1]))]


def _rate_window(s: np.ndarray, times: np.ndarray, config: SimConfig) -> np.ndarray | None:
    """Indices of the samples in the last ``rate_window`` of the distance pushed, after the
    ramp; None when fewer than 3 samples or no distance."""
    if not len(s) or not s[-1] > 0:
        return None
    keep = (s >= (1 - config.rate_window) * s[-1]) & (times >= config.ramp_time)
    idx = np.flatnonzero(keep)
    if len(idx) < 3 or not s[idx[-1]] - s[idx[0]] > 0:
        return None
    return idx


def _slope_norm(s: np.ndarray, disp: np.ndarray) -> np.ndarray:
    """Norm of the least-squares slope d disp / d s of displacement vectors (T, ..., 2) -> (...)."""
    ds = s - s.mean()
    shape = (-1,) + (1,) * (disp.ndim - 1)
    slope = np.sum(ds.reshape(shape) * (disp - disp.mean(axis=0)), axis=0) / np.sum(ds * ds)
    return np.linalg.norm(slope, axis=-1)


def vertex_displacements(rel: np.ndarray, polys) -> list[np.ndarray]:
    """Per part (T, k, 2): its vertices' displacement in the pusher frame from sample 0."""
    return [se2.apply(rel[:, i], p) - se2.apply(rel[0, i], p) for i, p in enumerate(polys)]


def _internal(rel: np.ndarray, polys, idx) -> np.ndarray:
    """(len(idx),) largest displacement of any part's vertices in another part's frame."""
    n = len(polys)
    out = np.zeros(len(idx))
    for i in range(n):
        for j in range(n):
            if i != j:
                now = se2.relative(rel[idx, i], rel[idx, j])
                then = se2.relative(rel[0, i], rel[0, j])
                d = se2.apply(now, polys[j]) - se2.apply(then, polys[j])
                out = np.maximum(out, np.linalg.norm(d, axis=-1).max(axis=-1))
    return out


def assess(result: SimResult, assembly: Assembly, config: SimConfig = DEFAULT_CONFIG) -> Outcome:
    """The verdict of a run (module docstring): drifts, slip rate and failure mode (Sec. VII)."""
    polys = tuple(np.asarray(p.polygon) for p in assembly.parts)
    rel = result.relative
    drift = _vertex_shift(polys, rel, rel[0:1])
    dang = np.degrees(np.abs(se2.wrap(rel[..., 2] - rel[0:1, :, 2])))
    lim_d = config.drift_ratio * result.size
    lim_a = config.drift_angle_deg
    max_d, max_a = float(drift.max()), float(dang.max())
    s = distance_pushed(result, assembly)
    idx = _rate_window(s, np.asarray(result.times), config)
    rate = None
    if idx is not None:
        disp = vertex_displacements(rel[idx], polys)
        rate = float(max(_slope_norm(s[idx], d).max() for d in disp))
    broken = not (max_d <= lim_d and max_a <= lim_a)
    sliding = not broken and rate is not None and rate > config.slip_rate_limit
    verdict = "broken" if broken else "sliding" if sliding else "held"
    failure = None
    last = rel[-1]
    if broken:
        if _internal(rel, polys, [len(rel) - 1])[0] > lim_d:
            failure = "parts separated"
        elif not result.touching_pusher[-1].any():
            failure = "separated from the pusher"
        elif abs(math.degrees(se2.wrap(last[0, 2] - rel[0, 0, 2]))) > lim_a:
            failure = "rotated about a corner"
        else:
            failure = "slid along the pusher"
    elif sliding:
        internal = _internal(rel, polys, idx)
        ds = s[idx] - s[idx].mean()
        if abs(np.sum(ds * (internal - internal.mean())) / np.sum(ds * ds)) \
                > config.slip_rate_limit:
            failure = "parts separated"
        elif not result.touching_pusher[-1].any():
            failure = "separated from the pusher"
        else:
            th = rel[idx, 0, 2]
            spin = abs(np.sum(ds * (th - th.mean())) / np.sum(ds * ds)) * result.size
            failure = ("rotated about a corner" if spin > 0.5 * rate
                       else "slid along the pusher")
    return Outcome(assembled=verdict == "held", max_drift=max_d, max_drift_angle=max_a,
                   failure=failure, drift_threshold=lim_d, drift_angle_threshold=lim_a,
                   max_penetration=result.max_penetration, drift=drift, drift_angle=dang,
                   verdict=verdict, final_drift=float(drift[-1].max()), slip_rate=rate,
                   slip_rate_limit=config.slip_rate_limit, distance_pushed=float(s[-1]),
                   distance=s)


def push(sm: SimModel, twist, *, duration: float | None = None) -> tuple[Outcome, SimResult]:
    """Push a built model along one twist and assess the run."""
    res = simulate(sm, twist_motion(sm, twist, duration=duration))
    return assess(res, sm.assembly, sm.config), res


def check_push(assembly: Assembly, twist, *, units: dict | None = None,
               config: SimConfig = DEFAULT_CONFIG, duration: float | None = None
               ) -> tuple[Outcome, SimResult]:
    """Build, push along ``twist`` and assess, in one call."""
    return push(build_model(assembly, units, config), twist, duration=duration)
