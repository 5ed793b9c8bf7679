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
        from ..sweep.engine import dask_client, gather

        chunks = np.array_split(np.arange(n), min(n, 4 * w))
        with dask_client(scheduler, None if scheduler else w, metrics=()) as client:
            futures = [client.submit(run_chunk, assembly, units, config, spec, starts[idx],
                                     engine, pure=False) for idx in chunks if len(idx)]
            rows = [row for chunk in gather(client, futures) for row in chunk]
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


def twist_rows(assembly: Assembly, units: dict | None, twists, n: int = 8, *,
               length: float | None = None, angle: float = math.radians(2.0), seed: int = 0,
               config: SimConfig = DEFAULT_CONFIG, engine: str = "mujoco",
               workers: int | None = None, scheduler: str | None = None,
               nominal: bool = False) -> tuple[list[list[dict]], int]:
    """The runs behind :func:`twist_robustness`: per twist (k, 3), the :func:`judge` rows of
    its ``n`` perturbed pushes (same seeded starts for every twist), and the worker processes
    used (0: in this process). With ``nominal`` each twist's rows start with one more: the
    push from the nominal placement (no perturbation). Rows do not depend on the engine
    choice."""
    tw = np.atleast_2d(np.asarray(twists, dtype=float))
    config = replace(config, stop_factor=0.0)
    if length is None:
        length = config.drift_ratio * assembly_size(assembly)
    starts = sample_perturbations(assembly, n, length, angle, seed)
    if nominal:
        starts = np.concatenate([np.zeros((1, *starts.shape[1:])), starts])
    est = estimate_seconds(assembly, units, config, MotionSpec(twist=tuple(tw[0])),
                           len(starts), engine) * len(tw)
    w = choose_workers(est, workers) if scheduler is None else max(1, workers or 1)
    if w <= 1 and scheduler is None:
        return _run_twists(assembly, units, config, tw, starts, engine, RETURN_RATIO), 0
    from ..sweep.engine import dask_client, gather

    groups = [g for g in np.array_split(np.arange(len(tw)), min(len(tw), 4 * w)) if len(g)]
    with dask_client(scheduler, None if scheduler else w, metrics=()) as client:
        futures = [client.submit(_run_twists, assembly, units, config, tw[g], starts,
                                 engine, RETURN_RATIO, pure=False) for g in groups]
        rows = [r for group in gather(client, futures) for r in group]
    return rows, int(w)


def _fractions(rows: list[list[dict]]) -> np.ndarray:
    return np.array([[sum(r["outcome"] == k for r in per) / len(per) for k in OUTCOMES]
                     for per in rows], dtype=float).reshape(-1, len(OUTCOMES))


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
    rows, _ = twist_rows(assembly, units, twists, n, length=length, angle=angle, seed=seed,
                         config=config, engine=engine, workers=workers, scheduler=scheduler)
    return _fractions(rows)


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


def distinct_twists(twists) -> tuple[np.ndarray, np.ndarray]:
    """The distinct push directions of (S, 3) segment twists (a twist and a faster copy of it
    are one push: the protocol sets the speed), first-seen order: ``(directions (k, 3),
    segment -> direction index (S,))``; each direction is the first segment's twist."""
    tw = np.atleast_2d(np.asarray(twists, dtype=float)).reshape(-1, 3)
    keys: dict[tuple, int] = {}
    first, owner = [], []
    for t in tw:
        scale = float(np.abs(t).max())
        key = tuple(np.round(t / scale, 12).tolist()) if scale > 0 else (0.0, 0.0, 0.0)
        if key not in keys:
            keys[key] = len(first)
            first.append(t)
        owner.append(keys[key])
    return np.array(first, dtype=float).reshape(-1, 3), np.array(owner, dtype=int)


def _late(per: list[dict], size: float) -> int:
    """Broken runs that nevertheless end back at the nominal placement (final deviation within
    ``RETURN_RATIO`` x size): parts that settled late, inside the slip-rate window (the last
    half of the push), not parts left behind (docs/physics.md 7c)."""
    return sum(r["outcome"] == "broken" and r["final_deviation"] <= RETURN_RATIO * size
               for r in per)


def certificate_robustness(assembly: Assembly, units: dict | None, trajectory, n: int, *,
                           length: float | None = None, angle: float = math.radians(2.0),
                           seed: int = 0, config: SimConfig = DEFAULT_CONFIG,
                           workers: int | None = None) -> dict:
    """The perturbation figure of a planned path's certificate (``plan --perturb N``): per
    distinct twist of ``trajectory`` (:func:`distinct_twists`), ``n`` perturbed pushes of the
    default protocol (:func:`twist_rows`, the same seeded starts for every twist), and the
    totals. A JSON-ready dict (lengths in scenario units, see :func:`certificate_units`);
    pure of the planner (it takes any object with ``twists`` and ``durations``)."""
    t0 = time.perf_counter()
    if length is None:
        length = config.drift_ratio * assembly_size(assembly)
    tw, owner = distinct_twists(getattr(trajectory, "twists", np.zeros((0, 3))))
    durations = np.asarray(getattr(trajectory, "durations", np.zeros(0)), dtype=float)
    rows, w = ([], 0) if not len(tw) else twist_rows(
        assembly, units, tw, n, length=length, angle=angle, seed=seed, config=config,
        workers=workers)
    per = []
    total = np.zeros(len(OUTCOMES), dtype=int)
    size = assembly_size(assembly)
    late = 0
    for i, r in enumerate(rows):
        c = np.array([sum(x["outcome"] == k for x in r) for k in OUTCOMES], dtype=int)
        total += c
        late += _late(r, size)
        per.append({"twist": [float(v) for v in tw[i]],
                    "segments": int((owner == i).sum()),
                    "planned_time": float(durations[owner == i].sum()) if len(durations) else 0.0,
                    **{f"{k}_fraction": float(c[j]) / n for j, k in enumerate(OUTCOMES)},
                    "assembled_fraction": float(c[0] + c[1]) / n,
                    "broken_back_at_nominal_fraction": _late(r, size) / n})
    runs = int(total.sum())

    def frac(j):
        return float(total[j]) / runs if runs else None

    return {"perturbations_per_twist": int(n), "twists": len(tw), "runs": runs,
            "perturb_length": float(length), "perturb_angle_deg": math.degrees(angle),
            "seed": int(seed), **{f"{k}_fraction": frac(j) for j, k in enumerate(OUTCOMES)},
            "assembled_fraction": (float(total[0] + total[1]) / runs if runs else None),
            "worst_assembled_fraction": (min(p["assembled_fraction"] for p in per)
                                         if per else None),
            "broken_back_at_nominal_fraction": late / runs if runs else None,
            "workers": int(w), "wall_time_s": time.perf_counter() - t0,
            "after_timed_part": True, "per_twist": per}


def certificate_units(length_unit: str) -> dict:
    """The units of :func:`certificate_robustness`'s numbers (``plan --json``)."""
    frac = "fraction of runs"
    return {"perturbations_per_twist": "runs", "twists": "distinct twists", "runs": "runs",
            "perturb_length": length_unit, "perturb_angle_deg": "deg",
            "seed": "seed (no unit)", **{f"{k}_fraction": frac for k in OUTCOMES},
            "assembled_fraction": frac, "worst_assembled_fraction": frac,
            "broken_back_at_nominal_fraction": frac,
            "workers": "worker processes (0: in process)", "wall_time_s": "s",
            "per_twist": {"twist": f"vx, vy in {length_unit}/s, w in rad/s",
                          "segments": "segments", "planned_time": "s",
                          **{f"{k}_fraction": frac for k in OUTCOMES},
                          "assembled_fraction": frac, "broken_back_at_nominal_fraction": frac}}


def certificate_lines(report: dict, length_unit: str = "") -> list[str]:
    """The ``plan --perturb`` lines of the summary."""
    u = f" {length_unit}" if length_unit else ""
    if not report["twists"]:
        return ["perturbation: no segment to push (nothing simulated)"]
    lines = [f"perturbation: {report['twists']} distinct twists x "
             f"{report['perturbations_per_twist']} perturbed pushes within "
             f"{report['perturb_length']:.4g}{u} and {report['perturb_angle_deg']:g} deg "
             f"(seed {report['seed']}): returned {100 * report['returned_fraction']:.0f} %, "
             f"displaced but assembled {100 * report['displaced_fraction']:.0f} %, broken "
             f"{100 * report['broken_fraction']:.0f} % of {report['runs']} runs; worst twist "
             f"assembled {100 * report['worst_assembled_fraction']:.0f} % "
             f"({report['wall_time_s']:.1f} s after the timed part, not counted against the "
             "limit)"]
    if report["broken_back_at_nominal_fraction"]:
        lines.append(f"  note: {100 * report['broken_back_at_nominal_fraction']:.0f} % of the "
                     "runs count as broken but end back at the nominal placement: they settled "
                     "late, inside the slip-rate window (docs/physics.md 7c)")
    for p in report["per_twist"]:
        t = p["twist"]
        lines.append(f"  twist ({t[0]:.4g}, {t[1]:.4g}, {t[2]:.4g}) x {p['segments']} "
                     f"segments, {p['planned_time']:.2f} s: returned "
                     f"{100 * p['returned_fraction']:.0f} %, displaced "
                     f"{100 * p['displaced_fraction']:.0f} %, broken "
                     f"{100 * p['broken_fraction']:.0f} %")
    return lines


DEFAULT_MAP_CORS = 8
"""``map --perturb``'s default number of P CORs (both senses together). Measured cost per
run (default protocol, load ~1): 0.9 s CPU for one part, 1.0-1.2 s for the stacked pair and
Figs. 9 and 11, so 8 CORs x (8 perturbations + the unperturbed push) are about 75 s CPU
(docs/physics.md 7b)."""


def spread_points(points, k: int) -> np.ndarray:
    """Indices of ``k`` of ``points`` (m, 2) spread evenly over them, deterministically: the
    point nearest their centroid, then farthest-point additions, then a few k-medoids
    (Lloyd) rounds so each chosen point stands for the nearest ones. Sorted; all of them
    when m <= k. Ties go to the lowest index."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    m = len(pts)
    if k <= 0 or m == 0:
        return np.zeros(0, dtype=int)
    if m <= k:
        return np.arange(m)
    chosen = [int(np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))]
    d = np.linalg.norm(pts - pts[chosen[0]], axis=1)
    while len(chosen) < k:
        j = int(np.argmax(d))
        chosen.append(j)
        d = np.minimum(d, np.linalg.norm(pts - pts[j], axis=1))
    centres = np.array(chosen)
    for _ in range(20):
        dist = np.linalg.norm(pts[:, None, :] - pts[centres][None, :, :], axis=-1)
        owner = np.argmin(dist, axis=1)
        new = centres.copy()
        taken: set[int] = set()
        for c in range(k):
            members = np.flatnonzero(owner == c)
            if not len(members):
                taken.add(int(new[c]))
                continue
            order = members[np.argsort(np.linalg.norm(pts[members] - pts[members].mean(axis=0),
                                                      axis=1), kind="stable")]
            pick = next((int(i) for i in order if int(i) not in taken), int(new[c]))
            new[c] = pick
            taken.add(pick)
        if np.array_equal(new, centres):
            break
        centres = new
    return np.sort(centres)


def spread_p_cors(cor_map, k: int) -> np.ndarray:
    """Indices into the map's samples (:class:`~stable_transport.twist_map.CorMap`) of up to
    ``k`` P CORs of both senses, evenly spread (:func:`spread_points`) over the P leaf cells
    of each sense: half each (the odd one to the sense with more P cells), and what one sense
    cannot fill goes to the other. Only CORs the classifier labelled P are chosen."""
    leaf = np.unique(np.asarray(cor_map.cell_sample)[np.asarray(cor_map.cell_label) == "P"])
    sense = np.asarray(cor_map.sense)[leaf]
    pools = {s: leaf[sense == s] for s in (-1, 1)}
    big, small = sorted((-1, 1), key=lambda s: (-len(pools[s]), s))
    want = {big: k - k // 2, small: k // 2}
    for a, b in ((big, small), (small, big)):
        spare = want[a] - len(pools[a])
        if spare > 0:
            want[a] -= spare
            want[b] += spare
    out = []
    for s in (-1, 1):
        pool = pools[s]
        pts = np.column_stack([np.asarray(cor_map.cor_x)[pool], np.asarray(cor_map.cor_y)[pool]])
        out.append(pool[spread_points(pts, min(want[s], len(pool)))])
    return np.concatenate(out).astype(int)


@dataclass(frozen=True)
class MapRobustness:
    """The ``map --perturb`` layer: per chosen P COR, its classifier margin, whether the P push
    is unique (:func:`stable_transport.uniqueness.uniqueness`: True, False or None), the
    outcome of the unperturbed push (``nominal``, one of :data:`OUTCOMES`), its perturbed
    pushes' outcome counts (``counts`` (k, 3) in :data:`OUTCOMES` order, of ``n`` runs each),
    ``late`` (k,) the broken ones that end back at nominal (settled late, see :func:`_late`),
    median / max settling distance of the runs not broken and the largest slip rate (per
    length pushed); lengths in scenario units."""

    cor: np.ndarray
    sense: np.ndarray
    margin: np.ndarray
    unique: tuple
    nominal: tuple
    counts: np.ndarray
    late: np.ndarray
    settling_median: np.ndarray
    settling_max: np.ndarray
    slip_rate_max: np.ndarray
    n: int
    length: float
    angle: float
    seed: int
    workers: int
    wall_time: float

    @property
    def fractions(self) -> np.ndarray:
        """(k, 3) fractions returned / displaced / broken."""
        return self.counts / max(self.n, 1)

    def layer(self) -> dict:
        """What :func:`stable_transport.plotting.plot_cor_map` draws (plain arrays)."""
        return {"cor": np.asarray(self.cor, float), "sense": np.asarray(self.sense, int),
                "returned": self.fractions[:, 0], "assembled": 1.0 - self.fractions[:, 2],
                "broken": self.counts[:, 2].astype(int), "n": self.n,
                "nominal_broken": np.array([v == "broken" for v in self.nominal], dtype=bool)}

    def summary(self) -> dict:
        """Per-COR rows and totals for ``map --json``."""
        names = {-1: "cw", 1: "ccw"}
        total = self.counts.sum(axis=0)
        runs = int(total.sum())
        per = []
        for i in range(len(self.sense)):
            per.append({"cor_x": float(self.cor[i, 0]), "cor_y": float(self.cor[i, 1]),
                        "sense": names[int(self.sense[i])], "margin": float(self.margin[i]),
                        "unique": self.unique[i], "nominal": self.nominal[i],
                        **{f"{k}_count": int(self.counts[i, j]) for j, k in enumerate(OUTCOMES)},
                        "broken_back_at_nominal_count": int(self.late[i]),
                        **{f"{k}_fraction": float(self.fractions[i, j])
                           for j, k in enumerate(OUTCOMES)},
                        "settling_distance_median": _opt(self.settling_median[i]),
                        "settling_distance_max": _opt(self.settling_max[i]),
                        "slip_rate_max_mm_per_m": _opt(1e3 * self.slip_rate_max[i])})
        return {"cors": len(self.sense), "perturbations_per_cor": self.n, "runs": runs,
                "perturb_length": self.length, "perturb_angle_deg": math.degrees(self.angle),
                "seed": self.seed,
                **{f"{k}_fraction": (float(total[j]) / runs if runs else None)
                   for j, k in enumerate(OUTCOMES)},
                "cors_with_broken_runs": int((self.counts[:, 2] > 0).sum()),
                "broken_back_at_nominal_runs": int(np.sum(self.late)),
                "cors_nominal_broken": sum(v == "broken" for v in self.nominal),
                "cors_not_unique": sum(v is False for v in self.unique),
                "workers": self.workers, "wall_time_s": self.wall_time, "per_cor": per}

    @staticmethod
    def field_units(length_unit: str) -> dict:
        lu = length_unit
        frac = "fraction of runs"
        return {"cors": "CORs", "perturbations_per_cor": "runs", "runs": "runs",
                "perturb_length": lu, "perturb_angle_deg": "deg", "seed": "seed (no unit)",
                **{f"{k}_fraction": frac for k in OUTCOMES},
                "cors_with_broken_runs": "CORs", "cors_nominal_broken": "CORs",
                "broken_back_at_nominal_runs": "runs",
                "cors_not_unique": "CORs",
                "workers": "worker processes (0: in process)", "wall_time_s": "s",
                "per_cor": {"cor_x": lu, "cor_y": lu, "sense": "cw or ccw",
                            "margin": "1 (classifier margin)",
                            "unique": "true / false / null (not decided)",
                            "nominal": "outcome of the unperturbed push",
                            **{f"{k}_count": "runs" for k in OUTCOMES},
                            "broken_back_at_nominal_count": "runs",
                            **{f"{k}_fraction": frac for k in OUTCOMES},
                            "settling_distance_median": lu, "settling_distance_max": lu,
                            "slip_rate_max_mm_per_m": "mm per m pushed"}}


def _opt(v):
    v = float(v)
    return v if math.isfinite(v) else None


def map_robustness(assembly: Assembly, units: dict | None, cor_map, n: int,
                   k: int = DEFAULT_MAP_CORS, *, length: float | None = None,
                   angle: float = math.radians(2.0), seed: int = 0,
                   config: SimConfig = DEFAULT_CONFIG, engine: str = "mujoco",
                   workers: int | None = None, scheduler: str | None = None) -> MapRobustness:
    """The ``map --perturb`` layer: :func:`twist_rows` of ``k`` evenly spread P CORs of the
    map (:func:`spread_p_cors`; unit rotations about them), the unperturbed push and ``n``
    perturbations each, all in one engine run (Dask when it pays), and the uniqueness of
    each P push. No P COR: an empty layer."""
    from ..twist import cor_twist

    t0 = time.perf_counter()
    if length is None:
        length = config.drift_ratio * assembly_size(assembly)
    idx = spread_p_cors(cor_map, k)
    cor = np.column_stack([np.asarray(cor_map.cor_x)[idx], np.asarray(cor_map.cor_y)[idx]])
    sense = np.asarray(cor_map.sense)[idx].astype(int)
    rows, w, unique = [], 0, ()
    if len(idx):
        from ..uniqueness import uniqueness

        twists = np.vstack([cor_twist(c[None], s) for c, s in zip(cor, sense, strict=True)])
        unique = tuple(uniqueness(assembly, twists, labels=["P"] * len(twists)).unique.tolist())
        rows, w = twist_rows(assembly, units, twists, n, length=length, angle=angle, seed=seed,
                             config=config, engine=engine, workers=workers, scheduler=scheduler,
                             nominal=True)
    nominal = tuple(per[0]["outcome"] for per in rows)
    rows = [per[1:] for per in rows]
    late = np.array([_late(per, assembly_size(assembly)) for per in rows], dtype=int)
    counts = np.array([[sum(r["outcome"] == o for r in per) for o in OUTCOMES] for per in rows],
                      dtype=int).reshape(-1, len(OUTCOMES))

    def stat(per, key, f):
        v = [r[key] for r in per if r[key] is not None and (key != "settling_distance"
                                                            or r["outcome"] != "broken")]
        return float(f(v)) if v else math.nan

    med = np.array([stat(p, "settling_distance", np.median) for p in rows], dtype=float)
    mx = np.array([stat(p, "settling_distance", np.max) for p in rows], dtype=float)
    slip = np.array([stat(p, "slip_rate", np.max) for p in rows], dtype=float)
    return MapRobustness(cor=cor, sense=sense, margin=np.asarray(cor_map.margin)[idx].astype(float),
                         unique=unique, nominal=nominal, counts=counts, late=late,
                         settling_median=med,
                         settling_max=mx,
                         slip_rate_max=slip, n=int(n), length=float(length), angle=float(angle),
                         seed=int(seed), workers=int(w), wall_time=time.perf_counter() - t0)


MAP_CSV_COLUMNS = ("cor_x", "cor_y", "sense", "margin", "unique", "nominal", "runs",
                   "returned", "displaced", "broken", "broken_back_at_nominal",
                   "returned_fraction", "assembled_fraction", "broken_fraction",
                   "settling_distance_median", "settling_distance_max",
                   "slip_rate_max_mm_per_m", "perturb_length", "perturb_angle_deg", "seed")


def write_perturb_map_csv(layer: MapRobustness, path) -> None:
    """``perturb_map.csv``: one row per chosen P COR (:data:`MAP_CSV_COLUMNS`; lengths in
    scenario units, slip rate in mm per m pushed, angle in degrees; ``unique`` true / false /
    empty (not decided); ``nominal`` the unperturbed push's outcome; empty = no value, e.g.
    no settling distance when every run broke). Nothing timed: the same seed gives the same
    bytes."""
    import csv

    def fmt(v):
        return "" if v is None or not math.isfinite(float(v)) else repr(float(v))

    names = {-1: "cw", 1: "ccw"}
    uq = {True: "true", False: "false"}
    fr = layer.fractions
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(MAP_CSV_COLUMNS)
        for i in range(len(layer.sense)):
            c = layer.counts[i]
            w.writerow([fmt(layer.cor[i, 0]), fmt(layer.cor[i, 1]), names[int(layer.sense[i])],
                        fmt(layer.margin[i]), uq.get(layer.unique[i], ""), layer.nominal[i],
                        str(layer.n), *(str(int(x)) for x in c), str(int(layer.late[i])),
                        fmt(fr[i, 0]), fmt(1.0 - fr[i, 2]), fmt(fr[i, 2]),
                        fmt(layer.settling_median[i]), fmt(layer.settling_max[i]),
                        fmt(1e3 * layer.slip_rate_max[i]), fmt(layer.length),
                        fmt(math.degrees(layer.angle)), str(layer.seed)])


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


__all__ = ["DEFAULT_MAP_CORS", "MAP_CSV_COLUMNS", "OUTCOMES", "RETURN_RATIO", "MapRobustness",
           "MotionSpec", "PerturbationStudy", "certificate_lines", "certificate_robustness",
           "certificate_units", "choose_workers", "deviation", "distinct_twists",
           "estimate_seconds", "judge", "map_robustness", "perturbation_study", "run_chunk",
           "sample_perturbations", "spread_p_cors", "spread_points", "trajectory_robustness",
           "twist_robustness", "twist_rows", "write_perturb_csv", "write_perturb_map_csv"]
