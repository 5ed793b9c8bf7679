"""Perturbation robustness (Section VIII, Fig. 15; issue 18): does a pushed assembly reassemble?

Each run starts every part displaced and rotated at random within a size (a length and an
angle), never overlapping another part or the pusher, then pushes along the same motion and
reports where the parts end up, relative to the pusher:

* a perturbation: each part's pose in the assembly frame is ``(cm - R(t) cm + d, t)`` (a turn
  by t about its CM, then a shift by d), with d uniform in the disk of radius ``length`` and t
  uniform in [-angle, angle]; samples where some part overlaps another part or the pusher
  (common area above 1e-9 x size^2) are rejected and drawn again, so the perturbations are
  uniform over the admissible ones. Seeded (``numpy.random.default_rng(seed)``), the same seed
  gives the same perturbations and byte-identical outputs;
* ``returned``: at the end of the push every part's vertices are within ``return_ratio`` x the
  assembly size (0.2 %) of their nominal place in the pusher frame, and the slip rate
  (:mod:`.assess`) is at most ``slip_rate_limit`` (the parts move with the pusher);
* ``displaced``: the slip rate is at most the limit (assembled, carried rigidly) but some part
  is farther from its nominal place;
* ``broken``: the slip rate exceeds the limit (a part is left behind or still sliding). The
  rate is measured over the last half of the push, so the push must be long enough for the
  parts to settle in its first half (the default protocol's 2 sizes: every measured settling
  distance was under 0.11 sizes); a push under ``SHORT_PUSH`` sizes gets a warning, since
  parts still settling count as broken;
* ``settling distance``: for a run that is not broken, the distance pushed (:mod:`.assess`)
  after which every part stays within ``return_ratio`` x size of its final pose.

Many perturbations are one Dask run (:func:`stable_transport.sweep.engine.dask_client`: one
task per chunk of runs, the model built once per chunk) when the estimated work pays for the
worker processes (:func:`choose_workers`), else they run in this process.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from .. import se2
from ..errors import UsageError
from ..model import Assembly
from .assess import assess
from .build import build_model
from .config import DEFAULT_CONFIG, SimConfig, assembly_size
from .motion import trajectory_motion, twist_motion
from .run import _vertex_shift, simulate

OUTCOMES = ("returned", "displaced", "broken")
SHORT_PUSH = 0.5
"""A perturbed push shorter than this many assembly sizes is flagged (module docstring)."""
RETURN_RATIO = 0.002
"""A part is back at its nominal place within this fraction of the assembly size (0.2 %)."""
MAX_DRAWS = 200_000
"""Most candidate perturbations drawn before giving up (the size leaves no room)."""
STEP_COST = 1.2e-4
"""Estimated CPU seconds per engine step and part (measured 0.2 ms per step for two parts;
DART about 5x more per step, 4x more steps)."""
DASK_START = 6.0
"""Estimated seconds to start the embedded cluster's worker processes (measured 3.0-5.6 s)."""


@dataclass(frozen=True)
class MotionSpec:
    """A picklable pusher motion: a body twist (scenario units) or a trajectory's rows."""

    twist: tuple[float, float, float] | None = None
    times: tuple[float, ...] | None = None
    poses: tuple[tuple[float, float, float], ...] | None = None
    twists: tuple[tuple[float, float, float], ...] | None = None
    duration: float | None = None

    def motion(self, sm):
        if self.twist is not None:
            return twist_motion(sm, self.twist, duration=self.duration)
        return trajectory_motion(sm, self.times, self.poses, self.twists, duration=self.duration)


def sample_perturbations(assembly: Assembly, n: int, length: float, angle: float, seed: int
                         ) -> np.ndarray:
    """(n, parts, 3) seeded perturbed start poses in the assembly frame (module docstring);
    ``length`` in scenario units, ``angle`` in radians. Raises UsageError when fewer than n
    admissible samples come out of MAX_DRAWS draws."""
    import shapely

    if not (n >= 1 and length >= 0 and angle >= 0 and (length > 0 or angle > 0)):
        raise UsageError("needs a positive number of perturbations and a size > 0",
                         argument="--perturb")
    rng = np.random.default_rng(seed)
    k = assembly.n_parts
    cms = np.asarray(assembly.cms, dtype=float)
    size = assembly_size(assembly)
    tol = 1e-9 * size * size
    pusher = shapely.Polygon(assembly.pusher.polygon)
    out: list[np.ndarray] = []
    drawn = 0
    batch = 256
    while len(out) < n:
        if drawn >= MAX_DRAWS:
            raise UsageError(f"only {len(out)} of {n} perturbations of size {length:g} and "
                             f"{math.degrees(angle):g} deg fit without overlap in {MAX_DRAWS} "
                             "draws; give a smaller --perturb-size", argument="--perturb-size")
        r = length * np.sqrt(rng.random((batch, k)))
        phi = rng.random((batch, k)) * 2 * math.pi
        t = (2 * rng.random((batch, k)) - 1) * angle
        drawn += batch
        c, s = np.cos(t), np.sin(t)
        rc = np.stack([c * cms[:, 0] - s * cms[:, 1], s * cms[:, 0] + c * cms[:, 1]], axis=-1)
        q = np.concatenate([cms - rc + np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1),
                            t[..., None]], axis=-1)  # (batch, k, 3)
        polys = [shapely.polygons(se2.apply(q[:, i], np.asarray(p.polygon)))
                 for i, p in enumerate(assembly.parts)]
        bad = np.zeros(batch, dtype=bool)
        for i in range(k):
            bad |= shapely.area(shapely.intersection(polys[i], pusher)) > tol
            for j in range(i + 1, k):
                bad |= shapely.area(shapely.intersection(polys[i], polys[j])) > tol
        out.extend(q[~bad])
    return np.array(out[:n])


def deviation(polys, rel: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """(T,) largest vertex distance of any part between poses ``rel`` (T, n, 3) and ``ref``
    (n, 3), in the pusher frame."""
    return _vertex_shift(polys, rel, np.broadcast_to(ref, rel.shape)).max(axis=-1)


def judge(result, assembly: Assembly, config: SimConfig, return_ratio: float = RETURN_RATIO
          ) -> dict:
    """Outcome of one perturbed run (module docstring): ``outcome``, ``initial_deviation``,
    ``final_deviation`` (from the nominal placement), ``slip_rate`` (per length pushed),
    ``settling_distance`` (None when broken); lengths in scenario units."""
    polys = tuple(np.asarray(p.polygon) for p in assembly.parts)
    rel = result.relative
    nominal = np.zeros((assembly.n_parts, 3))
    dev = deviation(polys, rel, nominal)
    out = assess(result, assembly, config)
    tol = return_ratio * result.size
    rate = out.slip_rate
    if rate is None or rate > config.slip_rate_limit:
        outcome, settle = "broken", None
    else:
        outcome = "returned" if dev[-1] <= tol else "displaced"
        to_final = deviation(polys, rel, rel[-1])
        far = np.flatnonzero(to_final > tol)
        k = 0 if not len(far) else min(int(far[-1]) + 1, len(rel) - 1)
        settle = float(out.distance[k])
    return {"outcome": outcome, "initial_deviation": float(dev[0]),
            "final_deviation": float(dev[-1]), "slip_rate": rate,
            "settling_distance": settle, "distance_pushed": out.distance_pushed}


def run_chunk(assembly: Assembly, units: dict | None, config: SimConfig, spec: MotionSpec,
              starts: np.ndarray, engine: str = "mujoco", return_ratio: float = RETURN_RATIO
              ) -> list[dict]:
    """Push from each start pose set of ``starts`` (m, n, 3): one :func:`judge` row each (a
    Dask task; the model is built once)."""
    sm = build_model(assembly, units, config)
    motion = spec.motion(sm)
    if engine == "dart":
        from .dart import simulate as run
    else:
        run = simulate
    return [judge(run(sm, motion, start), assembly, config, return_ratio) for start in starts]


def estimate_seconds(assembly: Assembly, units, config: SimConfig, spec: MotionSpec, n: int,
                     engine: str = "mujoco") -> float:
    """Estimated CPU seconds of n runs (engine steps x parts x STEP_COST)."""
    sm = build_model(assembly, units, config)
    motion = spec.motion(sm)
    steps = (motion.duration + config.settle_time) / config.timestep
    factor = 20.0 if engine == "dart" else 1.0
    return n * steps * assembly.n_parts * STEP_COST * factor


def choose_workers(estimate: float, workers: int | None) -> int:
    """Worker processes for the runs: ``workers`` when given (0 or 1: in this process);
    otherwise as many as cores when the estimated work is above twice the cluster's start-up
    (it then pays for itself on two cores), else 0 (in process)."""
    if workers is not None:
        return max(0, int(workers))
    from dask.system import CPU_COUNT

    cores = max(1, int(CPU_COUNT))
    return cores if cores > 1 and estimate > 2 * DASK_START * cores / (cores - 1) else 0


@dataclass(frozen=True)
class PerturbationStudy:
    """Result of :func:`perturbation_study`: one row per perturbation and the summary."""

    starts: np.ndarray
    rows: tuple[dict, ...]
    length: float
    angle: float
    seed: int
    workers: int
    wall_time: float
    size: float

    def counts(self) -> dict:
        return {k: sum(r["outcome"] == k for r in self.rows) for k in OUTCOMES}

    def summary(self) -> dict:
        """Fractions, counts and settling distances (scenario length units)."""
        n = len(self.rows)
        c = self.counts()
        settle = np.array([r["settling_distance"] for r in self.rows
                           if r["settling_distance"] is not None], dtype=float)
        return {"perturbations": n, "perturb_length": self.length,
                "perturb_angle_deg": math.degrees(self.angle), "seed": self.seed,
                **{f"{k}_fraction": c[k] / n for k in OUTCOMES},
                **{f"{k}_count": c[k] for k in OUTCOMES},
                "settling_distance_median": float(np.median(settle)) if len(settle) else None,
                "settling_distance_max": float(settle.max()) if len(settle) else None,
                "settling_distance_median_sizes": (float(np.median(settle)) / self.size
                                                   if len(settle) else None),
                "return_tolerance": RETURN_RATIO * self.size,
                "final_deviation_median": float(np.median(
                    [r["final_deviation"] for r in self.rows])),
                "final_deviation_max_assembled": max(
                    (r["final_deviation"] for r in self.rows if r["outcome"] != "broken"),
                    default=None),
                "distance_pushed_sizes": (min(r["distance_pushed"] for r in self.rows)
                                          / self.size),
                "workers": self.workers, "wall_time_s": self.wall_time}

    @staticmethod
    def field_units(length_unit: str) -> dict:
        lu = length_unit
        return {"perturbations": "runs", "perturb_length": lu, "perturb_angle_deg": "deg",
                "seed": "seed (no unit)", **{f"{k}_fraction": "fraction of runs" for k in OUTCOMES},
                **{f"{k}_count": "runs" for k in OUTCOMES},
                "settling_distance_median": lu, "settling_distance_max": lu,
                "settling_distance_median_sizes": "assembly sizes", "return_tolerance": lu,
                "final_deviation_median": lu, "final_deviation_max_assembled": lu,
                "distance_pushed_sizes": "assembly sizes",
                "workers": "worker processes (0: in process)", "wall_time_s": "s"}


def perturbation_study(assembly: Assembly, units: dict | None, spec: MotionSpec, n: int,
                       length: float, angle: float, *, seed: int = 0,
                       config: SimConfig = DEFAULT_CONFIG, engine: str = "mujoco",
                       workers: int | None = None, scheduler: str | None = None
                       ) -> PerturbationStudy:
    """Push ``n`` seeded perturbations of the assembly along ``spec`` (module docstring).
    ``length`` in scenario units, ``angle`` in radians. The runs never stop early (a displaced
    start is not a drift). Rows come back in the order of the perturbations, whatever the
    engine, so the same seed gives the same study."""
    t0 = time.perf_counter()
    config = replace(config, stop_factor=0.0)
    starts = sample_perturbations(assembly, n, length, angle, seed)
    if scheduler is None:
        w = choose_workers(estimate_seconds(assembly, units, config, spec, n, engine), workers)
    else:
        w = max(1, workers or 1)
    if w <= 1 and scheduler is None:
        rows = run_chunk(assembly, units, config, spec, starts, engine)
        w = 0
    else:
        from ..sweep.engine import dask_client

        chunks = np.array_split(np.arange(n), min(n, 4 * w))
        with dask_client(scheduler, None if scheduler else w, metrics=()) as client:
            futures = [client.submit(run_chunk, assembly, units, config, spec, starts[idx],
                                     engine, pure=False) for idx in chunks if len(idx)]
            rows = [row for f in futures for row in f.result()]
    return PerturbationStudy(starts=starts, rows=tuple(rows), length=float(length),
                             angle=float(angle), seed=int(seed), workers=int(w),
                             wall_time=time.perf_counter() - t0, size=assembly_size(assembly))


def _run_twists(assembly, units, config, twists, starts, engine, return_ratio):
    """A task of :func:`twist_robustness`: every start of ``starts`` (m, n, 3) for every
    twist of ``twists`` (k, 3); rows grouped by twist."""
    sm = build_model(assembly, units, config)
    run = simulate
    if engine == "dart":
        from .dart import simulate as run
    return [[judge(run(sm, twist_motion(sm, tw), q), assembly, config, return_ratio)
             for q in starts] for tw in twists]


def twist_robustness(assembly: Assembly, units: dict | None, twists, n: int = 8, *,
                     length: float | None = None, angle: float = math.radians(2.0),
                     seed: int = 0, config: SimConfig = DEFAULT_CONFIG, engine: str = "mujoco",
                     workers: int | None = None, scheduler: str | None = None) -> np.ndarray:
    """Perturbation robustness of many twists at once (the figure a planner's certificate or a
    map layer reports): for each twist (k, 3), ``n`` perturbed pushes of the default protocol
    from the *same* seeded starts (size ``length``, default 2 % of the assembly size, and
    ``angle`` radians). Returns (k, 3) fractions returned / displaced / broken
    (:data:`OUTCOMES`). One Dask run (tasks of a few twists each) when the estimated work
    pays for it (:func:`choose_workers`), else in this process."""
    tw = np.atleast_2d(np.asarray(twists, dtype=float))
    config = replace(config, stop_factor=0.0)
    if length is None:
        length = config.drift_ratio * assembly_size(assembly)
    starts = sample_perturbations(assembly, n, length, angle, seed)
    est = estimate_seconds(assembly, units, config, MotionSpec(twist=tuple(tw[0])), n,
                           engine) * len(tw)
    w = choose_workers(est, workers) if scheduler is None else max(1, workers or 1)
    if w <= 1 and scheduler is None:
        rows = _run_twists(assembly, units, config, tw, starts, engine, RETURN_RATIO)
    else:
        from ..sweep.engine import dask_client

        groups = [g for g in np.array_split(np.arange(len(tw)), min(len(tw), 4 * w)) if len(g)]
        with dask_client(scheduler, None if scheduler else w, metrics=()) as client:
            futures = [client.submit(_run_twists, assembly, units, config, tw[g], starts,
                                     engine, RETURN_RATIO, pure=False) for g in groups]
            rows = [r for f in futures for r in f.result()]
    return np.array([[sum(r["outcome"] == k for r in per) / n for k in OUTCOMES]
                     for per in rows])


def trajectory_robustness(assembly: Assembly, units: dict | None, trajectory, n: int = 8,
                          **kw) -> dict:
    """The perturbation figure of a planned :class:`~stable_transport.trajectory.Trajectory`'s
    certificate: :func:`twist_robustness` of its distinct segment twists, and the worst one.
    ``{"twists": (k, 3), "fractions": (k, 3), "worst_assembled": fraction, "n": n}``;
    "assembled" = returned or displaced (not broken)."""
    tw = np.unique(np.asarray(trajectory.twists, dtype=float), axis=0)
    fr = twist_robustness(assembly, units, tw, n, **kw)
    return {"twists": tw, "fractions": fr, "worst_assembled": float((1 - fr[:, 2]).min()),
            "n": int(n)}


def write_perturb_csv(study: PerturbationStudy, assembly: Assembly, path) -> None:
    """One row per perturbation: index, each part's start dx, dy (scenario units), dtheta
    (degrees) in the assembly frame, outcome, deviations, slip rate (mm/m), settling distance."""
    import csv

    cols = ["index"]
    for p in assembly.parts:
        cols += [f"{p.name}_x", f"{p.name}_y", f"{p.name}_theta_deg"]
    cols += ["outcome", "initial_deviation", "final_deviation", "slip_rate_mm_per_m",
             "settling_distance"]

    def fmt(v):
        return "" if v is None else f"{float(v):.9g}"

    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for k, (q, r) in enumerate(zip(study.starts, study.rows, strict=True)):
            row = [str(k)]
            for x, y, t in q:
                row += [fmt(x), fmt(y), fmt(math.degrees(t))]
            rate = None if r["slip_rate"] is None else 1e3 * r["slip_rate"]
            row += [r["outcome"], fmt(r["initial_deviation"]), fmt(r["final_deviation"]),
                    fmt(rate), fmt(r["settling_distance"])]
            w.writerow(row)


__all__ = ["OUTCOMES", "RETURN_RATIO", "MotionSpec", "PerturbationStudy", "choose_workers",
           "deviation", "estimate_seconds", "judge", "perturbation_study", "run_chunk",
           "sample_perturbations", "trajectory_robustness", "twist_robustness",
           "write_perturb_csv"]
