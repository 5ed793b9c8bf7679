"""Metrics of one sweep variant (runs on a Dask worker, or directly: the same function).

Per variant, after validating its data exactly as a scenario file
(:func:`stable_transport.scenario.scenario_from_dict`; ``contacts: auto`` is recomputed):

* ``translation_width``: degrees of P translation directions
  (:func:`stable_transport.labels.stable_translations`, Section V-C).
* ``sphere_coverage``: area fraction of the unit velocity sphere
  ``vx^2 + vy^2 + (l w)^2 = 1`` that is P, both senses: the labels of a Fibonacci lattice of
  ``SPHERE_SAMPLES`` points (equal-area, deterministic), classified in one batched call. ``l``
  is the scenario's ``map.length_scale``, else the assembly size (the map's own default needs
  a whole COR map).
* ``turning_radius_cw`` / ``_ccw``: the least turning radius of each sense of the certified
  control set (:func:`stable_transport.control_set.build_control_set` with the scenario's
  ``planning.min_margin``, default 0.25), ``inf`` where the set has no turn of that sense,
  empty when the assembly has no certified control set.
* ``plan_duration``: the planned path's duration for the scenario's planning query with the
  variant's ``planning.seed`` and a budget of ``sweep.plan_steps`` propagation steps
  (reproducible on any machine); empty when no path was found.
* ``min_margin``: the least margin over the certified control set's samples (the set is grown
  until this reaches the required margin, so it says how close to it the set was cut).
* ``eval_time``: wall-clock seconds of the evaluation on its worker (not reproducible).

A variant the scenario rules reject is a row with status ``invalid`` and the one-line message;
an unexpected error is ``failed`` with its type and message. Neither stops the sweep.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import PlanningFailed, ScenarioError
from ..scenario import DEFAULT_MIN_MARGIN, Scenario, scenario_from_dict

SPHERE_SAMPLES = 4000
"""Points of the Fibonacci lattice on the velocity sphere (coverage resolution 1/4000)."""
MODEL_METRICS = ("translation_width", "sphere_coverage", "turning_radius")
"""The metrics that need no planner (the warm-up's default)."""
METRIC_COLUMNS = {"translation_width": ("translation_width",),
                  "sphere_coverage": ("sphere_coverage",),
                  "turning_radius": ("turning_radius_cw", "turning_radius_ccw"),
                  "plan_duration": ("plan_duration",)}
"""CSV columns of each metric."""


@dataclass(frozen=True)
class Task:
    """What a worker needs to evaluate one variant (small and picklable)."""

    id: str
    content: str
    data: dict
    file: str
    metrics: tuple[str, ...]
    plan_steps: int


def metric_columns(metrics) -> tuple[str, ...]:
    """The value columns of a sweep's rows: its metrics' columns, then ``min_margin``."""
    return tuple(c for m in metrics for c in METRIC_COLUMNS[m]) + ("min_margin",)


def objective_value(values: dict, objective: str) -> float | None:
    """The ranking value of a row's metric ``values`` (None when missing)."""
    if objective == "turning_radius":
        a, b = values.get("turning_radius_cw"), values.get("turning_radius_ccw")
        return None if a is None or b is None else max(a, b)
    v = values.get(objective)
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else v


def sphere_length_scale(scenario: Scenario) -> float:
    """``map.length_scale`` when the scenario gives it, else the assembly size."""
    from ..twist_map import assembly_size

    spec = scenario.map
    if spec is not None and spec.length_scale is not None:
        return float(spec.length_scale)
    return assembly_size(scenario.assembly)


def sphere_coverage(scenario: Scenario, samples: int = SPHERE_SAMPLES) -> float:
    """Fraction of the Fibonacci lattice on the velocity sphere labelled P."""
    from ..control_set import _fibonacci_sphere  # the control set's coverage lattice
    from ..labels import analyze

    s = _fibonacci_sphere(samples)
    ell = sphere_length_scale(scenario)
    twists = np.column_stack([s[:, 0], s[:, 1], s[:, 2] / ell])
    return float(np.count_nonzero(analyze(scenario.assembly, twists).labels == "P") / samples)


def plan_duration(scenario: Scenario, *, seed: int, steps: int) -> float | None:
    """Duration of the planned path (None: no path), with ``seed`` and a budget of ``steps``
    propagation steps (:func:`stable_transport.planners.plan.plan`: byte-identical results on any
    machine
    unless the scenario's time limit ends the run first). The one place the sweep calls the
    planner."""
    from stable_transport.planners.plan import plan

    try:
        result = plan(scenario, seed=seed, steps=steps, out_dir=None)
    except PlanningFailed:
        return None
    if not result.deterministic and result.stopped_by != "zero-length":
        raise NotRepeatable("the scenario's time limit stopped the planner before its step "
                            "budget (an overloaded or slow machine), so this row would not "
                            "repeat; --resume evaluates it again")
    return float(result.trajectory.duration)


class NotRepeatable(RuntimeError):
    """A result that another run would not reproduce (its row is ``failed``)."""


def _control_set(scenario: Scenario):
    from ..control_set import NoStableMotion, build_control_set

    spec = scenario.planning
    try:
        return build_control_set(
            scenario.assembly, speed_linear=spec.speed_linear if spec else 1.0,
            speed_angular=spec.speed_angular if spec else 1.0,
            min_margin=spec.min_margin if spec else DEFAULT_MIN_MARGIN)
    except NoStableMotion:
        return None


def compute_metrics(scenario: Scenario, metrics, *, plan_steps: int) -> dict:
    """Every value column of :func:`metric_columns` (None where empty) for a scenario."""
    from ..cache import cached_wrench_cone
    from ..labels import stable_translations

    cached_wrench_cone(scenario.assembly)  # facets from (or into) the on-disk cache
    out: dict = {}
    if "translation_width" in metrics:
        out["translation_width"] = math.degrees(stable_translations(scenario.assembly).width)
    if "sphere_coverage" in metrics:
        out["sphere_coverage"] = sphere_coverage(scenario)
    cs = _control_set(scenario)
    if "turning_radius" in metrics:
        cw, ccw = cs.min_turning_radius if cs is not None else (None, None)
        out["turning_radius_cw"], out["turning_radius_ccw"] = cw, ccw
    if "plan_duration" in metrics:
        out["plan_duration"] = (plan_duration(scenario, seed=scenario.planning.seed,
                                              steps=plan_steps)
                                if scenario.planning is not None else None)
    out["min_margin"] = cs.certified_margin if cs is not None else None
    return {c: (None if out.get(c) is None else float(out[c]))
            for c in metric_columns(metrics)}


def warm_up(metrics=MODEL_METRICS) -> float:
    """Pay a fresh process's first-use costs before it evaluates variants (a Dask worker at
    cluster start, the benchmark's single process before its clock starts): import the
    evaluation's modules (HiGHS, Normaliz, python-flint, scipy's optimize, sparse and spatial,
    the on-disk cache; with ``plan_duration`` the planner, OMPL and its compiled kernels; 0.3
    to 0.5 s of CPU for the Fig. 9 sweep's first variant otherwise) and run every metric
    once on a two-part stack (:func:`stable_transport.examples.block_stack`) in memory only:
    nothing is written to the on-disk cache, and its control set bypasses the in-memory memo.
    Returns the seconds it took. A failure is left for the variants to report in their rows.
    """
    t0 = time.perf_counter()
    try:
        import highspy  # noqa: F401
        import scipy.optimize  # noqa: F401  (facets' subspace certificates: linprog)
        import scipy.sparse  # noqa: F401  (LP matrices)
        import scipy.spatial  # noqa: F401  (the control set's hull)

        from .. import cache, twist_map  # noqa: F401
        from .. import control_set as csm
        from ..cone import wrench_cone
        from ..examples import block_stack
        from ..labels import analyze, stable_translations

        a = block_stack(2)
        wrench_cone(a)  # exact facets: Normaliz in-process, python-flint, pruning LPs
        stable_translations(a)
        s = csm._fibonacci_sphere(64)
        analyze(a, np.column_stack([s[:, 0], s[:, 1], s[:, 2] / 100.0]))
        csm.build_control_set(a, speed_linear=1.0, speed_angular=1.0, memo=False)
        if "plan_duration" in metrics:
            from stable_transport.planners import fastgeom, ompl_adapter  # noqa: F401
            from stable_transport.planners import plan as _plan  # noqa: F401

            fastgeom.warm_up()
    except Exception:  # noqa: BLE001, S110 - the variants' rows will say what is missing
        pass
    return time.perf_counter() - t0


def evaluate(task: Task) -> dict:
    """The row of one variant: ``id``, ``content``, every value column, ``status``, ``error``
    and ``eval_time`` (module docstring). Never raises for a bad variant."""
    t0 = time.perf_counter()
    values = dict.fromkeys(metric_columns(task.metrics))
    status, error = "ok", ""
    try:
        scenario = scenario_from_dict(copy.deepcopy(task.data), file=task.file)  # shared
        values = compute_metrics(scenario, task.metrics, plan_steps=task.plan_steps)
    except ScenarioError as exc:
        status, error = "invalid", str(exc)
    except Exception as exc:  # noqa: BLE001 - one variant's failure is its row, not the sweep's
        status, error = "failed", f"{type(exc).__name__}: {exc}"
    return {"id": task.id, "content": task.content, "values": values, "status": status,
            "error": " ".join(error.split()), "eval_time": time.perf_counter() - t0}
