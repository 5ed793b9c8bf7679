"""Physics check of pushes in MuJoCo (issues 5 and 9; the experiment of Section VII).

An "outside world" package: it imports mujoco and the mechanics, nothing in the mechanics
imports it. One job per module:

* :mod:`.config` -- :class:`SimConfig` (engine and protocol numbers), units, work limits;
* :mod:`.support` -- support friction as the paper models it: pressure distributions (uniform,
  dipod, tripod, random) with their centre at the CM and the smooth Coulomb force, applied
  implicitly;
* :mod:`.build` -- the MuJoCo model (planar parts, kinematic pusher, contact pairs, support);
* :mod:`.motion` -- the pusher's motion along a twist or a planned trajectory;
* :mod:`.run` -- stepping and recording; :mod:`.assess` -- drift and failure modes;
* :mod:`.report` -- poses CSV and figure; :mod:`.cli` -- ``stable-transport simulate``;
* :mod:`.perturb` -- perturbation robustness (Section VIII): seeded displaced starts, returned /
  displaced / broken, settling distance; one Dask run when it pays; the ``map --perturb``
  layer (:func:`~.perturb.map_robustness`) and the ``plan --perturb`` certificate figure
  (:func:`~.perturb.certificate_robustness`);
* :mod:`.dart` -- the optional hard-contact cross-check (DART, boxed LCP; ``pip install
  stable-transport[dart]``).

Default protocol (:class:`SimConfig`): 2 ms steps; the fastest point of the assembly moves at
0.25 assembly sizes per second after 0.3 s of settling and a 0.2 s smooth start, until it has
travelled 2 assembly sizes; "stayed assembled" = every part within 2 % of the assembly size and
2 degrees of its settled pose in the pusher frame, and slipping at most 1 mm per metre pushed
(:mod:`.assess`: held / sliding / broken). See docs/physics.md for the measurements.
"""

from ..se2 import compose, relative
from ..se2 import exp as se2_exp
from .assess import Outcome, assess, check_push, push
from .build import SimModel, build_model, convex_pieces, is_convex
from .config import (
    CONTACT_FLOOR,
    DEFAULT_CONFIG,
    ENGINES,
    FLOORS,
    LENGTH_UNITS,
    MASS_UNITS,
    MAX_SIM_TIME,
    MAX_STEPS,
    QUICK,
    SUPPORTS,
    SimConfig,
    assembly_size,
    engine_scales,
)
from .motion import Motion, max_point_speed, trajectory_motion, twist_motion
from .perturb import MotionSpec, PerturbationStudy, perturbation_study, sample_perturbations
from .report import SIM_FILES, plot_poses, write_poses_csv
from .run import SimResult, simulate
from .support import PressureDistribution, SupportFriction, pressure_distribution


def run_simulate_cli(args) -> int:
    """``stable-transport simulate`` (see :mod:`.cli`)."""
    from .cli import run_simulate_cli as run

    return run(args)


__all__ = [
    "CONTACT_FLOOR", "DEFAULT_CONFIG", "ENGINES", "FLOORS", "LENGTH_UNITS", "MASS_UNITS",
    "MAX_SIM_TIME", "MAX_STEPS", "QUICK", "MotionSpec", "PerturbationStudy",
    "perturbation_study", "sample_perturbations",
    "SIM_FILES", "SUPPORTS", "Motion", "Outcome", "PressureDistribution", "SimConfig",
    "SimModel", "SimResult", "SupportFriction", "assembly_size", "assess",
    "build_model", "check_push", "compose", "convex_pieces", "engine_scales", "is_convex",
    "max_point_speed", "plot_poses", "pressure_distribution", "push", "relative",
    "run_simulate_cli", "se2_exp", "simulate", "trajectory_motion", "twist_motion",
    "write_poses_csv",
]
