"""``stable-transport simulate``: push a scenario's assembly and report (one job: the runner).

Bad input (scenario, arguments, trajectory CSV, a push longer than ``SimConfig.max_time``, the
``dart`` engine without its extra or with ``--floor contact``) is one line on stderr and exit
status 2. ``--json`` prints one JSON object through :func:`stable_transport.jsonout.dumps`, like
``classify`` and ``plan``: a figure that is not finite is ``null`` with a ``<key>_reason`` field
(never a bare ``Infinity``).
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import ScenarioError, UsageError
from ..jsonout import dumps
from .assess import assess
from .build import SimModel, build_model
from .config import (
    CONTACT_FLOOR,
    DEFAULT_CONFIG,
    ENGINES,
    FLOORS,
    SUPPORT_ON,
    SUPPORTS,
    SimConfig,
)
from .motion import Motion, check_duration, trajectory_motion, twist_motion
from .report import SIM_FILES, plot_perturbation, plot_poses, write_poses_csv
from .run import simulate

DART_HINT = ("--engine dart needs the optional DART engine: pip install "
             "'stable-transport[dart]' (or pip install dartpy)")


def config_from_args(args) -> SimConfig:
    """The configuration chosen by ``--floor``, ``--support``, ``--support-seed`` and
    ``--support-on``."""
    floor = getattr(args, "floor", None) or "coulomb"
    support = getattr(args, "support", None) or "uniform"
    seed = getattr(args, "support_seed", None)
    on = getattr(args, "support_on", None) or "part"
    if floor not in FLOORS:
        raise UsageError(f"must be one of {', '.join(FLOORS)}, got {floor!r}", argument="--floor")
    if support not in SUPPORTS:
        raise UsageError(f"must be one of {', '.join(SUPPORTS)}, got {support!r}",
                         argument="--support")
    if on not in SUPPORT_ON:
        raise UsageError(f"must be one of {', '.join(SUPPORT_ON)}, got {on!r}",
                         argument="--support-on")
    if seed is not None and not (isinstance(seed, int) and seed >= 0):
        raise UsageError(f"must be a whole number >= 0, got {seed!r}", argument="--support-seed")
    if floor == "contact":
        if support != "uniform" or on != "part":
            raise UsageError("a pressure distribution needs --floor coulomb",
                             argument="--support" if support != "uniform" else "--support-on")
        return CONTACT_FLOOR
    return replace(DEFAULT_CONFIG, support=support, support_seed=int(seed or 0), support_on=on)


def _twist_from_args(args, kind: str) -> np.ndarray:
    pre = getattr(args, "twist_value", None)  # the CLI's own parse of --cor/--translate/--twist
    if pre is not None:
        xi = np.asarray(pre, dtype=float).reshape(3)
        if not np.all(np.isfinite(xi)) or not np.any(xi):
            raise UsageError("the twist must be finite and not zero", argument=f"--{kind}")
        return xi
    if kind == "twist":
        xi = np.array(args.twist, dtype=float)
        if xi.shape != (3,) or not np.all(np.isfinite(xi)) or not np.any(xi):
            raise UsageError("needs three finite numbers vx vy w, not all zero", argument="--twist")
        return xi
    if kind == "cor":
        from ..twist import cor_twist

        sense = getattr(args, "sense", None)
        if sense not in ("cw", "ccw"):
            raise UsageError(f"must be cw or ccw, got {sense!r}", argument="--sense")
        cor = np.array(args.cor, dtype=float)
        if cor.shape != (2,) or not np.all(np.isfinite(cor)):
            raise UsageError("needs two finite numbers x y", argument="--cor")
        return np.asarray(cor_twist(cor, 1 if sense == "ccw" else -1)).reshape(3)
    from ..twist import translation_twist

    ang = float(args.translate)
    if not math.isfinite(ang):
        raise UsageError("needs a finite angle in degrees", argument="--translate")
    return np.asarray(translation_twist(math.radians(ang))).reshape(3)


def _motion_kind(args) -> str:
    given = [k for k in ("twist", "cor", "translate", "trajectory")
             if getattr(args, k, None) is not None]
    if len(given) != 1:
        raise UsageError("give exactly one of --twist, --cor, --translate, --trajectory"
                         f" (got {', '.join('--' + g for g in given) or 'none'})")
    return given[0]


def motion_from_args(sm: SimModel, args, trajectory=None) -> Motion:
    """The pusher motion the arguments ask for (``trajectory``: an already validated file)."""
    kind = _motion_kind(args)
    duration = getattr(args, "duration", None)
    if duration is not None:
        check_duration(float(duration), sm.config.max_time)
    if kind == "trajectory":
        return trajectory_motion(sm, trajectory.times, trajectory.poses, trajectory.twists,
                                 duration=duration)
    motion = twist_motion(sm, _twist_from_args(args, kind), duration=duration)
    return replace(motion, description=f"{motion.description} ({kind})")


MAX_PERTURB = 10_000
"""Most perturbed runs of one ``simulate --perturb``."""


def perturb_from_args(args, sm: SimModel, traj=None):
    """(MotionSpec, n, length, angle in radians) of ``--perturb N [--perturb-size L DEG]``."""
    from .perturb import MotionSpec

    n = args.perturb
    if not (isinstance(n, int) and 1 <= n <= MAX_PERTURB):
        raise UsageError(f"must be a whole number from 1 to {MAX_PERTURB}, got {n!r}",
                         argument="--perturb")
    size = getattr(args, "perturb_size", None)
    if size is None:
        length, deg = sm.config.drift_ratio * sm.size / sm.length_scale, 2.0
    else:
        length, deg = (float(v) for v in size)
    if not (math.isfinite(length) and math.isfinite(deg) and length >= 0 and 0 <= deg <= 90
            and (length > 0 or deg > 0)):
        raise UsageError(f"needs a length >= 0 and an angle from 0 to 90 degrees, not both "
                         f"zero; got {length:g} {deg:g}", argument="--perturb-size")
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 0:
        raise UsageError(f"must be 0 or more, got {workers}", argument="--workers")
    duration = getattr(args, "duration", None)
    if _motion_kind(args) == "trajectory":
        spec = MotionSpec(times=tuple(map(float, traj.times)),
                          poses=tuple(map(tuple, np.asarray(traj.poses, dtype=float).tolist())),
                          twists=tuple(map(tuple, np.asarray(traj.twists, dtype=float).tolist())),
                          duration=duration)
    else:
        spec = MotionSpec(twist=tuple(float(v) for v in _twist_from_args(args, _motion_kind(args))),
                          duration=duration)
    return spec, n, length, math.radians(deg)


def run_perturb(args, scenario, units, config, engine, sm, motion, spec, n, length, angle) -> int:
    """``simulate --perturb``: the nominal push, then the perturbation study (perturb.py)."""
    from .perturb import SHORT_PUSH, perturbation_study, write_perturb_csv

    if engine == "dart":
        from .dart import simulate as run
    else:
        run = simulate
    nominal = assess(run(sm, motion), scenario.assembly, config)
    study = perturbation_study(scenario.assembly, units, spec, n, length, angle,
                               seed=int(getattr(args, "seed", 0) or 0), config=config,
                               engine=engine, workers=getattr(args, "workers", None),
                               scheduler=getattr(args, "scheduler", None))
    lu = units.get("length", "m")
    summ = study.summary()
    report = {"scenario": scenario.name, "file": str(args.scenario), "motion": motion.description,
              "engine": engine, "length_unit": lu,
              "nominal": {"verdict": nominal.verdict, "failure": nominal.failure,
                          "slip_rate_mm_per_m": (None if nominal.slip_rate is None
                                                 else 1e3 * nominal.slip_rate),
                          "max_drift": nominal.max_drift},
              "perturbation": summ,
              "units": {"nominal": {"slip_rate_mm_per_m": "mm per m pushed",
                                    "max_drift": lu},
                        "perturbation": study.field_units(lu)}}
    out = getattr(args, "out", None)
    if out is not None:
        from ..outputs import output_set

        with output_set(Path(out), SIM_FILES) as stage:
            write_perturb_csv(study, scenario.assembly, stage / "perturb.csv")
            plot_perturbation(study, scenario.assembly, stage / "perturb.png", unit=lu,
                              title=f"{scenario.name}\n{motion.description}")
        report["out"] = str(out)
    if getattr(args, "json", False):
        print(dumps(report))
        return 0
    c = study.counts()
    print(f"{args.scenario}: {motion.description}: {n} perturbations within {length:.4g} {lu} "
          f"and {math.degrees(angle):g} deg (seed {study.seed}) [{engine}]")
    print(f"  nominal push: {nominal.verdict}"
          + (f" ({nominal.failure})" if nominal.failure else ""))
    print("  " + ", ".join(f"{k} {c[k]}/{n} = {100 * c[k] / n:.0f} %"
                           for k in ("returned", "displaced", "broken")))
    if summ["settling_distance_median"] is not None:
        print(f"  settling distance (not broken): median {summ['settling_distance_median']:.4g} "
              f"{lu} ({summ['settling_distance_median_sizes']:.3g} assembly sizes), max "
              f"{summ['settling_distance_max']:.4g} {lu}; back at nominal = within "
              f"{summ['return_tolerance']:.3g} {lu}")
    if summ["distance_pushed_sizes"] < SHORT_PUSH:
        print(f"  note: pushed only {summ['distance_pushed_sizes']:.2g} assembly sizes; parts "
              "still settling in the second half of the push count as broken (drop "
              "--duration for the 2-size protocol)")
    where = "in process" if study.workers == 0 else f"{study.workers} Dask worker processes"
    print(f"  {study.wall_time:.1f} s wall, {where}"
          + (f"; wrote {Path(out) / 'perturb.csv'} and {Path(out) / 'perturb.png'}"
             if out is not None else ""))
    return 0


def simulate_report(scenario, args, result, outcome, engine: str, config: SimConfig,
                    units: dict) -> dict:
    """The ``--json`` object: the verdict and its figures (:meth:`Outcome.summary`), the run's
    settings; every number's unit is in ``units`` (fixed units also in the key's name).
    ``length_unit`` is the scenario's; ``push_time`` is the former name of ``push_time_s``."""
    lu = units.get("length", "m")
    summary = outcome.summary()
    field_units = outcome.field_units(lu)
    report = {"scenario": scenario.name, "file": str(args.scenario),
              "motion": result.description, **summary,
              "length_unit": lu, "engine": engine, "floor": config.floor,
              "support": config.support if config.floor == "coulomb" else None,
              "support_seed": config.support_seed if config.floor == "coulomb" else None,
              "support_on": config.support_on if config.floor == "coulomb" else None,
              "push_time_s": float(result.times[-1]), "steps": result.steps,
              "stopped_early": result.stopped_early, "settle_shift": result.settle_shift,
              "assembly_size": result.size, "push_time": float(result.times[-1])}
    report["units"] = {**field_units, "push_time_s": "s", "push_time": "s",
                       "steps": "engine steps", "support_seed": "seed (no unit)",
                       "settle_shift": lu, "assembly_size": lu}
    return report


def print_summary(args, report: dict, result, outcome, engine: str, config: SimConfig,
                  gif=None) -> None:
    """The human-readable summary: the verdict, its rate and drift, each with its unit."""
    unit = report["length_unit"]
    state = {"held": "held (stayed assembled)", "broken": f"broke ({outcome.failure})",
             "sliding": f"sliding ({outcome.failure}; breaks if pushed further)"}[outcome.verdict]
    support = f", {config.support} support" if config.floor == "coulomb" else ""
    print(f"{args.scenario}: {result.description}: {state} [{engine}, {config.floor} "
          f"floor{support}]")
    rate = ("not measured (push too short)" if outcome.slip_rate is None
            else f"{1e3 * outcome.slip_rate:.3g} mm/m")
    print(f"  slip rate {rate} (limit {1e3 * outcome.slip_rate_limit:g} mm/m) over the last "
          f"{100 * config.rate_window:g} % of {outcome.distance_pushed:.4g} {unit} pushed")
    print(f"  max drift {outcome.max_drift:.4g} {unit}, final drift "
          f"{outcome.final_drift:.4g} {unit} (threshold {outcome.drift_threshold:.4g} {unit}); "
          "max drift angle "
          f"{outcome.max_drift_angle:.3g} deg (threshold {outcome.drift_angle_threshold:g} deg)")
    print(f"  pushed {report['push_time_s']:.3g} s in {result.steps} steps"
          f"{' (stopped early)' if result.stopped_early else ''}; max penetration "
          f"{outcome.max_penetration:.3g} {unit}")
    if gif is not None:
        out = Path(report["out"])
        print(f"  wrote {out / 'poses.csv'}, {out / 'poses.png'}, {out / 'model.xml'} and "
              f"{out / 'sim.gif'} ({gif.frames} frames, {gif.bytes / 1024:.0f} KiB)")


def run_simulate_cli(args) -> int:
    """Push a scenario's assembly in MuJoCo (or DART) and report.

    Prints a summary (or one JSON object with ``--json``) and writes ``poses.csv``,
    ``poses.png`` and ``model.xml`` into ``--out``. Exit 0 when it ran (whatever the outcome),
    2 on bad input.
    """
    from ..scenario import load_scenario

    engine = getattr(args, "engine", None) or "mujoco"
    try:
        if engine not in ENGINES:
            raise UsageError(f"must be one of {', '.join(ENGINES)}, got {engine!r}",
                             argument="--engine")
        if engine == "dart":
            from . import dart

            if not dart.available():
                print(DART_HINT, file=sys.stderr)
                return 2
        config = config_from_args(args)
        if engine == "dart" and config.floor != "coulomb":
            raise UsageError("the dart engine has no floor contact (its parts feel only the "
                             "Coulomb support friction); use --floor coulomb",
                             argument="--floor")
        kind = _motion_kind(args)
        scenario = load_scenario(args.scenario)
        units = dict(getattr(scenario, "units", None) or {})
        traj = None
        if kind == "trajectory":
            from stable_transport.trajectory import read_trajectory

            traj = read_trajectory(args.trajectory, assembly=scenario.assembly, units=units)
        sm = build_model(scenario.assembly, units, config)
        motion = motion_from_args(sm, args, traj)
        if getattr(args, "out", None) is not None:
            from ..outputs import prepare_output_dir

            prepare_output_dir(args.out)  # a bad --out fails before the simulation
    except UsageError as err:
        print(str(err), file=sys.stderr)
        return 2
    except ScenarioError as err:
        if err.file is None and err.key == "trajectory":  # the motion's limits on the file
            err = ScenarioError(err.message, file=str(args.trajectory))
        print(str(err), file=sys.stderr)
        return 2
    if getattr(args, "perturb", None) is not None:
        try:
            spec, n, length, angle = perturb_from_args(args, sm, traj)
        except UsageError as err:
            print(str(err), file=sys.stderr)
            return 2
        return run_perturb(args, scenario, units, config, engine, sm, motion, spec, n, length,
                           angle)
    if engine == "dart":
        result = dart.simulate(sm, motion)
    else:
        result = simulate(sm, motion)
    outcome = assess(result, scenario.assembly, config)
    report = simulate_report(scenario, args, result, outcome, engine, config, units)
    out = getattr(args, "out", None)
    if out is not None:
        from ..outputs import output_set
        from .executed import executed_files, executed_names

        out = Path(out)
        with output_set(out, SIM_FILES + executed_names(scenario.assembly.n_parts)) as stage:
            if motion.clock is not None:  # a planned trajectory: planned versus executed
                files = executed_files(result, motion, scenario.assembly, traj.times,
                                       traj.poses)
                for name, tr in files.items():
                    tr.write_csv(stage / name, assembly=scenario.assembly, units=units)
                report["executed"] = executed_names(scenario.assembly.n_parts)
            write_poses_csv(result, stage / "poses.csv", outcome)
            plot_poses(result, scenario.assembly, outcome, stage / "poses.png")
            (stage / "model.xml").write_text(sm.xml)
            from ..animation import write_sim_gif

            gif = write_sim_gif(stage / "sim.gif", scenario.assembly, result.times,
                                result.pusher, result.parts, outcome.drift,
                                drift_threshold=outcome.drift_threshold,
                                part_names=result.part_names, units=units.get("length"),
                                title=result.description)
        report["out"] = str(out)
        report["animation"] = {"frames": gif.frames, "bytes": gif.bytes}
        report["units"]["animation"] = {"frames": "frames", "bytes": "bytes"}
    if getattr(args, "json", False):
        print(dumps(report))
    else:
        print_summary(args, report, result, outcome, engine, config,
                      gif if out is not None else None)
    return 0


__all__ = ["DART_HINT", "config_from_args", "motion_from_args", "print_summary",
           "run_simulate_cli", "simulate_report"]
