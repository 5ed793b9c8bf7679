"""What ``plan`` tells its user: the summary, the ``--json`` object (every number with its
unit), the live progress line, and the command itself (:func:`run_plan_cli`)."""

from __future__ import annotations

import math
import sys

from stable_transport.errors import PlanningFailed, StableTransportError, exit_status
from stable_transport.jsonout import dumps, number

from .plan import PlanResult, plan


def _num(x):
    """A JSON number, or null (with a ``<key>_reason``, :mod:`stable_transport.jsonout`)."""
    return None if x is None else number(x)


def _reproducibility(result: PlanResult) -> str:
    if not result.searched:
        return ("deterministic (nothing to plan)" if result.stopped_by == "zero-length" else
                "deterministic (closed form, no search)")
    if result.seed is None:
        return "unseeded: the run may differ"
    if result.steps is None:
        return (f"seed {result.seed} with a time limit only: the run may differ (give --steps "
                "for byte-identical files)")
    if result.stopped_by == "time":
        return (f"seed {result.seed}, {result.steps} steps, but the time limit ended the run "
                "first: the run may differ")
    return f"seed {result.seed} and {result.steps} steps: byte-identical files on any machine"


def _ended(result: PlanResult) -> str:
    return "converged" if result.stopped_by == "converged" else f"stopped by {result.stopped_by}"


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""


def summary(result: PlanResult, length_unit: str = "") -> str:
    """The ``plan`` summary; ``length_unit`` (the scenario's ``units.length``) names the unit
    of the lengths (durations and times are seconds, angles degrees)."""
    t, cs = result.trajectory, result.control_set
    rt = ", ".join("inf" if math.isinf(r) else f"{r:.4g}" for r in cs.min_turning_radius) \
        + _u(length_unit)
    lb = result.lower_bound
    if result.stopped_by == "zero-length":
        lines = ["found: yes (zero-length plan: the start is already within the goal tolerance;"
                 " no motion needed, no trajectory.csv)", "duration: 0.000 s"]
    else:
        lines = [
            f"found: yes ({result.planner}, {result.binding})",
            f"duration: {t.duration:.3f} s"
            + (f" (lower bound {lb.duration:.3f} s, ratio {result.ratio:.3f})" if lb else ""),
            f"length: {t.length:.4g}{_u(length_unit)}",
            f"control switches: {t.switches} ({t.n_segments} segments)"
            + (f", {result.loops} full loop(s)" if result.loops else ", no loops"),
            f"planning time: {result.total_time:.2f} s of the {result.time_limit:g} s limit "
            f"(search {result.search_time:.2f} s"
            + (f", first solution after {result.first_solution_time:.2f} s"
               if result.first_solution_time is not None else "")
            + f", {result.propagations} propagation steps; shortening {result.moves} moves, "
            f"{result.search_duration:.2f} s -> {t.duration:.2f} s, "
            f"{_ended(result)})",
            f"start-up: control set {result.control_set_time:.2f} s, kernels and modules "
            f"{result.startup_time:.2f} s (not counted against the limit)",
            f"reproducibility: {_reproducibility(result)}",
            f"minimum margin: {t.min_margin:.4g} (dimensionless; every segment labelled P)",
            f"certificate: {result.certificate}",
        ]
    k = len(cs.generators)
    lines.append(f"control set: {cs.kind} with {k} generator{'' if k == 1 else 's'}, "
                 f"{cs.motion_model}, min turning radius cw/ccw {rt}, coverage "
                 f"{100 * cs.coverage:.0f}% of the P set")
    for note in result.notes:
        lines.append(f"note: {note}")
    for f in result.files.values():
        lines.append(f"wrote {f}")
    return "\n".join(lines)


JSON_UNITS = {"duration": "s", "lower_bound": "s", "ratio": "1", "length": "{length}",
              "min_margin": "1", "time_limit": "s", "planning_time": "s", "search_time": "s",
              "first_solution_time": "s", "search_duration": "s", "control_set_time": "s",
              "startup_time": "s", "cpu_time": "s", "propagations": "steps",
              "moves": "moves", "steps": "steps", "segments": "1", "switches": "1",
              "loops": "full turns", "graph_states": "states", "graph_motions": "motions",
              "stage_times": "s"}
"""The unit of every number of ``plan --json`` (its ``units`` object; ``{length}`` is the
scenario's ``units.length``; "1": a pure number)."""


def as_json(result: PlanResult, length_unit: str = "") -> dict:
    """The ``plan --json`` object (non-finite numbers as null; ``units`` names each number's
    unit, issue 19)."""
    t, lb = result.trajectory, result.lower_bound
    units = {k: (length_unit or "length unit of the scenario") if v == "{length}" else v
             for k, v in JSON_UNITS.items()}
    return {
        "found": True, "planner": result.planner, "binding": result.binding,
        "duration": _num(t.duration), "lower_bound": _num(lb.duration if lb else None),
        "ratio": _num(result.ratio), "length": _num(t.length), "segments": t.n_segments,
        "switches": t.switches, "loops": result.loops, "min_margin": _num(t.min_margin),
        "time_limit": _num(result.time_limit), "steps": result.steps, "seed": result.seed,
        "planning_time": _num(result.total_time), "search_time": _num(result.search_time),
        "first_solution_time": _num(result.first_solution_time),
        "propagations": result.propagations, "moves": result.moves,
        "search_duration": _num(result.search_duration), "stopped_by": result.stopped_by,
        "deterministic": result.deterministic,
        "control_set_time": _num(result.control_set_time),
        "startup_time": _num(result.startup_time), "cpu_time": _num(result.cpu_time),
        "certificate": result.certificate or None,
        "graph_states": result.graph_states, "graph_motions": result.graph_motions,
        "stage_times": {k: _num(v) for k, v in result.stage_times},
        "files": {k: str(v) for k, v in result.files.items()},
        "units": units,
    }


class _Progress:
    """The live line on a terminal (stderr): elapsed / limit, best duration, its ratio to the
    lower bound, propagation steps. Nothing when stderr is not a terminal."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.active = bool(getattr(self.stream, "isatty", lambda: False)())
        self.shown = False

    def __call__(self, elapsed, limit, best, bound, steps):
        if not self.active:
            return
        if math.isfinite(best):
            ratio = f" ({best / bound:.3f}x the lower bound)" if bound > 0 else ""
            b = f"best {best:.2f} s{ratio}"
        else:
            b = "no path yet"
        self.stream.write(f"\r\x1b[Kplanning {elapsed:5.1f} / {limit:g} s: {b}, "
                          f"{steps} steps")
        self.stream.flush()
        self.shown = True

    def close(self):
        if self.shown:
            self.stream.write("\r\x1b[K")
            self.stream.flush()


def run_plan_cli(args) -> int:
    """``stable-transport plan SCENARIO [--out DIR] [--planner] [--time-limit] [--seed]
    [--steps] [--loops] [--json]``."""
    from stable_transport.scenario import load_scenario  # noqa: PLC0415

    want_json = bool(getattr(args, "json", False))
    n_perturb = getattr(args, "perturb_n", None)  # checked by the command line (cli.cmd_plan)
    bar = _Progress()
    try:
        scenario = load_scenario(args.scenario)
        from stable_transport.cli import warn_fragile  # noqa: PLC0415

        warn_fragile(scenario.assembly)  # nearly opposite friction edges: P narrowed (issue 21)
        result = plan(scenario, planner=getattr(args, "planner", None),
                      time_limit=getattr(args, "time_limit", None),
                      seed=getattr(args, "seed", None), steps=getattr(args, "steps", None),
                      out_dir=getattr(args, "out", None), progress=bar,
                      animate=bool(getattr(args, "animate", False)),
                      loops=getattr(args, "loops", None))
    except StableTransportError as err:
        bar.close()
        status, message = exit_status(err)
        if want_json and isinstance(err, PlanningFailed):
            print(dumps({"found": False, "status": str(err.status), "message": str(err),
                         "planning_time": _num(getattr(err, "planning_time", None)),
                         "units": {"planning_time": "s"}}))
        prefix = "found: no\n" if isinstance(err, PlanningFailed) and not want_json else ""
        print(prefix + message, file=sys.stderr)
        return status
    bar.close()
    units = getattr(scenario, "units", None)
    unit = (units.get("length", "") if isinstance(units, dict) else "") or ""
    report = None
    if n_perturb is not None:  # after the timed part, like --animate (issue 18 item 4)
        from stable_transport.simulation import perturb  # noqa: PLC0415

        length, angle = args.perturb_size_of(scenario.assembly)
        report = perturb.certificate_robustness(scenario.assembly, units, result.trajectory,
                                                n_perturb, length=length, angle=angle)
    if want_json:
        out = as_json(result, unit)
        if report is not None:
            out["perturbation"] = report
            out["units"]["perturbation"] = perturb.certificate_units(unit or "length unit")
        print(dumps(out))
    else:
        print(summary(result, unit)
              + ("" if report is None else "\n" + "\n".join(perturb.certificate_lines(report,
                                                                                       unit))))
    return 0
