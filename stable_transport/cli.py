"""The command line: ``stable-transport classify | map | plan | simulate | benchmark | export |
sweep`` (composition root).

Degrees where a person types angles (``--translate DEG``), radians inside. Bad input (a bad
argument, ``--out`` or scenario file) is one line on stderr and exit status 2; a planner that
finds no path exits 1; any other error this package raises on purpose is one line and exit 1;
Ctrl-C exits 130 and SIGTERM 143 after cleaning up, with the one line ``interrupted``; a closed
output pipe (``... | head``) exits 141 without a message, as if by SIGPIPE. Numeric
arguments take any notation (``--cor -1e3 5``) and are checked against
:mod:`stable_transport.limits`.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import math
import os
import re
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from . import limits
from .errors import (
    CtrlC,
    Interrupted,
    ScenarioError,
    StableTransportError,
    UsageError,
    exit_status,
    one_line,
)

if TYPE_CHECKING:
    import numpy as np

SENSES = {"cw": -1, "ccw": 1}
MAP_FILES = ("map.csv", "cor_map.png", "sphere.png", "perturb_map.csv")
METHODS = ("facets", "lp")


# --- argument parsing ------------------------------------------------------------------------

_NEGATIVE_NUMBER = re.compile(r"^-(?:(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:[eE][-+]?\d+)?"
                              r"|inf|infinity|nan)$", re.IGNORECASE)
"""What argparse must read as a negative number, not an option: ``-5``, ``-1e3``, ``-.5``,
``-inf`` (argparse's own pattern misses scientific notation, so ``--cor -1e3 5`` failed)."""


class _Parser(argparse.ArgumentParser):
    """Argument errors are one line, ``stable-transport map: --region: ...``, exit status 2
    (``--help`` is unchanged); negative numbers in any notation are values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):
        message = re.sub(r"^argument ([^:]+): ", lambda m: m.group(1).split("/")[-1] + ": ",
                         message)
        message = " ".join(message.split())
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def _number(text: str) -> float:
    """Any number Python can read (``1e3``, ``-inf``...); garbage is one clear line."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _workers(text: str):
    """``--workers``: ``auto`` or a whole number (its range is checked by the sweep)."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number or auto, got {text!r}") \
            from None


def _int(text: str) -> int:
    """A whole number (its range is checked with the scenario: one line, exit 2)."""
    try:
        return int(text.strip().replace("_", ""), 10) if len(text) < 40 else int("x")
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text[:40]!r}") \
            from None


def _finite(text: str) -> float:
    value = _number(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def _add_twist_options(p: argparse.ArgumentParser, *, trajectory: bool = False) -> None:
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--cor", nargs=2, type=_finite, metavar=("X", "Y"),
                   help="rotation about this centre of rotation (with --sense)")
    g.add_argument("--translate", type=_finite, metavar="DEG",
                   help="translation in this direction, degrees counter-clockwise from +x")
    g.add_argument("--twist", nargs=3, type=_finite, metavar=("VX", "VY", "W"),
                   help="the twist itself: velocity of the assembly frame origin and w (rad)")
    if trajectory:
        g.add_argument("--trajectory", metavar="CSV", help="a trajectory CSV from 'plan'")
        _add_force_option(p)
    p.add_argument("--sense", choices=sorted(SENSES), help="rotation sense for --cor")


def _add_force_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true",
                   help="use a trajectory CSV that has no metadata line (nothing then says "
                        "which assembly it was planned for)")


def _add_perturb_run_options(p: argparse.ArgumentParser, size_type, count_type, *,
                             seed_note: str = "", scheduler_note: str = "") -> None:
    """The options of a ``--perturb`` run that ``map`` and ``simulate`` share: the perturbation
    size, its seed, the workers and a Dask scheduler."""
    p.add_argument("--perturb-size", type=size_type, nargs=2, metavar=("LENGTH", "DEG"),
                   help="largest start displacement (scenario length unit) and rotation "
                        "(degrees) of each part (default: 2 %% of the assembly size and 2 deg)")
    p.add_argument("--seed", type=_seed, default=0, metavar="S",
                   help=f"seed of the perturbations (default 0{seed_note})")
    p.add_argument("--workers", type=count_type, metavar="W",
                   help="worker processes for --perturb (default: Dask processes when the "
                        "estimated work pays for them, else in process; 0: in process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help=f"run --perturb on an existing Dask scheduler{scheduler_note}")


def build_parser() -> argparse.ArgumentParser:
    from .scenario import LOOPS, PLANNERS

    parser = _Parser(
        prog="stable-transport",
        description="Stable transport of planar assemblies by pushing: P/I/U labels of pushing "
                    "motions, twist-space maps and stable-push path planning.")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("classify", help="label one pushing motion P, I or U",
                       description="Print the label (P, I or U) of one pushing motion.")
    p.add_argument("scenario", help="scenario YAML file")
    _add_twist_options(p)
    p.add_argument("--method", choices=METHODS, default="facets",
                   help="P test: facets of the wrench cone (default) or linear programs")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (label, twist, margin, method, solver status)")
    p.set_defaults(run=cmd_classify)

    p = sub.add_parser("map", help="label CORs on an adaptive grid and draw the twist-space map",
                       description="Write map.csv, cor_map.png and sphere.png (with --perturb "
                                   "also perturb_map.csv) to DIR and print a summary (Section "
                                   "VI of the paper).")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--region", nargs=4, type=_finite, metavar=("XMIN", "YMIN", "XMAX", "YMAX"),
                   help="box of CORs (default: scenario map.region, else around the assembly)")
    p.add_argument("--resolution", type=_positive, metavar="R",
                   help="finest cell side (default: scenario map.resolution, else size/20)")
    p.add_argument("--method", choices=METHODS, default="facets", help="P test (see classify)")
    p.add_argument("--length-scale", type=_positive, metavar="L",
                   help="l of the velocity sphere (default: closest P COR at 40 deg latitude)")
    p.add_argument("--margin", action="store_true", help="shade P cells by their margin")
    p.add_argument("--perturb", type=_int, metavar="N",
                   help="perturbation layer (MuJoCo): push N times from random displaced and "
                        "rotated starts about each of --perturb-cors evenly spread P CORs, "
                        "draw the fraction returned to nominal on cor_map.png and write "
                        "perturb_map.csv. Costs K x N MuJoCo runs of about 1 s CPU each (0.9 s for "
                        "one part, 1.2 s for Fig. 9's three, on an idle core; docs/physics.md), "
                        "plus one unperturbed run per COR: N 8 with the default K is about "
                        "75 s CPU, minutes on a busy machine")
    p.add_argument("--perturb-cors", type=_int, metavar="K",
                   help="P CORs of the perturbation layer, both senses together, evenly "
                        "spread over the P regions (default 8)")
    _add_perturb_run_options(p, _finite, _int, seed_note="; same seed, same perturb_map.csv",
                             scheduler_note=" (as simulate)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (counts, files, and the perturbation layer "
                        "with units) instead of the summary")
    p.set_defaults(run=cmd_map)

    p = sub.add_parser("plan", help="plan a stable-push path (OMPL)",
                       description="Plan a path of stable pushes from the scenario's planning "
                                   "section, shorten it, print a summary with a proven lower "
                                   "bound on the duration, and write it to DIR. "
                                   "Reproducibility: with --seed and --steps the files are "
                                   "byte-identical on any machine; with a time limit only, "
                                   "the run may differ from machine to machine.")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--out", metavar="DIR",
                   help="output directory for trajectory.csv and path.png (and with --animate "
                        "path.gif, path.html; default: no files)")
    p.add_argument("--loops", type=str.lower, choices=LOOPS,
                   help="allow: keep a full turn of the assembly that makes the path faster; "
                        "avoid: plan without any (default: planning.loops, else allow)")
    p.add_argument("--planner", type=str.lower, choices=PLANNERS,
                   help="search strategy or OMPL planner (default: the scenario's "
                        "planning.planner, else lattice)")
    p.add_argument("--time-limit", type=_time_limit, metavar="S",
                   help="wall-clock limit, seconds, on the search and everything after it "
                        f"({limits.TIME_LIMIT_RANGE[0]:g} to {limits.TIME_LIMIT_RANGE[1]:g}; "
                        "default: planning.time_limit); the control-set build is reported "
                        "separately")
    p.add_argument("--seed", type=_seed, metavar="N",
                   help=f"random seed (0 to {limits.MAX_SEED})")
    p.add_argument("--steps", type=_steps, metavar="N",
                   help="work budget in propagation steps (default: planning.steps): with a "
                        "seed, the same steps give byte-identical files on any machine")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (duration, lower_bound, ratio, ...)")
    p.add_argument("--animate", action="store_true",
                   help="also write path.gif and a self-contained path.html of the push "
                        "(needs --out)")
    p.add_argument("--perturb", type=_int, metavar="N",
                   help="certificate figure (MuJoCo): for each distinct planned twist, N pushes "
                        "from random displaced and rotated starts (seed 0, 2 %% of the "
                        "assembly size and 2 deg unless --perturb-size); reports the fractions "
                        "returned / displaced but assembled / broken. Runs after the timed "
                        "part: the time limit is not affected (about 1 s CPU per run)")
    p.add_argument("--perturb-size", type=_finite, nargs=2, metavar=("LENGTH", "DEG"),
                   help="largest start displacement (scenario length unit) and rotation "
                        "(degrees) of each part for --perturb")
    p.set_defaults(run=cmd_plan)

    p = sub.add_parser("simulate", help="simulate a push with MuJoCo",
                       description="Simulate the assembly under one pushing motion or a planned "
                                   "trajectory.")
    p.add_argument("scenario", help="scenario YAML file")
    _add_twist_options(p, trajectory=True)
    p.add_argument("--out", metavar="DIR",
                   help="output directory for poses.csv, poses.png, model.xml and sim.gif")
    p.add_argument("--duration", type=float, metavar="S",
                   help="simulated push time, seconds (at most 600)")
    p.add_argument("--floor", choices=("coulomb", "contact"), default="coulomb",
                   help="support model: Coulomb support friction over a pressure distribution "
                        "(default) or the former MuJoCo floor contact")
    p.add_argument("--support", choices=("uniform", "dipod", "tripod", "random"),
                   default="uniform", help="pressure distribution of the coulomb floor, centred "
                                           "at each CM (default uniform)")
    p.add_argument("--support-seed", type=_seed, default=0, metavar="N",
                   help="seed of the dipod/tripod angle and the random weights (default 0)")
    p.add_argument("--support-on", choices=("part", "model"), default="part",
                   help="where the pressure lies: under each part or its support_area "
                        "(default), or on the area its support model certifies (paper: the "
                        "disk of radius r about the CM)")
    p.add_argument("--engine", choices=("mujoco", "dart"), default="mujoco",
                   help="mujoco (default) or dart: hard contacts, boxed LCP (optional extra)")
    p.add_argument("--perturb", type=int, metavar="N",
                   help="perturbation robustness: push N times from random displaced and "
                        "rotated starts (no overlap) and report the fractions returned / "
                        "displaced but assembled / broken (docs/physics.md)")
    _add_perturb_run_options(p, float, int)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("benchmark", help="benchmark OMPL planners (Planner Arena database)",
                       description="Run OMPL planners on scenarios and write OMPL benchmark "
                                   "logs, the Planner Arena database benchmark.db, "
                                   "summary.csv and benchmark.png to DIR.")
    p.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario YAML files")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--planners", metavar="LIST",
                   help="comma-separated planners (default: every available one of "
                        "sst,rrt,kpiece1,est)")
    p.add_argument("--runs", type=_positive_int, default=10, metavar="N",
                   help="runs per planner and scenario (default 10)")
    p.add_argument("--time-limit", type=_time_limit, metavar="S",
                   help="time limit per run, seconds (default: each scenario's)")
    p.add_argument("--seed", type=_seed, default=1, metavar="N",
                   help="run k uses seed N + k (default 1)")
    p.add_argument("--steps", type=_steps, metavar="N",
                   help="work budget per run in propagation steps (default: each scenario's "
                        "planning.steps): runs then repeat on any machine")
    p.add_argument("--simulate", action="store_true",
                   help="replay every found path in MuJoCo (property 'simulated assembled')")
    p.set_defaults(run=cmd_benchmark)

    p = sub.add_parser("export", help="export a planned trajectory (ROS 2 bag, TUM, JSON)",
                       description="Check a trajectory CSV from 'plan' against its scenario and "
                                   "write it in metres and radians (REP 103) as a ROS 2 bag, "
                                   "TUM poses or JSON.")
    p.add_argument("trajectory", metavar="TRAJECTORY.csv", help="trajectory CSV from 'plan'")
    p.add_argument("--scenario", required=True, metavar="SCENARIO",
                   help="the scenario it was planned for (units and checks)")
    p.add_argument("--format", required=True, choices=("ros2-bag", "tum", "json"),
                   help="ros2-bag (needs pip install 'stable-transport[ros]'), tum or json")
    p.add_argument("--out", required=True, metavar="PATH",
                   help="output file (tum, json; - for standard output) or bag directory "
                        "(ros2-bag), in a directory that exists")
    p.add_argument("--frame", default="map", metavar="NAME",
                   help="frame_id of the poses (default map)")
    _add_force_option(p)
    p.add_argument("--storage", choices=("sqlite3", "mcap"), default=None,
                   help="ros2-bag storage (default sqlite3; mcap is Jazzy's default)")
    p.add_argument("--stamp-offset", type=_finite, default=0.0, metavar="S",
                   help="seconds added to every ros2-bag stamp (tf2 reads 0 as 'latest')")
    p.set_defaults(run=cmd_export, out_is_dir=False)

    p = sub.add_parser("sweep", help="evaluate many variants of a scenario on Dask",
                       description="Evaluate every variant of the scenario's sweep: section "
                                   "(fixture design, robustness studies) in this process or on a "
                                   "Dask cluster and "
                                   "write sweep.csv, sweep.png and best.yaml to DIR.")
    p.add_argument("scenario", help="scenario YAML file with a sweep: section")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://host:8786 (default: this "
                        "machine, see --workers)")
    p.add_argument("--workers", type=_workers, metavar="N",
                   help="worker processes of the embedded cluster, or auto (default: the "
                        "variants run in this process, and one worker process per core is "
                        "started when the work pays for it)")
    p.add_argument("--worker-timeout", type=_positive, metavar="SECONDS",
                   help="how long to wait while --scheduler's cluster has no worker "
                        "(default 60)")
    p.add_argument("--resume", action="store_true",
                   help="keep the rows already in DIR/sweep.csv and evaluate the rest")
    p.add_argument("--dashboard", action="store_true",
                   help="give the embedded cluster Dask's dashboard, on 127.0.0.1 (readable "
                        "by anyone on this machine while the sweep runs)")
    p.set_defaults(run=cmd_sweep)
    parser.commands = sub.choices  # name -> sub-parser, for one-line errors from main()
    return parser


def twist_from_args(args: argparse.Namespace) -> np.ndarray | None:
    """The (3,) twist chosen by --cor/--sense, --translate (degrees) or --twist; None if none."""
    from .twist import cor_twist, translation_twist

    if getattr(args, "cor", None) is not None:
        return cor_twist(args.cor, SENSES[args.sense])[0]
    if getattr(args, "translate", None) is not None:
        return translation_twist(math.radians(math.fmod(args.translate, 360.0)))[0]
    if getattr(args, "twist", None) is not None:
        import numpy as np

        return np.array(args.twist, dtype=float)
    return None


def _check_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """What argparse cannot say (its types already refuse non-finite and non-positive numbers):
    --cor and --sense go together, no zero twist, a non-empty --region, --animate with --out."""
    if hasattr(args, "sense"):
        if args.cor is not None and args.sense is None:
            parser.error("--cor needs --sense cw|ccw")
        if args.cor is None and args.sense is not None:
            parser.error("--sense goes with --cor")
        if args.twist is not None and not any(args.twist):
            parser.error("--twist: the zero twist is not a motion")
    if getattr(args, "region", None) is not None:
        x0, y0, x1, y1 = args.region
        if not (x1 > x0 and y1 > y0):
            parser.error("--region: needs XMIN YMIN XMAX YMAX with XMAX > XMIN and YMAX > YMIN")
    if getattr(args, "animate", False) and args.out is None:
        parser.error("--animate: the animation is written to --out DIR; give --out")


def _output_dir(args: argparse.Namespace):
    """The command's ``--out`` when it names an output directory (``export --out`` names a
    file or a bag: the command checks it itself)."""
    return getattr(args, "out", None) if getattr(args, "out_is_dir", True) else None


def _check_out(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """A bad ``--out`` (a file, a dangling link, a read-only directory) fails before any work."""
    from .outputs import check_output_dir

    if _output_dir(args) is not None:
        try:
            check_output_dir(args.out)
        except UsageError as err:
            parser.error(str(err))


def _check_map_limits(args: argparse.Namespace, scenario) -> None:
    """``--region``, ``--resolution`` and ``--length-scale`` against the limits relative to the
    assembly size (:mod:`stable_transport.limits`)."""
    import numpy as np

    from .geometry import size_of
    from .scenario import region_problem

    a = scenario.assembly
    size = size_of([a.pusher.polygon, *(p.polygon for p in a.parts)])
    if args.region is not None:
        problem = region_problem(np.reshape(args.region, (2, 2)), size)
        if problem:
            raise UsageError(problem, argument="--region")
    lo, hi = size / limits.LENGTH_RATIO, size * limits.LENGTH_RATIO
    for name in ("resolution", "length_scale"):
        v = getattr(args, name)
        if v is not None and not lo <= v <= hi:
            raise UsageError(f"{v:g} is outside [{lo:g}, {hi:g}] (limits.LENGTH_RATIO times the "
                             f"assembly size {size:g}); leave it out for the default",
                             argument=f"--{name.replace('_', '-')}")


def _check_method(args: argparse.Namespace, scenario) -> None:
    """``--method lp`` enumerates 8^n corner combinations per twist: refused (exit 2) for an
    assembly with too many parts, before any work."""
    from .labels import MAX_LP_COMBINATIONS

    n = scenario.assembly.n_parts
    if getattr(args, "method", None) == "lp" and 8 ** n > MAX_LP_COMBINATIONS:
        most = int(math.log(MAX_LP_COMBINATIONS, 8))
        raise UsageError(f"lp enumerates 8^{n} = {8 ** n} corner combinations per twist, more "
                         f"than {MAX_LP_COMBINATIONS} (at most {most} parts); use --method "
                         "facets", argument="--method")


# --- helpers -----------------------------------------------------------------------------------

def _load_with_cone(path, args: argparse.Namespace | None = None):
    """The scenario, with its wrench cone read from (or written to) the on-disk cache (after
    the arguments that depend on the scenario are checked)."""
    from .cache import cached_wrench_cone

    scenario = _load(path)
    if args is not None:
        _check_method(args, scenario)
        if getattr(args, "command", None) == "map":
            _check_map_limits(args, scenario)
    cached_wrench_cone(scenario.assembly)
    return scenario


def warn_fragile(assembly) -> None:
    """One warning line on standard error when the assembly's cone is fragile
    (cone.p_assembly: P only where a narrowed cone proves it)."""
    from .cone import p_assembly

    note = p_assembly(assembly)[1]
    if note:
        print(f"warning: {note}", file=sys.stderr)


def _load(path: str):
    from .scenario import load_scenario

    return load_scenario(path)


def map_settings(scenario) -> dict:
    """The scenario's optional ``map:`` section (already checked by the loader) as keywords."""
    spec = getattr(scenario, "map", None)
    if spec is None:
        return {}
    return {k: getattr(spec, k) for k in ("region", "resolution", "length_scale")
            if getattr(spec, k, None) is not None}


def _describe_translations(tr) -> str:
    kind = getattr(tr, "kind", "empty")
    ivs = [(math.degrees(a), math.degrees(b)) for a, b in getattr(tr, "intervals", ())]
    if kind == "empty" or not ivs and kind != "full":
        return "No stable translation directions"
    if kind == "full":
        return "Every translation direction is stable"
    if kind == "antipodal":
        return ("Only the two opposite translation directions "
                + " and ".join(f"{a % 360:.1f} deg" for a, _ in ivs) + " are stable")
    return "Stable translations " + "; ".join(
        f"from {a % 360:.1f} to {b % 360:.1f} deg counter-clockwise ({b - a:.1f} deg wide)"
        for a, b in ivs)


def _positive(text: str) -> float:
    value = _finite(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return value


def _time_limit(text: str) -> float:
    value = _number(text)
    lo, hi = limits.TIME_LIMIT_RANGE
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"must be {lo:g} to {hi:g} seconds "
                                         f"(limits.TIME_LIMIT_RANGE), got {text!r}")
    return value


def _seed(text: str) -> int:
    try:
        value = int(text.strip().replace("_", ""), 10) if len(text) < 100 else None
    except ValueError:
        value = None
    if value is None or not 0 <= value <= limits.MAX_SEED:
        raise argparse.ArgumentTypeError(f"must be a whole number from 0 to {limits.MAX_SEED} "
                                         f"(limits.MAX_SEED), got {text[:40]!r}")
    return value


def _whole(text: str, hi: int, name: str) -> int:
    try:
        value = int(text.strip().replace("_", ""), 10) if len(text) < 40 else None
    except ValueError:
        value = None
    if value is None or not 1 <= value <= hi:
        raise argparse.ArgumentTypeError(f"must be a whole number from 1 to {hi}{name}, "
                                         f"got {text[:40]!r}")
    return value


def _positive_int(text: str) -> int:
    return _whole(text, 1_000_000, "")


def _steps(text: str) -> int:
    return _whole(text, limits.MAX_STEPS, " (limits.MAX_STEPS)")


# --- commands ----------------------------------------------------------------------------------

def _margin_reason(margin: float, note: str) -> str | None:
    if math.isfinite(margin):
        return None
    if math.isnan(margin):
        return ("no margin: the wrench cone's facets are not available, so the label came from "
                "linear programs" + (f" ({note})" if note else ""))
    if margin > 0:
        return "unbounded: the wrench cone is the whole space (force closure)"
    return "unbounded below"


def cmd_classify(args: argparse.Namespace) -> int:
    import numpy as np

    from .jsonout import dumps, number
    from .labels import analyze
    from .twist import twist_cor

    scenario = _load_with_cone(args.scenario, args)
    twist = twist_from_args(args)
    result = analyze(scenario.assembly, twist.reshape(1, 3), method=args.method)
    label = str(result.labels[0])
    if result.note:
        print(f"note: {result.note}", file=sys.stderr)
    if not args.json:
        print(label)
        return 0
    cor, sense = twist_cor(twist.reshape(1, 3))
    margin = float(np.asarray(result.margin, dtype=float).reshape(-1)[0])
    out = {
        "scenario": getattr(scenario, "name", None),
        "label": label,
        "twist": [float(x) for x in twist],
        "cor": None if sense[0] == 0 else [float(x) + 0.0 for x in cor[0]],
        "sense": {-1: "cw", 0: "translation", 1: "ccw"}[int(sense[0])],
        "margin": number(margin, reason=_margin_reason(margin, result.note)),
        "method": args.method,
        "solver_status": "ok",  # a solver failure is an error (exit 1), never a label
        "lp_solves": int(getattr(result, "lp_solves", 0)),
        "note": result.note or None,
        "fragile": getattr(result, "fragile", "") or None,
        "support_models": {p.name: p.support_model for p in scenario.assembly.parts},
    }
    from .uniqueness import uniqueness  # is sticking the only consistent contact mode?

    uq = uniqueness(scenario.assembly, twist.reshape(1, 3), labels=result.labels)
    out["unique"] = uq.unique[0]
    out["unique_reason"] = uq.reason[0] or (uq.describe(0, scenario.assembly) or None)
    print(dumps(out))
    return 0


def write_map_csv(cor_map, path: Path) -> Path:
    """Columns cor_x, cor_y, sense (cw/ccw), label, margin; one row per tested COR."""
    names = {-1: "cw", 1: "ccw"}
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["cor_x", "cor_y", "sense", "label", "margin"])
        for x, y, s, lab, m in zip(cor_map.cor_x, cor_map.cor_y, cor_map.sense, cor_map.label,
                                   cor_map.margin, strict=True):
            w.writerow([repr(float(x)), repr(float(y)), names[int(s)], str(lab),
                        repr(float(m))])
    return path


MAX_MAP_PERTURB = 10_000
"""Most perturbations per COR of ``map --perturb`` (as ``simulate --perturb``)."""
MAX_PERTURB_CORS = 1_000
"""Most CORs of ``map --perturb-cors``."""


def perturb_size(args: argparse.Namespace, assembly) -> tuple[float, float]:
    """``--perturb-size LENGTH DEG`` (default 2 % of the assembly size and 2 deg) as (length,
    angle in radians); a UsageError (exit 2) for a negative or empty size."""
    if getattr(args, "perturb_size", None) is None:  # twist_robustness's default
        from .simulation.config import DEFAULT_CONFIG, assembly_size

        length, deg = DEFAULT_CONFIG.drift_ratio * assembly_size(assembly), 2.0
    else:
        length, deg = args.perturb_size
        _check_perturb_size(length, deg)
    return float(length), math.radians(deg)


def _check_perturb_size(length: float, deg: float) -> None:
    if not (length >= 0 and 0 <= deg <= 90 and (length > 0 or deg > 0)):
        raise UsageError(f"needs a length >= 0 and an angle from 0 to 90 degrees, not both "
                         f"zero; got {length:g} {deg:g}", argument="--perturb-size")


def perturb_count(args: argparse.Namespace) -> int | None:
    """``--perturb N`` checked (1 to MAX_MAP_PERTURB), None when not given; ``--perturb-size``
    without it is an error. Also checks that the simulation is installed."""
    n = getattr(args, "perturb", None)
    if n is None:
        if getattr(args, "perturb_size", None) is not None:
            raise UsageError("goes with --perturb N", argument="--perturb-size")
        return None
    if not 1 <= n <= MAX_MAP_PERTURB:
        raise UsageError(f"must be a whole number from 1 to {MAX_MAP_PERTURB}, got {n}",
                         argument="--perturb")
    if getattr(args, "perturb_size", None) is not None:
        _check_perturb_size(*args.perturb_size)
    _lazy("stable_transport.simulation.perturb", "twist_rows", "--perturb")
    return int(n)


def _map_perturbation(args: argparse.Namespace, scenario):
    """``(n, k, length, angle in radians)`` of ``map --perturb N [--perturb-size L DEG]
    [--perturb-cors K] [--workers W]``, or None without ``--perturb``; bad values are a
    UsageError (one line, exit 2) before any work."""
    n = perturb_count(args)
    if n is None:
        for name in ("perturb_cors", "workers", "scheduler"):
            if getattr(args, name, None) is not None:
                raise UsageError("goes with --perturb N", argument=f"--{name.replace('_', '-')}")
        return None
    from .simulation.perturb import DEFAULT_MAP_CORS

    k = DEFAULT_MAP_CORS if args.perturb_cors is None else args.perturb_cors
    if not 1 <= k <= MAX_PERTURB_CORS:
        raise UsageError(f"must be a whole number from 1 to {MAX_PERTURB_CORS}, got {k}",
                         argument="--perturb-cors")
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"must be 0 or more, got {args.workers}", argument="--workers")
    length, angle = perturb_size(args, scenario.assembly)
    return n, int(k), length, angle


def cmd_map(args: argparse.Namespace) -> int:
    from .figure_process import FigureProcess

    figures = getattr(args, "figure_process", None) or FigureProcess()
    with figures:  # matplotlib is imported there while the twists are labelled here
        return _map_run(args, figures)


def _map_run(args: argparse.Namespace, figures) -> int:
    import numpy as np

    from .twist_map import cor_map, sphere_points

    scenario = _load_with_cone(args.scenario, args)
    perturbation = _map_perturbation(args, scenario)
    settings = map_settings(scenario)
    region = np.array(args.region).reshape(2, 2) if args.region else settings.get("region")
    resolution = args.resolution or settings.get("resolution")
    length_scale = args.length_scale or settings.get("length_scale")
    from .outputs import prepare_output_dir

    out = prepare_output_dir(args.out)  # a bad --out fails now, not after the work
    t0 = time.perf_counter()
    if sys.stderr.isatty():  # tqdm would disable itself elsewhere: skip its import then
        from tqdm import tqdm

        bar_context = tqdm(total=0, unit="COR", desc="map", delay=1.0, file=sys.stderr,
                           leave=False)
    else:
        bar_context = contextlib.nullcontext(None)
    with bar_context as bar:
        def progress(done: int, total: int) -> None:
            if bar is not None:
                bar.total = total
                bar.update(done - bar.n)

        try:
            m = cor_map(scenario.assembly, region=region, resolution=resolution,
                        method=args.method, progress=progress)
        except ValueError as exc:  # a region or resolution the map cannot use
            raise ScenarioError(str(exc), file=args.scenario, key="--region/--resolution") from None
    from .cone import wrench_cone

    warn_fragile(scenario.assembly)
    if wrench_cone(scenario.assembly).A is None:
        print("note: the wrench cone's facets could not be computed; rotations were labelled "
              "by linear programs (I or U only when the P enumeration is too large)",
              file=sys.stderr)
    sphere = sphere_points(m, length_scale)
    elapsed = time.perf_counter() - t0
    layer = None
    if perturbation is not None:  # MuJoCo runs after the labels (docs/physics.md, map layer)
        from .simulation.perturb import map_robustness

        n, k, length, angle = perturbation
        layer = map_robustness(scenario.assembly, scenario.units, m, n, k, length=length,
                               angle=angle, seed=args.seed, workers=args.workers,
                               scheduler=args.scheduler)

    unit = scenario.units.get("length")
    name = getattr(scenario, "name", None) or Path(args.scenario).stem
    from .outputs import output_set

    with output_set(out, MAP_FILES) as stage:
        write_map_csv(m, stage / "map.csv")
        extra = {}
        if layer is not None:
            from .simulation.perturb import write_perturb_map_csv

            write_perturb_map_csv(layer, stage / "perturb_map.csv")
            extra = {"perturb": layer.layer()}
        jobs = [("plot_cor_map", (m, scenario.assembly),
                 {"margin": args.margin, "units": unit, "title": name, **extra},
                 str(stage / "cor_map.png")),
                ("plot_sphere", (sphere,), {"title": name}, str(stage / "sphere.png"))]
        # draw() leaves no figure process running, however it ends (the stage is safe)
        if not figures.draw(jobs):  # no drawing process here, or it failed: draw in process
            if figures.error and os.environ.get("STABLE_TRANSPORT_DEBUG"):
                print(f"note: figures drawn in process: {figures.error}", file=sys.stderr)
            figures.draw_in_process(jobs)

    c = m.counts()
    reg = m.settings.region
    u = f" {unit}" if unit else ""
    files = [out / f for f in MAP_FILES if f != "perturb_map.csv" or layer is not None]
    if args.json:
        print(_map_json(name, args, m, c, sphere, elapsed, files, layer, unit))
        return 0
    per = "; ".join(f"{label} CORs: P {c[s]['P']}, U {c[s]['U']}, I {c[s]['I']}"
                    for s, label in ((-1, "Clockwise"), (1, "counter-clockwise")))
    print(f"{name}: {len(m.label)} CORs tested over x {reg[0, 0]:g}..{reg[1, 0]:g}, "
          f"y {reg[0, 1]:g}..{reg[1, 1]:g}{u} (method {m.settings.method}, {m.settings.levels} "
          f"refinement levels, finest cells {m.settings.cell[0]:.3g} x {m.settings.cell[1]:.3g}"
          f"{u}). {per}. {_describe_translations(m.translations)}. "
          f"Velocity sphere length scale l = {sphere.length_scale:.4g}{u}. "
          f"Took {elapsed:.1f} s; wrote {out / 'map.csv'}, {out / 'cor_map.png'} and "
          f"{out / 'sphere.png'}.")
    if layer is not None:
        print(_layer_line(layer, u) + f" Wrote {out / 'perturb_map.csv'}.")
    return 0


def _layer_line(layer, u: str) -> str:
    """The summary line of the ``map --perturb`` layer."""
    s = layer.summary()
    if not s["cors"]:
        return "Perturbation layer: no P COR on the map, nothing simulated."
    where = "in process" if layer.workers == 0 else f"{layer.workers} Dask worker processes"
    return (f"Perturbation layer: {s['cors']} P CORs x {layer.n} perturbations within "
            f"{layer.length:.4g}{u} and {math.degrees(layer.angle):g} deg (seed {layer.seed}): "
            f"returned {100 * s['returned_fraction']:.0f} %, displaced but assembled "
            f"{100 * s['displaced_fraction']:.0f} %, broken {100 * s['broken_fraction']:.0f} % "
            f"of {s['runs']} runs; {s['cors_with_broken_runs']} CORs with a broken run, "
            f"{s['cors_nominal_broken']} where the unperturbed push broke too, "
            f"{s['cors_not_unique']} whose P push is not unique; "
            f"{layer.wall_time:.1f} s, {where}.")


def _map_json(name, args, m, c, sphere, elapsed, files, layer, unit) -> str:
    """The ``map --json`` object (every number's unit in ``units``)."""
    from .jsonout import dumps

    lu = unit or "length unit of the scenario"
    reg = m.settings.region
    out = {"scenario": name, "file": str(args.scenario), "cors_tested": len(m.label),
           "counts": {"cw": c[-1], "ccw": c[1]}, "method": m.settings.method,
           "region": [[float(v) for v in row] for row in reg],
           "finest_cell": [float(v) for v in m.settings.cell], "levels": m.settings.levels,
           "length_scale": float(sphere.length_scale),
           "stable_translations": _describe_translations(m.translations),
           "label_time_s": elapsed, "files": [str(f) for f in files],
           "perturbation": None if layer is None else layer.summary(),
           "units": {"cors_tested": "CORs", "counts": "CORs", "region": lu, "finest_cell": lu,
                     "levels": "refinement levels", "length_scale": lu, "label_time_s": "s"}}
    if layer is not None:
        out["units"]["perturbation"] = layer.field_units(lu)
    return dumps(out)


def _lazy(module: str, func: str, what: str):
    import importlib

    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as err:
        if err.name and (module == err.name or module.startswith(err.name + ".")):
            raise _Unavailable(f"stable-transport: {what} is not available: module {module!r} "
                               "is not installed") from err
        raise _Unavailable(f"stable-transport: {what} needs the missing module "
                           f"{err.name!r}") from err
    run = getattr(mod, func, None)
    if run is None:
        raise _Unavailable(f"stable-transport: {what} is not available: {module}.{func} "
                           "is missing")
    return run


class _Unavailable(Exception):
    """A lazily imported command is not installed (exit 2)."""


def cmd_plan(args: argparse.Namespace) -> int:
    args.perturb_n = perturb_count(args)  # a bad --perturb: one line, exit 2, before any work
    args.perturb_size_of = lambda assembly: perturb_size(args, assembly)
    return int(_lazy("stable_transport.planners.report", "run_plan_cli", "planning")(args))


def cmd_simulate(args: argparse.Namespace) -> int:
    args.twist_value = twist_from_args(args)
    return int(_lazy("stable_transport.simulation", "run_simulate_cli", "simulation")(args))


def cmd_benchmark(args: argparse.Namespace) -> int:
    return int(_lazy("stable_transport.planners.benchmark", "run_benchmark_cli",
                     "benchmarking")(args))


def cmd_export(args: argparse.Namespace) -> int:
    return int(_lazy("stable_transport.planners.export", "run_export_cli", "export")(args))


def cmd_sweep(args: argparse.Namespace) -> int:
    return int(_lazy("stable_transport.sweep.runner", "run_sweep_cli", "sweep")(args))


# --- entry point -------------------------------------------------------------------------------

def _note_printer():
    seen = set()

    def note(message: str) -> None:
        if message not in seen:
            seen.add(message)
            print(f"note: {message}", file=sys.stderr)

    return note


BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread():
    """Every command runs its BLAS library (OpenBLAS, bundled with numpy and scipy) on one
    thread, unless one of ``BLAS_THREAD_VARIABLES`` is set in the environment (then that
    decides). The batched classifier's matrix products are small (inner dimension 3): on the
    Fig. 9 sweep BLAS is 7% of one thread's time, and OpenBLAS's extra threads spin instead of
    helping (``map``: the same wall time for 1.5x the CPU; on a busy machine up to twice
    the wall time); Dask's workers run one BLAS thread each anyway (docs/sweeps.md, "BLAS
    threads"). Libraries loaded already are limited with threadpoolctl; the environment
    variable covers those loaded later (scipy's own copy) and child processes. Returns the
    threadpoolctl limiter (``restore_original_limits()`` undoes it), None when left alone or
    when no BLAS is loaded yet (numpy and scipy not imported: the variable is enough, and the
    command line's start-up skips threadpoolctl's import)."""
    if any(os.environ.get(name) for name in BLAS_THREAD_VARIABLES):
        return None
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    if "numpy" not in sys.modules and "scipy" not in sys.modules:
        return None
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - a dependency
        return None
    return threadpool_limits(1, user_api="blas")


def _early_figure_process(argv: list[str] | None):
    """For ``map`` (not its ``--help``), the figure process forked now, before numpy and the
    classifier are imported, so that matplotlib's import runs beside all of the parent's
    work (:mod:`stable_transport.figure_process`); None for every other command."""
    words = sys.argv[1:] if argv is None else list(argv)
    if words[:1] != ["map"] or "-h" in words or "--help" in words:
        return None
    from .figure_process import FigureProcess

    return FigureProcess()


def main(argv: list[str] | None = None, *, early: type | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 failure, 2 bad input, 130/143/129
    interrupted). A bad argument raises ``SystemExit(2)`` after one line on stderr.

    The signal handlers (:func:`stable_transport.outputs.signals_raise`, standard library only)
    are installed first, before numpy, the classifier or any command module is imported: Ctrl-C
    during start-up is the one line ``interrupted`` (it was a KeyboardInterrupt traceback), and
    SIGTERM or SIGHUP there no longer end the run silently. ``early`` is the exception class
    of the entry point's handlers (:mod:`stable_transport._start`), which may still fire
    before these are in place."""
    try:
        from .outputs import signals_raise

        with signals_raise():
            try:
                _printable_streams()
                one_blas_thread()
                figures = _early_figure_process(argv)
                try:
                    return _main(argv, figures)
                finally:
                    if figures is not None:
                        figures.close()
            except (KeyboardInterrupt, Interrupted) as err:
                return _report_interrupted(err)
    except (KeyboardInterrupt, Interrupted) as err:  # while the handlers were swapped
        return _report_interrupted(err)
    except BaseException as err:
        if early is not None and isinstance(err, early):
            return _report_interrupted(_as_interruption(err.signum))
        raise


def _printable_streams() -> None:
    """A character the terminal's encoding cannot show (``PYTHONIOENCODING=ascii`` and a
    scenario named ``blöck``) is written as an escape (``\\xf6``) instead of failing the run
    after its files are written (issue 20 Low-3)."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None and getattr(stream, "errors", "strict") == "strict":
            with contextlib.suppress(ValueError, OSError):
                reconfigure(errors="backslashreplace")


def _as_interruption(signum: int) -> BaseException:
    import signal

    return CtrlC() if signum == signal.SIGINT else Interrupted(signum)


def _report_interrupted(err: BaseException, prog: str = "stable-transport") -> int:
    """The one line of an interrupted run (module docstring) and its exit status."""
    from .outputs import handled, quiet_finalizers

    handled()
    quiet_finalizers()
    status, message = exit_status(err)
    print(f"{prog}: {message}", file=sys.stderr)
    return status


def _signal_behind() -> BaseException | None:
    """The interruption behind an error, if a signal arrived during the run: a library may
    turn the signal's exception into its own (``import mujoco`` interrupted by SIGHUP raises
    ``ImportError: initialization failed``). Such an error is reported as the interruption."""
    from .outputs import interrupted

    signum = interrupted()
    return None if signum is None else _as_interruption(signum)


def _trajectory_force(args: argparse.Namespace):
    """``--force``: trajectory CSVs without their metadata line are read (for this run)."""
    if not getattr(args, "force", False):
        return contextlib.nullcontext()
    from .trajectory import forced

    return forced()


def _main(argv: list[str] | None, figures) -> int:
    prog = "stable-transport"
    try:
        from .cache import notes_to
        from .outputs import hold_output_dir, raise_if_interrupted

        parser = build_parser()
        args = parser.parse_args(argv)
        args.figure_process = figures
        sub = parser.commands[args.command]
        prog = sub.prog
        _check_args(sub, args)
        _check_out(sub, args)
        out = _output_dir(args)
        with (hold_output_dir(out) if out is not None else contextlib.nullcontext()), \
                notes_to(_note_printer()), _trajectory_force(args):
            status = args.run(args)
        raise_if_interrupted()  # a signal whose exception a finalizer swallowed
        return status
    except (KeyboardInterrupt, Interrupted) as err:
        return _report_interrupted(err)
    except SystemExit:
        behind = _signal_behind()
        if behind is not None:
            return _report_interrupted(behind)
        raise
    except BaseException as err:  # noqa: BLE001 - reported below, in one line
        behind = _signal_behind()
        if behind is not None:
            return _report_interrupted(behind)
        if not isinstance(err, Exception):
            raise
        return _report_error(err, prog)


def _report_error(err: Exception, prog: str) -> int:
    """One line for an error (exit 2 for bad input, 1 otherwise); the traceback of an internal
    error only with ``STABLE_TRANSPORT_DEBUG=1``."""
    if isinstance(err, _Unavailable):
        print(one_line(err), file=sys.stderr)
        return 2
    if isinstance(err, UsageError):
        print(f"{prog}: {err}", file=sys.stderr)
        return 2
    if isinstance(err, StableTransportError):
        status, message = exit_status(err)
        print(one_line(message), file=sys.stderr)
        return status
    if isinstance(err, BrokenPipeError):  # the reader went away (``... | head``): like SIGPIPE
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + 13
    if isinstance(err, OSError):
        print(f"stable-transport: {one_line(err)}", file=sys.stderr)
        return 1
    if os.environ.get("STABLE_TRANSPORT_DEBUG"):
        raise err
    print(f"stable-transport: internal error ({type(err).__name__}: "
          f"{one_line(' '.join(str(err).split())[:300])}); please report it "
          "(STABLE_TRANSPORT_DEBUG=1 shows the traceback)", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
