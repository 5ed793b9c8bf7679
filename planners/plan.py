"""The ``plan`` job: control set, collision world, search, shortening, certificate, outputs.

Time and reproducibility (issue 8):

- ``time_limit`` (``--time-limit``, ``planning.time_limit``) bounds the wall-clock time of the
  search and of everything after it (shortening, certificate, files), with or without a seed.
  What comes before it is reported separately: the control-set build (cold cache only) and the
  start-up (compiled kernels loaded, figure module imported).
- ``steps`` (``--steps``, ``planning.steps``) is a work budget in propagation steps: the search
  takes what it needs (until ``SEARCH_EXTRA`` more steps after its first solution), and the
  rest goes to shortening at ``MOVE_STEPS`` steps per move. With a seed and a budget the files
  are byte-identical on any machine, unless the time limit ends the run first (the summary
  says so). With only a time limit, how far a run gets depends on the machine: the summary
  says the run may differ.
- Rounds: a search (seeded from the seed and the round number) stops at its first solution
  plus ``SEARCH_EXTRA`` (a fraction of the time limit, or of the steps), and its path is
  shortened (:mod:`stable_transport.planners.optimize`) until ``ROUND_STALL`` moves in a row bring
  nothing;
  rounds repeat (other homotopy classes) while less than ``ROUNDS_SHARE`` of the limit or the
  budget is used, and the best path is then polished until the limit less a reserve for the
  certificate and the files, the budget, or ``STALL_MOVES`` moves without gain.

Settings derived from the scenario (documented constants below):

- clearance: obstacles are grown and the workspace shrunk by ``buffer = CLEARANCE_FRACTION``
  times the assembly's size; each propagation step's swept motion is checked at sub-steps
  that move no body point more than ``2 * buffer``, which covers the whole motion
  (:mod:`stable_transport.planners.collision`). The CSV time step divides the propagation step (at
  most
  ``MAX_DT``); every control switch falls on a row.
- the lower bound on the duration (:mod:`stable_transport.planners.bounds`) is reported with its
ratio.
- caching: the control set is cached on disk per assembly content
  (:func:`stable_transport.cache.cached_control_set`: ``$STABLE_TRANSPORT_CACHE``, else
  ``platformdirs.user_cache_dir("stable-transport")``, ``~/.cache/stable-transport`` on
  Linux), and in memory.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

import numpy as np

from stable_transport import cache as st_cache
from stable_transport import control_set as csm
from stable_transport.errors import PlanningFailed, ScenarioError
from stable_transport.outputs import output_set, prepare_output_dir
from stable_transport.scenario import LOOPS
from stable_transport.trajectory import Trajectory, pose_error

from . import fastgeom
from .bounds import LowerBound, bound_geometry, gate_bound, lower_bound, walled_in
from .certificate import Certifier, certify
from .collision import World, assembly_bodies
from .free_bound import free_bound, origin_box
from .kinematics import se2_exp, wrap_angle
from .optimize import FULL_TURN, heading_range
from .reachability import FIRST_RUNGS, LADDER, no_plan
from .reserve import RECALIBRATE, Reserve, clock_stop
from .route_bound import route_bound
from .strategies import STRATEGIES, Context, Strategy, planner_of
from .strategies import make as make_strategy

CLEARANCE_FRACTION = 0.02
STEP_FRACTION = 0.5
"""One propagation step moves no body point more than this times the assembly's size."""
MAX_DT = 0.05
STEER_DIVISIONS = 50
"""The steering's time grid is the CSV step divided by this (1 ms at the largest step): a
word's segment lasts a whole number of grid steps, slowed to end exactly. Rounded up to the
CSV step itself, every segment lost up to 0.05 s (bug trap: ratio 1.254 against 1.245,
3 seeds); a CSV row still falls on every control switch (:meth:`.Trajectory.sample`)."""
MAX_SEGMENT_FRACTION = 0.25
"""A control is held at most for the time to cross this fraction of the workspace diagonal."""
CACHE_VERSION = "cs1"
PLAN_FILES = ("trajectory.csv", "path.png", "path.gif", "path.html")
"""Every file ``plan --out`` may write (one set: see :mod:`stable_transport.outputs`)."""
SST_SELECTION, SST_PRUNING = 1.0, 0.5
"""SST's selection and pruning radii: this many times the time to push the assembly one
assembly size (the state space's distance is a travel time)."""
CONNECT_RADIUS = 6.0
"""States within this many assembly sizes of the goal try the closed-form final approach."""
CONTROL_ATTEMPTS = 1
"""Random controls tried per directed extension (OMPL's SimpleDirectedControlSampler k)."""
GOAL_BIAS = 0.2
"""RRT's and SST's goal bias (OMPL's default 0.05 is slow with these long control steps)."""
CONTROLS = "primitives"
"""The search's controls: ``"primitives"`` (the steering's certified twists, a finite set:
:func:`_primitive_map`) or ``"cone"`` (any twist of the certified cone, :func:`_control_map`;
the behaviour before issue 22)."""
SEARCH_EXTRA = 0.02
"""After its first solution the search goes on for this fraction of the time limit (or of the
step budget), then shortening takes over."""
MOVE_STEPS = 20
"""A shortening move counts as this many propagation steps against ``steps``."""
STALL_MOVES = 3000
"""The final shortening ends after this many moves in a row without improvement."""
ROUND_STALL = 600
"""A round's shortening ends after this many moves in a row without improvement."""
PROGRESS_INTERVAL = 0.05
"""Seconds between progress samples (OMPL's Benchmark ``timeBetweenUpdates`` default)."""
MAX_ROUNDS = 50
ROUNDS_SHARE = 0.6
"""Rounds (a search from a new seed, then shortening; the best path is kept) start while less
than this share of the time limit (or of the step budget) is used; the rest polishes the best."""
PAYOFF_MOVES = 150
"""Past the reserve's deadline with several unchecked directions, at most this many more
shortening moves (until one stalls) before paying them off (:func:`_stop_rule`)."""
MIN_SEARCH_SHARE = 0.5
"""The search's share of the limit when the measured reserve would leave it less."""
ROUNDS_MIN_SHARE = 0.25
"""The share of the limit less the reserve kept back before a path exists that the work
before the rounds leaves to the rounds, however long its stages may run
(:meth:`_Run.pre_round_end`)."""
GUESS_TURNS, GUESS_FACTOR = 1, 3.0
"""Before a path exists the search keeps back the reserve of a path of this many distinct
turning twists and this many times the lower bound's duration (shortening then cuts them)."""
LATE_MIN = 0.02
"""When the rounds reach the guess's deadline with no path and this share of the limit or more
is left before the least reserve a path can need (:meth:`_Run._least`), the search goes on to
that (the run would otherwise end with nothing and that time unused: at load 7.5 a random
warehouse query ended after 5.29 s of 10 s, 5.00 s kept for a path it did not find); a path
found then is kept only when its own measured reserve fits in the time left."""
BOUND_SHARE, BOUND_WALL = 0.05, 0.15
"""The lower bound's visibility graph, and later its gates and its free-space certificate,
each stop after this share of the limit stretched by the load's pace (CPU time, as the
no-plan proof's: at load 7 a random unique-maze query's graph, 0.18 s quiet, did not end in
the 0.5 s it had, and its bound fell from 219.4 s to the straight line's 36.0 s: a 1.08 plan
reported as 6.7), at most ``BOUND_WALL`` of the limit each (keeping the tightest proven bound
finished by then, :mod:`.bounds`)."""
NOPLAN_SHARE, NOPLAN_MAX, NOPLAN_WALL = 0.15, 2.0, 0.4
"""The free-space search for a no-plan proof (:mod:`.reachability`) stops after this share of
the limit, at most this many seconds, both stretched by the load's pace (they are CPU time: a
proof that needs 0.4 s of CPU needs 1.8 s at load 9 on 2 cores), and at most ``NOPLAN_WALL``
of the limit in all."""
N_PUSHES = 7
"""Translations of the stable arc the steering words use."""
@dataclass(frozen=True)
class PlanResult:
    """A found, certified plan and its statistics (``plan`` raises PlanningFailed otherwise)."""

    trajectory: Trajectory
    control_set: csm.ControlSet
    planner: str
    binding: str
    planning_time: float
    first_solution_time: float | None
    propagations: int
    seed: int | None
    time_limit: float
    files: dict
    lower_bound: LowerBound | None = None
    steps: int | None = None
    stopped_by: str = ""
    """'converged', 'budget', 'time' (the run may differ on another machine) or 'zero-length'."""
    search_time: float = 0.0
    search_duration: float = math.nan
    """The search's own path duration (with its final approach), before shortening."""
    moves: int = 0
    control_set_time: float = 0.0
    startup_time: float = 0.0
    total_time: float = 0.0
    """Wall time of the timed part (search to files), the part ``time_limit`` bounds."""
    cpu_time: float = 0.0
    search_cpu_time: float = 0.0
    """CPU time of the search alone (``propagations / search_cpu_time``: steps per CPU-s)."""
    loops: int = 0
    rounds: int = 0
    """Searches run (each from its own seed, its path shortened; the best one kept)."""
    notes: tuple = field(default_factory=tuple)
    cost_progress: tuple = ()
    """The anytime curve: ``(seconds since the limit started, best duration)`` at each
    improvement (search rounds and shortening)."""
    graph_states: int | None = None
    graph_motions: int | None = None
    """States and motions of the search's graphs after each solve (OMPL ``PlannerData``),
    summed over the rounds; None when nothing was searched (issue 19: ``benchmark.db``'s
    ``graph states`` / ``graph motions``)."""
    progress_samples: tuple = ()
    stage_times: tuple = ()
    """``(stage, seconds)`` of the timed part in order (bound, no_plan, prepare, rounds, polish,
    certificate, check, files): where the limit went."""
    """``(seconds since the limit started, best duration or inf)`` every
    ``PROGRESS_INTERVAL`` s over the whole timed part, first sample at 0 (OMPL's Benchmark
    samples its progress properties this way), the last at the end of the run."""
    certificate: str = ""
    """Which independent check re-labelled the segments, and that it agreed
    (:class:`stable_transport.labels.Certificate`)."""

    @property
    def duration(self) -> float:
        return self.trajectory.duration

    @property
    def ratio(self) -> float:
        """Duration over the lower bound."""
        return self.lower_bound.ratio(self.duration) if self.lower_bound else math.nan

    @property
    def searched(self) -> bool:
        """A randomized search ran (not a zero-length plan or the closed-form straight push)."""
        return self.propagations > 0 or self.moves > 0

    @property
    def deterministic(self) -> bool:
        """The same files on any machine: nothing was searched, or the same seed and steps (and
        the clock did not stop the run)."""
        return not self.searched or (self.steps is not None and self.seed is not None
                                     and self.stopped_by != "time")


def cached_control_set(assembly, speed_linear: float, speed_angular: float,
                       key: str | None = None, *, min_margin: float = csm.DEFAULT_MIN_MARGIN,
                       require_unique: bool = False) -> csm.ControlSet:
    """:func:`stable_transport.control_set.build_control_set`, cached on disk by content
    and margin through :func:`stable_transport.cache.cached_control_set` (atomic writes,
    checksums, entries checked on load and rebuilt when damaged). With ``require_unique``
    every certified twist must also be a unique P push
    (:func:`stable_transport.uniqueness.unique_predicate`; ``planning.require_unique``)."""
    build = None
    if require_unique:
        from stable_transport.uniqueness import unique_predicate  # noqa: PLC0415

        key = f"{key or csm.assembly_key(assembly)}-unique"

        def build():
            return csm.build_control_set(assembly, speed_linear=speed_linear,
                                         speed_angular=speed_angular, min_margin=min_margin,
                                         admissible=unique_predicate(assembly))
    return st_cache.cached_control_set(assembly, speed_linear, speed_angular, key,
                                       min_margin=min_margin, version=CACHE_VERSION,
                                       build=build)


def _size(bodies) -> float:
    pts = np.vstack(bodies)
    return float(max(pts.max(axis=0) - pts.min(axis=0)))


def plan(scenario, *, planner: str | None = None, time_limit: float | None = None,
         seed: int | None = None, steps: int | None = None, out_dir=None,
         progress=None, shortening: bool = True, animate: bool = False,
         controls: str = CONTROLS, loops: str | None = None) -> PlanResult:
    """Plan the scenario's ``planning:`` query; write ``trajectory.csv`` and ``path.png``.

    ``steps`` is a deterministic work budget in propagation steps (module docstring; default
    ``planning.steps``, else none); ``progress(elapsed, limit, best_duration, lower_bound,
    steps)`` is called a few times a second while planning. ``shortening=False`` is the
    search alone (one search for the whole limit, its path and final approach as found: the
    behaviour before issue 8, kept for benchmarks). Raises ScenarioError for unusable
    input and PlanningFailed when no certified path is found (then the run's output set is
    empty: an older run's files are removed from ``out_dir``, so they cannot pass for this
    run's answer). ``controls`` picks the search's controls (``CONTROLS``); ``loops``
    (``allow`` / ``avoid``, default ``planning.loops``) whether the path may make a full turn.
    """
    clock: dict = {}
    try:
        return _plan(scenario, planner=planner, time_limit=time_limit, seed=seed, steps=steps,
                     animate=animate and out_dir is not None, controls=controls,
                     out_dir=out_dir, progress=progress, shortening=shortening, clock=clock,
                     loops=loops)
    except PlanningFailed as err:
        if "t_begin" in clock:  # the timed part of a run that found nothing (s)
            err.planning_time = time.perf_counter() - clock["t_begin"]
        if out_dir is not None:
            with output_set(out_dir, PLAN_FILES):
                pass  # the complete output of a run that found nothing: no files
        raise


def _turns_and_pushes(cs):
    """Full-speed turning twists (the generators that rotate) and translations of the arc."""
    turns = csm.scale_to_speed(cs.turning_generators(), cs.speed_linear, cs.speed_angular)
    pushes = csm.scale_to_speed(cs.translations(N_PUSHES), cs.speed_linear, cs.speed_angular)
    return turns, pushes


def _steering_turns(cs, turns) -> np.ndarray:
    """The steering's turning twists: the full-speed generators ``turns`` and the cone's
    full-rate turns (:meth:`stable_transport.control_set.ControlSet.full_rate_turns`) that no
    generator already is (within 1e-6 of the speeds: the turns are taken 1e-6 rad inside their
    arcs). On the suite's maps (20 seeds, ``--time-limit 10``) they shortened the median plan
    by 0.01-0.45 %, 12-17 of 20 runs per map (stop 39 in ``docs/planning.md``)."""
    fast = cs.full_rate_turns()  # (none for a line)
    t = np.asarray(turns, float).reshape(-1, 3)
    tol = 1e-6 * max(float(cs.speed_linear), float(cs.speed_angular) * cs.length_scale)
    scale = np.array([1.0, 1.0, cs.length_scale])
    new = [f for f in fast
           if not np.any(np.all(np.abs((t - f) * scale) <= tol, axis=1))]
    return np.vstack([t, *new]) if new else t


def _control_map(cs):
    """Scalar :meth:`ControlSet.control` (per control, no numpy): the polygon point at angle
    ``2 pi u0`` and fraction ``u1`` of the way to the boundary, reverse when ``u2 < 0.5``."""
    poly = [tuple(map(float, p)) for p in cs.polygon]
    edges = [(p, q) for p, q in zip(poly, poly[1:] + poly[:1], strict=True)]
    c, e1, e2 = (tuple(map(float, r)) for r in cs.basis)
    ell, rev, v, om = cs.length_scale, cs.reverse, cs.speed_linear, cs.speed_angular

    def control(u0, u1, u2):
        phi = 2 * math.pi * u0
        dx, dy = math.cos(phi), math.sin(phi)
        reach = math.inf
        for (x0, y0), (x1, y1) in edges:
            ex, ey = x0 - x1, y0 - y1
            det = dx * ey - dy * ex
            if abs(det) <= 1e-15:
                continue
            t = (x0 * ey - y0 * ex) / det
            sp = (dx * y0 - dy * x0) / det
            if t > 0 and -1e-12 <= sp <= 1 + 1e-12 and t < reach:
                reach = t
        a, b = dx * u1 * reach, dy * u1 * reach
        s = [c[i] + a * e1[i] + b * e2[i] for i in range(3)]
        n = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        tw = [s[0] / n, s[1] / n, s[2] / n / ell]
        if rev and u2 < 0.5:
            tw = [-tw[0], -tw[1], -tw[2]]
        lin, ang = math.hypot(tw[0], tw[1]), abs(tw[2])
        k = min(v / lin if lin > 0 else math.inf, om / ang if ang > 0 else math.inf)
        return tw[0] * k, tw[1] * k, tw[2] * k

    return control


def primitives(cs, turns, pushes) -> np.ndarray:
    """The search's motion primitives (k, 3): the full-speed turning generators and the
    translations of the arc, and their reverses when the control set allows them."""
    fam = np.vstack([turns, pushes]) if len(turns) else np.asarray(pushes)
    return np.vstack([fam, -fam]) if cs.reverse else fam


def _primitive_map(cs, turns, pushes):
    """Box control -> one of the steering's certified motion primitives (issue 22): the
    full-speed turning generators and the translations of the arc (and their reverses when
    allowed), ``u0`` picking one. The search and the shortening then share these few
    directions, so the path's certificate (once per direction, :class:`Certifier`) costs a
    bounded, small amount whatever the search found."""
    fam = [tuple(map(float, t)) for t in primitives(cs, turns, pushes)]
    k = len(fam)

    def control(u0, u1, u2):
        return fam[min(k - 1, int(u0 * k))]

    return control


def count_loops(trajectory: Trajectory) -> int:
    """Full turns of the frame within the path: the largest range of the unwrapped heading
    over any stretch, in whole turns (``floor(range / 2 pi)`` with a 1 degree allowance)."""
    if trajectory.n_segments == 0:
        return 0
    th = np.concatenate([[trajectory.start[2]],
                         trajectory.start[2] + np.cumsum(trajectory.twists[:, 2]
                                                         * trajectory.durations)])
    return int(math.floor((float(th.max() - th.min()) + 2 * math.pi - FULL_TURN)
                          / (2 * math.pi)))


@dataclass(frozen=True)
class Settings:
    """The query's settings (stage 0): the scenario's ``planning:`` section and the run's
    planner, limit (s), seed and step budget, validated (``ScenarioError`` names the key)."""

    file: str | None
    spec: object
    name: str
    limit: float
    seed: int | None
    steps: int | None
    loops: str = "allow"


def _settings(scenario, planner, time_limit, seed, steps, planners, loops=None) -> Settings:
    file = str(scenario.path) if getattr(scenario, "path", None) else None
    spec = scenario.planning
    if spec is None:
        raise ScenarioError("this scenario has no planning: section (workspace, start, goal, "
                            "goal_tolerance, speed)", file=file, key="planning")
    name = (planner or spec.planner).lower()
    if name not in planners:
        raise ScenarioError(f"unknown planner {name!r}; choose one of {', '.join(planners)}",
                            file=file, key="planning.planner")
    limit = float(spec.time_limit if time_limit is None else time_limit)
    if not (limit > 0) or not math.isfinite(limit):
        raise ScenarioError(f"time limit must be positive, got {limit}", file=file,
                            key="planning.time_limit")
    seed = spec.seed if seed is None else int(seed)
    steps = getattr(spec, "steps", None) if steps is None else steps
    if steps is not None:
        if isinstance(steps, bool) or int(steps) != steps or steps < 1:
            raise ScenarioError(f"steps must be a whole number >= 1, got {steps!r}", file=file,
                                key="planning.steps")
        steps = int(steps)
    loops = str(loops or getattr(spec, "loops", "allow")).lower()
    if loops not in LOOPS:
        raise ScenarioError(f"loops must be one of {', '.join(LOOPS)}, got {loops!r}",
                            file=file, key="planning.loops")
    return Settings(file, spec, name, limit, seed, steps, loops)


def _control_set_stage(scenario) -> tuple[csm.ControlSet, float]:
    """Stage 1: the certified control set (cached) and its build time (s)."""
    spec = scenario.planning
    t_cs = time.perf_counter()
    try:
        cs = cached_control_set(scenario.assembly, spec.speed_linear, spec.speed_angular,
                                getattr(scenario, "content_hash", None),
                                min_margin=spec.min_margin,
                                require_unique=getattr(spec, "require_unique", False))
    except csm.NoStableMotion as err:
        raise PlanningFailed(str(err), status="no P motion") from err
    return cs, time.perf_counter() - t_cs


@dataclass(frozen=True)
class WorldStage:
    """Stage 2 (start-up, before the limit): the moving bodies, the collision world, the
    bound's map geometry, the propagation step (s) and the measured reserve."""

    bodies: tuple
    size: float
    world: World
    geometry: tuple
    step: float
    certifier: Certifier
    reserve: Reserve
    notes: tuple
    startup_time: float


def _world_stage(scenario, cs, limit: float, *, files: bool, warm_up=None) -> WorldStage:
    """``warm_up``: the strategy's own start-up (compiled kernels), timed with the rest."""
    spec = scenario.planning
    t_up = time.perf_counter()
    fastgeom.warm_up()
    if warm_up is not None:
        warm_up()
    notes = ("first run on this machine: the planning kernels were compiled (numba) and "
             "cached for later runs",) if fastgeom.compiled_now() else ()
    bodies = assembly_bodies(scenario.assembly)
    size = _size(bodies)
    world = World(spec.workspace, tuple(spec.obstacles), bodies, CLEARANCE_FRACTION * size)
    geometry = bound_geometry(bodies, spec.obstacles, spec.workspace, spec.start, spec.goal)
    step = STEP_FRACTION * size / (spec.speed_linear + spec.speed_angular * world.radius)
    certifier = Certifier(scenario.assembly)
    reserve = Reserve.measure(scenario, cs, world, step, limit, files=files,
                              certifier=certifier)
    return WorldStage(bodies, size, world, geometry, step, certifier, reserve, notes,
                      time.perf_counter() - t_up)


def _plan(scenario, *, planner, time_limit, seed, steps, out_dir, progress, animate,
          shortening=True, controls=CONTROLS, clock=None, loops=None) -> PlanResult:
    """The stages in order: settings, control set, world (start-up), then within the limit
    the strategy's first look, the bound, the no-plan proof, the search rounds and shortening
    (or the straight push), the certificate and the files (:class:`_Run`)."""
    from . import ompl_adapter as oa  # noqa: PLC0415  (OMPL only when planning)

    cpu0 = time.process_time()
    cfg = _settings(scenario, planner, time_limit, seed, steps, (*oa.PLANNERS, *STRATEGIES),
                    loops)
    out = prepare_output_dir(out_dir) if out_dir is not None else None  # fail early
    files = {"csv": out / "trajectory.csv", "png": out / "path.png"} if out else {}
    cs, cs_time = _control_set_stage(scenario)
    strategy = make_strategy(cfg.name) if cs.kind == "cone" else None
    stage = _world_stage(scenario, cs, cfg.limit, files=out is not None,
                         warm_up=strategy.warm_up if strategy else None)
    run = _Run(scenario, cfg, cs, stage, progress, files, cs_time)
    if clock is not None:
        clock["t_begin"] = run.t_begin
    run.check_poses()
    if run.at_goal():  # nothing to do: a plan with no segments
        run.bound()
        traj = Trajectory(start=run.start, twists=np.zeros((0, 3)), durations=np.zeros(0),
                          labels=np.zeros(0, dtype="<U1"), margins=np.zeros(0), dt=run.dt)
        result = PlanResult(trajectory=traj, planner="none (start within the goal tolerance)",
                            binding="none", planning_time=0.0, first_solution_time=0.0,
                            propagations=0, stopped_by="zero-length",
                            total_time=time.perf_counter() - run.t_begin, **run.common)
        if out is not None:
            result = write_outputs(result, scenario, out, animate=animate, t_begin=run.t_begin)
        return _finish(result, run.t_begin, cpu0)
    found = strategy is not None and run.early(strategy, controls)
    run.no_plan(skip=found)
    if strategy is not None and not found:
        run.exhausted(strategy)
        if type(strategy).no_path is not Strategy.no_path:  # its own search (the backward)
            run.mark("no_path")
    run.bound()  # only for a run that will search: a "no" above does not wait for it
    if strategy is None:
        twists, durations, stats = run.straight_push()
    else:
        twists, durations, stats = run.search(strategy, shortening=shortening)
    result = run.certified(twists, durations, stats)
    _sample(run.best)
    if out is not None:
        result = write_outputs(result, scenario, out, animate=animate, t_begin=run.t_begin)
    _sample(run.best, final=True, at=result.total_time or None)
    return _finish(dataclasses.replace(result, progress_samples=tuple(run.best[3])),
                   run.t_begin, cpu0)


class _Run:
    """One ``plan`` run inside its time limit, stage by stage (each method one stage). The
    limit counts from the construction (``t_begin``); ``deadline`` is its end."""

    def __init__(self, scenario, cfg: Settings, cs, stage: WorldStage, progress, files,
                 cs_time: float):
        self.scenario, self.cfg, self.cs, self.stage = scenario, cfg, cs, stage
        self.spec, self.world, self.size = cfg.spec, stage.world, stage.size
        self.progress, self.reserve_of, self.step = progress, stage.reserve, stage.step
        self.limit, self.seed, self.steps = cfg.limit, cfg.seed, cfg.steps
        self.v, self.om = self.spec.speed_linear, self.spec.speed_angular
        self.t_begin = time.perf_counter()  # the time limit counts from here
        self.deadline = self.t_begin + self.limit
        stage.reserve.pace.restart()  # the load of the timed part, not of the start-up
        m = max(1, math.ceil(self.step / MAX_DT - 1e-9))
        self.dt = self.step / m  # CSV time step: every control switch falls on a row
        self.steer_dt = self.dt / STEER_DIVISIONS  # the steering's time grid
        self.start = np.asarray(self.spec.start, float)
        self.goal = np.asarray(self.spec.goal, float)
        self.tol_p = self.spec.goal_tolerance_position
        self.tol_a = self.spec.goal_tolerance_angle
        units = getattr(scenario, "units", None)
        self.unit = (units.get("length", "") if isinstance(units, dict) else "") or ""
        self.best = [math.inf, self.t_begin, [], []]  # best duration, origin, curve, samples
        self.work = [0]  # steps used: propagation steps + MOVE_STEPS per shortening move
        self.max_turn = FULL_TURN if cfg.loops == "avoid" else None  # planning.loops
        self.stages: list = []  # (stage, seconds) of the timed part
        self._last = self.t_begin
        self.common = dict(control_set=cs, seed=cfg.seed, time_limit=cfg.limit, files=files,
                           lower_bound=None, steps=cfg.steps, control_set_time=cs_time,
                           startup_time=stage.startup_time, notes=tuple(stage.notes))

    STAGE_WORDS = {"early": "first look", "bound": "bound", "no_plan": "free-space search",
                   "prepare": "preparation", "no_plan_fine": "fine free-space search",
                   "no_path": "the strategy's no-path search"}

    def _spent(self, search_time: float) -> str:
        """Where a failed run's time went: the stages before the rounds (:meth:`mark`), then
        the rounds' search."""
        parts = [f"{self.STAGE_WORDS.get(k, k)} {t:.2f} s" for k, t in self.stages]
        return ", ".join([*parts, f"search {search_time:.2f} s"])

    def mark(self, stage: str) -> None:
        """The stage ``stage`` ended now (its seconds: since the last mark)."""
        now = time.perf_counter()
        self.stages.append((stage, now - self._last))
        self._last = now

    # -- stages before the search -------------------------------------------------------
    def check_poses(self) -> None:
        for which, pose in (("start", self.start), ("goal", self.goal)):
            if not self.world.pose_free(*pose):
                raise ScenarioError(
                    f"the assembly at this pose is closer than the planning clearance "
                    f"{self.world.buffer:.3g} to an obstacle or the workspace edge",
                    file=self.cfg.file, key=f"planning.{which}")

    def bound(self) -> None:
        """The lower bound without its gates (:mod:`.bounds`), under its share of the limit
        (after the no-plan answers: a run that ends in a "no" never waits for it)."""
        self.common["lower_bound"] = lb = lower_bound(
            bodies=self.stage.bodies, obstacles=self.spec.obstacles, start=self.start,
            goal=self.goal, tol_position=self.tol_p, tol_angle=self.tol_a,
            speed_linear=self.v, speed_angular=self.om, workspace=self.spec.workspace,
            gates=False, deadline=self.until(self._bound_share()),
            geometry=self.stage.geometry)
        self.mark("bound")
        if not math.isfinite(lb.duration):  # (the exact test of no_plan saw it first)
            self._walled_in()

    def _bound_share(self) -> float:
        """Seconds each stage of the bound may take from now (``BOUND_SHARE``, ``BOUND_WALL``)."""
        return min(BOUND_SHARE * self.limit * self.reserve_of.slowdown(),
                   BOUND_WALL * self.limit)

    def _walled_in(self) -> NoReturn:
        """The proof that no plan exists when the goal is walled in (the origin's path)."""
        raise PlanningFailed("no path found: no path of the assembly frame's origin around "
                             "the obstacles reaches the goal (the goal is walled in), so "
                             "no plan exists", status="unreachable")

    def with_gates(self) -> None:
        """The bound's gate part, its free-space certificate (:mod:`.free_bound`) and its
        route-heading certificate (:mod:`.route_bound`), once the first path is shortened
        (they sharpen the ratio, not the plan, so the plan's shortening comes first), each
        under its share of the limit and never past the time the end of the run needs (none
        then: the bound stays one)."""
        lb, spec = self.common["lower_bound"], self.spec

        def share_end() -> float:
            return min(time.perf_counter() + self._bound_share(),
                       self.deadline - self.reserve_of([], GUESS_FACTOR * lb.duration,
                                                       extra_turns=GUESS_TURNS, safety=1.0))

        t_g = share_end()
        g = max(gate_bound(bodies=self.stage.bodies, obstacles=spec.obstacles,
                           workspace=spec.workspace, start=self.start, goal=self.goal,
                           tol_position=self.tol_p, tol_angle=self.tol_a,
                           speed_linear=self.v, speed_angular=self.om, axis=ax, deadline=t_g)
                for ax in (0, 1)) if len(spec.obstacles) else 0.0
        free = free_bound(self.cs, origin_box(spec.workspace, lb.inscribed_radius),
                          self.start, self.goal, tol_position=self.tol_p,
                          tol_angle=self.tol_a, deadline=share_end()).duration
        route = route_bound(self.cs, self.stage.geometry, self.start, self.goal,
                            tol_position=self.tol_p, tol_angle=self.tol_a,
                            size=self.stage.size, deadline=share_end()).duration
        self.common["lower_bound"] = dataclasses.replace(
            lb, gate_time=g, free_time=free, route_time=route,
            duration=max(lb.duration, g, free, route))

    def at_goal(self) -> bool:
        ep0, ea0 = pose_error(self.start, self.goal)
        return ep0 <= self.tol_p and ea0 <= self.tol_a

    def no_plan(self, skip: bool = False) -> None:
        """Refuse a walled-in goal, and a goal the free-space search proves unreachable
        (:mod:`.reachability`): the ladder's first rungs (``FIRST_RUNGS``: the whole floor
        coarse, the goal's windows), the rest in :meth:`no_plan_fine`. ``skip``: a path is
        already known (the strategy's first look), so neither can happen."""
        self.reach, self._noplan_left = None, 0.0
        if skip:
            return
        if walled_in(self.stage.geometry, self.start, self.goal):
            self._walled_in()
        budget = min(min(NOPLAN_MAX, NOPLAN_SHARE * self.limit) * self.reserve_of.slowdown(),
                     NOPLAN_WALL * self.limit)
        t0 = time.perf_counter()
        self._free_space(LADDER[:FIRST_RUNGS], budget, sampled=False)
        self._noplan_left = budget - (time.perf_counter() - t0)
        self.mark("no_plan")

    def no_plan_fine(self, strategy) -> None:
        """The rest of the ladder (the whole floor in fine cells, then the sampled search: a
        resolution-limited no becomes a note), in what the first rungs left of the no-plan
        budget, only when the strategy's preparation has found no path: on a query its first
        lattice solves (a random intel-lab query: 0.64 s of 1.28 s quiet) it costs nothing."""
        if self.reach is None or self.reach.reachable is False or strategy.has_path():
            return
        self._free_space(LADDER[FIRST_RUNGS:], self._noplan_left, sampled=True,
                         last=self.reach if self.reach.reachable else None)
        self.mark("no_plan_fine")

    def _free_space(self, ladder, budget: float, *, sampled: bool, last=None) -> None:
        """Rungs ``ladder`` of the free-space search for ``budget`` s (never past the work
        before the rounds' end); a proof ends the run."""
        self.reach = no_plan(self.stage.bodies, self.world.grown, self.world.inner,
                             self.start, self.goal, self.tol_p, self.tol_a,
                             deadline=self.until(max(0.0, budget)), ladder=ladder,
                             sampled=sampled, last=last)
        if self.reach.reachable is False and self.reach.proof:
            raise PlanningFailed(f"no plan exists: {self.reach.describe(self.unit)}; answered "
                                 f"after {time.perf_counter() - self.t_begin:.2f} s",
                                 status="unreachable")
        if self.reach.reachable is False:
            self.common["notes"] += (self.reach.describe(self.unit),)

    def exhausted(self, strategy) -> None:
        """End the run when the strategy's first look found, at its resolution, that no goal
        pose can be reached (:meth:`.strategies.Strategy.no_path`): a resolution-limited no,
        said as such, within about a second instead of at the end of the limit."""
        why = strategy.no_path(self.ctx)
        if why is None:
            return
        space = self.reach.describe(self.unit) if self.reach else "no free-space search"
        raise PlanningFailed(
            f"no plan found: {why}. This is resolution-limited, not a proof ({space}); "
            f"answered after {time.perf_counter() - self.t_begin:.2f} s; --planner sst "
            "searches the whole limit without the lattice", status="exhausted")

    def report(self, nsteps=0) -> None:
        if self.progress is not None:
            self.progress(time.perf_counter() - self.t_begin, self.limit, self.best[0],
                          self.common["lower_bound"].duration, nsteps)

    # -- the straight push (Section V-C) -------------------------------------------------
    def straight_push(self):
        self.with_gates()
        (twists, durations), _ = _plan_line(self.cs, self.world, self.start, self.goal,
                                            self.tol_p, self.tol_a, self.steer_dt)
        now = time.perf_counter() - self.t_begin
        return twists, durations, dict(
            planner="straight push (Section V-C)", binding="none", planning_time=now,
            first=None, props=0, search_time=now, moves=0, stopped="converged",
            search_duration=float(np.sum(durations)), search_cpu=0.0)

    # -- the search: rounds, then the best path polished ---------------------------------
    def early(self, strategy, controls: str) -> bool:
        """The search's set-up (primitives, steering, controls, the strategy's context) and
        the strategy's first look (:meth:`.strategies.Strategy.early`); True when it found a
        path."""
        from . import ompl_adapter as oa  # noqa: PLC0415
        from .steering import Steering  # noqa: PLC0415

        cs, world, name = self.cs, self.world, self.cfg.name
        if planner_of(name) not in oa.available_planners():
            raise ScenarioError(f"planner {name!r} needs ompl 1.7.x (installed: "
                                f"{oa.BINDING}); choose rrt, kpiece1 or est",
                                file=self.cfg.file, key="planning.planner")
        self.turns, self.pushes = _turns_and_pushes(cs)
        # the steering's words also use the full-rate turns (the fastest arcs of each sense:
        # control-polytope vertices the generators miss); the lattice keeps the generators
        self.steering = Steering(_steering_turns(cs, self.turns), self.pushes, self.steer_dt,
                                 world.motion_free,
                                 contains=cs.contains,
                                 scale=lambda t: csm.scale_to_speed(t, self.v, self.om),
                                 world=world, control_set=cs)
        self.cs_map = _primitive_map(cs, self.turns, self.pushes) \
            if controls == "primitives" else _control_map(cs)
        fam = primitives(cs, self.turns, self.pushes)
        self.ctx = Context(
            bodies=self.stage.bodies, size=self.size, obstacles=world.grown,
            inner=world.inner, start=self.start, goal=self.goal, tol_position=self.tol_p,
            tol_angle=self.tol_a, speed_linear=self.v, speed_angular=self.om,
            directions=np.arctan2(fam[:, 1], fam[:, 0]), limit=self.limit, world=world,
            control_set=cs, turns=self.turns, pushes=self.pushes, step=self.step,
            dt=self.steer_dt,
            steps=self.steps, avoid_loops=self.max_turn is not None,
            steer=self.steering.steer, end=self.pre_round_end)
        if type(strategy).early is Strategy.early:
            return False
        found = strategy.early(self.ctx)
        self.mark("early")
        return found

    def search(self, strategy, *, shortening: bool):
        """Rounds of ``strategy`` (each shortened, loops cut), the best path polished; the
        twists and durations of the result and the run's statistics."""
        reserve = self._guess(capped=False)
        if reserve > (1 - MIN_SEARCH_SHARE) * self.limit:  # the search gets a share anyway
            self.common["notes"] += (
                f"at this machine's load the certificate and files need about {reserve:.2f} s"
                f" of the {self.limit:g} s limit: the run may end late (give a longer "
                "--time-limit)",)
        self.common["notes"] += strategy.prepare(self.ctx)
        self.mark("prepare")
        self.no_plan_fine(strategy)
        self.exhausted(strategy)
        best_path, stats = self._rounds(strategy, self._guess(), shortening)
        self.mark("rounds")
        stopped = stats["stopped"]
        if shortening and stopped not in ("time", "budget"):  # polish the best path
            best_path, moves, stop = self._shorten(best_path, STALL_MOVES, MAX_ROUNDS)
            stats["moves"] += moves
            stopped = stop.why
        if shortening and self._cut_loops(best_path):  # full turns it does not need go
            stopped = "time"
        if shortening:  # the path ends where it first enters the goal region
            from .optimize import trim_tail  # noqa: PLC0415

            if trim_tail(best_path, goal=self.goal, tol_position=self.tol_p,
                         tol_angle=self.tol_a, grid=self.steer_dt) > 0:
                _improve(self.best, best_path.duration)  # the anytime curve ends at it
        self.mark("polish")
        segs = best_path.segments()
        stats.update(planner=self.cfg.name, planning_time=time.perf_counter() - self.t_begin,
                     stopped=stopped)
        return (np.array([tw for tw, _ in segs], float).reshape(-1, 3),
                np.array([t for _, t in segs], float), stats)

    def _guess(self, capped: bool = True) -> float:
        """The reserve kept back before a path exists (``GUESS_*``, at the machine's load
        now), at most ``1 - MIN_SEARCH_SHARE`` of the limit (``capped``). Before the bound is
        known, that of a path as long as the straight-line and heading terms
        (:meth:`_distance`)."""
        lb = self.common["lower_bound"]
        d = lb.duration if lb is not None and math.isfinite(lb.duration) else self._distance()
        r = self.reserve_of([], GUESS_FACTOR * d, extra_turns=GUESS_TURNS)
        return min((1 - MIN_SEARCH_SHARE) * self.limit, r) if capped else r

    def _least(self) -> float:
        """The least reserve a first path can need (:meth:`_guess`'s path as short as the
        bound, its measured costs once: safety 1): the search with no path goes on to it
        (``LATE_MIN``), and a path it finds is kept only when its own reserve then fits."""
        lb = self.common["lower_bound"]
        d = lb.duration if lb is not None and math.isfinite(lb.duration) else self._distance()
        return self.reserve_of([], d, extra_turns=GUESS_TURNS, safety=1.0)

    def _distance(self) -> float:
        """Before the bound: the straight-line and heading terms (a bound of the duration too,
        of no cost)."""
        ep, ea = pose_error(self.start, self.goal)
        return max(max(0.0, ep - self.tol_p) / self.v, max(0.0, ea - self.tol_a) / self.om)

    def pre_round_end(self) -> float:
        """The time by which the work before the rounds (the strategy's first look, the bound,
        the no-plan proof, the strategy's preparation) must have ended, whatever their own
        shares: the run's deadline less the reserve kept back before a path exists
        (:meth:`_guess`). Their shares add up to more than the limit on a map where each
        runs to its cap (a random intel-lab query: 5.05 s of a 5 s limit before the first
        round), so each stops here too; and ``ROUNDS_MIN_SHARE`` of what the guess leaves is
        the rounds' (at load 5 a random unique-maze query's free-space search ran 3.79 s of
        a 10 s limit beside a 5 s guess, and its search got 0.00 s)."""
        guess = self._guess()
        return self.deadline - guess - ROUNDS_MIN_SHARE * max(0.0, self.limit - guess)

    def until(self, seconds: float) -> float:
        """The deadline of a stage before the rounds that may take ``seconds`` from now,
        never past :meth:`pre_round_end` (as :meth:`.strategies.Context.until`)."""
        return min(time.perf_counter() + seconds, self.pre_round_end())

    def _shorten(self, path, stall_moves, key):
        """Exact-steering shortening until ``stall_moves`` moves without gain, the budget or
        the deadline; the random stream is ``(seed, key)``."""
        from .optimize import shorten  # noqa: PLC0415

        stop = _stop_rule(path, stall_moves, self.steps, self.work,
                          lambda: self.deadline - self.reserve_of.of(path), self.best,
                          self.progress, lambda w: self.report(nsteps=w),
                          self.stage.certifier,
                          lambda: self.deadline - self.reserve_of.of(path, safety=1.0))
        new, moves = shorten(path, self.steering, goal=self.goal, tol_position=self.tol_p,
                             tol_angle=self.tol_a, size=self.size,
                             rng=np.random.default_rng([self.seed, key]), stop=stop,
                             pose_free=self.world.pose_free, max_turn=self.max_turn)
        return new, moves, stop

    def _cut_loops(self, path) -> bool:
        """Cut the full turns ``path`` does not need while the clock allows; True when the
        clock stopped it (the path is then clock-dependent)."""
        from .optimize import cut_loops  # noqa: PLC0415

        loop_stop = clock_stop(lambda: self.deadline - self.reserve_of.of(path, 1.0))
        cut_loops(path, self.steering, stop=loop_stop)
        return loop_stop.fired

    def _problem(self, strategy, rnd, left_steps, done, on_progress, time_limit):
        """Round ``rnd``'s OMPL problem (its seed from the run's seed and ``rnd``)."""
        from . import ompl_adapter as oa  # noqa: PLC0415

        ws = np.asarray(self.spec.workspace, float)
        diag = float(np.hypot(*(ws[1] - ws[0])))
        packed, b2, kernel = self.world.packed, 2 * self.world.buffer, fastgeom.propagate
        goal, steer = self.goal, self.steering.steer
        push_time = self.size / self.v

        def propagate(x, y, th, vx, vy, w, t):
            return kernel(packed, b2, x, y, th, vx, vy, w, t)

        def connect(x, y, th):
            return steer((x, y, th), goal)

        return oa.Problem(
            bounds=(tuple(ws[0]), tuple(ws[1])), start=tuple(self.start), goal=tuple(goal),
            tol_position=self.tol_p, tol_angle=self.tol_a, speed_linear=self.v,
            speed_angular=self.om, control=self.cs_map, propagate=propagate, step=self.step,
            min_steps=1,
            max_steps=max(2, int(math.ceil(MAX_SEGMENT_FRACTION * diag / self.v / self.step))),
            planner=strategy.planner, time_limit=time_limit, seed=self.seed * 7919 + rnd,
            max_propagations=left_steps, selection_radius=SST_SELECTION * push_time,
            pruning_radius=SST_PRUNING * push_time, goal_bias=GOAL_BIAS,
            control_attempts=CONTROL_ATTEMPTS, connect=connect,
            connect_radius=CONNECT_RADIUS * self.size, done=done, progress=on_progress,
            progress_interval=PROGRESS_INTERVAL)

    def _rounds(self, strategy, reserve: float, shortening: bool):
        """Search rounds (module docstring): each stops at its first solution plus
        ``SEARCH_EXTRA``, its path is shortened and its loops cut; rounds go on while less
        than ``ROUNDS_SHARE`` of the limit (or the budget) is used. The best path and the
        statistics; PlanningFailed when no round found one."""
        from .optimize import Path as WPath  # noqa: PLC0415
        from .optimize import end_pose  # noqa: PLC0415

        steps, limit, work = self.steps, self.limit, self.work
        search_budget = None if steps is None else int(ROUNDS_SHARE * steps)
        t_search_end = self.t_begin + ROUNDS_SHARE * max(0.0, limit - reserve)
        best_path, last_states, first, stopped = None, None, None, "converged"
        tot_props, search_time, search_cpu, moves_total, rounds = 0, 0.0, 0.0, 0, 0
        search_duration = math.nan
        looped = math.inf  # the fastest path found with a full turn (planning.loops: avoid)
        late, too_late = False, None  # past the guess's deadline with no path (LATE_MIN)
        graph = [None, None]
        sol = None
        gated = False  # the bound's gates and free-space certificate (:meth:`with_gates`)
        for rnd in range(MAX_ROUNDS):
            if best_path is not None:  # later rounds only within the rounds' share
                if steps is not None and work[0] >= search_budget:
                    break
                if steps is None and time.perf_counter() >= t_search_end:
                    break
            left_steps = None if steps is None else max(1, steps - work[0])
            sol_first = [None, None]
            extra = (None if steps is None else max(1, int(SEARCH_EXTRA * steps)))

            def done(nsteps, elapsed, found, sol_first=sol_first, extra=extra):
                if not shortening:
                    return False
                if found and sol_first[0] is None:
                    sol_first[0], sol_first[1] = nsteps, elapsed
                if not found:
                    return False
                if extra is not None:
                    return nsteps - sol_first[0] >= extra
                return elapsed - sol_first[1] >= SEARCH_EXTRA * limit

            def on_progress(elapsed, nsteps, found):
                _sample(self.best)
                self.report(work[0] + nsteps)

            t_round = time.perf_counter()
            if best_path is None:
                reserve = self._least() if late else self._guess()
            problem = self._problem(strategy, rnd, left_steps, done, on_progress,
                                    max(0.0, self.deadline - reserve - t_round))
            cpu_s = time.process_time()
            sol = strategy.solve(problem, rnd, last_states)
            search_cpu += time.process_time() - cpu_s
            search_time += time.perf_counter() - t_round
            tot_props += sol.propagations
            if sol.graph_states is not None:
                graph[0] = (graph[0] or 0) + sol.graph_states
                graph[1] = (graph[1] or 0) + (sol.graph_motions or 0)
            work[0] += sol.propagations
            if first is None and sol.first_solution_time is not None:  # (a strategy that
                # searched in prepare says when it began)
                first = (getattr(sol, "t_start", t_round) - self.t_begin) + \
                    sol.first_solution_time
            rounds += 1
            if not sol.found:
                if sol.stopped_by in ("time", "budget"):
                    if best_path is None and steps is None and not late and \
                            self.deadline - self._least() - time.perf_counter() >= \
                            LATE_MIN * self.limit:
                        late = True  # the search goes on to the least reserve's deadline
                        continue
                    stopped = sol.stopped_by
                    break
                continue
            if getattr(sol, "links", None):  # a strategy's own path (waypoints and links)
                links, wps = list(sol.links), [np.array(p) for p in sol.wps]
            else:  # an OMPL path: its states and controls
                links = [((self.cs_map(*u), d),) for u, d in sol.segments]
                wps = [np.array(p) for p in sol.states]
            if sol.link:
                links.append(tuple(sol.link))
                wps.append(end_pose(wps[-1], sol.link))
            if not links:
                continue
            last_states = wps
            path = WPath(wps, links)
            if late and best_path is None:  # found past the guess: kept if its end fits
                need = self.reserve_of.of(path, safety=1.0)
                if time.perf_counter() + need > self.deadline:
                    too_late = (path.duration, time.perf_counter() - self.t_begin, need)
                    stopped = "time"
                    break
            if math.isnan(search_duration) or path.duration < search_duration:
                search_duration = path.duration
            if not shortening:
                best_path, stopped = path, sol.stopped_by
                break
            path, moves, stop = self._shorten(path, ROUND_STALL, rnd)
            if self._cut_loops(path) and stop.why == "converged":
                stop.why = "time"  # the clock shaped this path: it may differ elsewhere
            if not gated:  # the bound's gates after the first path's shortening, not before
                self.with_gates()
                gated = True
            moves_total += moves
            if self.max_turn is not None and heading_range(path) >= self.max_turn:
                looped = min(looped, path.duration)  # planning.loops: avoid: not a candidate
            elif best_path is None or path.duration < best_path.duration - 1e-12:
                best_path = path
            if best_path is not None:
                _improve(self.best, best_path.duration)
            if stop.why in ("time", "budget"):
                stopped = stop.why
                break
        if best_path is not None and not gated:  # (a path kept unshortened)
            self.with_gates()
        if best_path is None and too_late is not None:
            raise PlanningFailed(
                f"no plan within the time limit ({limit:g} s): {self.cfg.name} found a path "
                f"lasting {too_late[0]:.4g} s after {too_late[1]:.2f} s, but at this "
                f"machine's load its certificate, collision re-check and files need about "
                f"{too_late[2]:.2f} s, more than the limit leaves; give a longer --time-limit",
                status="timeout")
        if best_path is None and math.isfinite(looped):
            raise PlanningFailed(
                f"no path without a full turn found by {self.cfg.name} within "
                + (f"the step budget ({steps} steps" if steps is not None else
                   f"the time limit ({limit:g} s")
                + f"; planning.loops: avoid): the fastest path found lasts {looped:.4g} s and "
                "turns the assembly a full turn; set planning.loops: allow (or --loops allow), "
                "or give a longer --time-limit or more --steps", status="loops")
        if best_path is None:
            closest = sol.closest if sol is not None else math.inf
            raise PlanningFailed(
                f"no path found by {self.cfg.name} within the time limit ({limit:g} s: "
                f"{time.perf_counter() - self.t_begin:.2f} s used ({self._spent(search_time)}"
                f"), {reserve:.2f} s kept for "
                f"the certificate and files; {tot_props} propagation steps; closest approach "
                f"{closest:.4g} against a tolerance of {self.tol_p:g}; "
                f"{self.reach.describe(self.unit) if self.reach else 'no free-space search'});"
                " try a longer --time-limit, another "
                "--planner or --seed", status=sol.status if sol is not None else "timeout")
        return best_path, dict(binding=sol.binding, first=first, props=tot_props,
                               search_time=search_time, moves=moves_total, stopped=stopped,
                               search_duration=search_duration, search_cpu=search_cpu,
                               rounds=rounds, graph=tuple(graph))

    # -- the certificate -----------------------------------------------------------------
    def certified(self, twists, durations, stats) -> PlanResult:
        """Certify the path (under what is left of the limit, less the re-check's and the
        figure's share), re-check it against the obstacles, and build the result."""
        r = self.reserve_of
        traj, cert = certify(self.scenario.assembly, self.start, twists, durations, self.dt,
                             self.stage.certifier,
                             self.deadline - r([], traj_duration(durations), safety=1.0)
                             + r.slowdown() * r.fixed if self.cs.kind == "cone" else None)
        self.mark("certificate")
        _check_result(traj, self.world, self.goal, self.tol_p, self.tol_a)
        self.mark("check")
        _improve(self.best, traj.duration)
        graph = stats.get("graph", (None, None))
        return PlanResult(trajectory=traj, planner=stats["planner"], binding=stats["binding"],
                          planning_time=stats["planning_time"],
                          first_solution_time=stats["first"], propagations=stats["props"],
                          stopped_by=stats["stopped"], search_time=stats["search_time"],
                          search_duration=stats["search_duration"], moves=stats["moves"],
                          search_cpu_time=stats["search_cpu"], rounds=stats.get("rounds", 0),
                          loops=count_loops(traj), certificate=cert.summary(),
                          cost_progress=tuple(self.best[2]), graph_states=graph[0],
                          graph_motions=graph[1], stage_times=tuple(self.stages),
                          **self.common)


def _improve(best: list, duration: float) -> None:
    """Record a better path: ``best = [duration, clock origin, [(elapsed, duration), ...],
    samples]`` (the anytime curve), and take the due progress samples (:func:`_sample`)."""
    if duration < best[0] - 1e-12:
        best[0] = duration
        best[2].append((time.perf_counter() - best[1], float(duration)))
    _sample(best)


def _sample(best: list, final: bool = False, at: float | None = None) -> None:
    """Progress samples at fixed times ``k * PROGRESS_INTERVAL`` (the best duration known
    then; each due time taken once, at the first call after it), and one at the end (``at``:
    the timed part's end when an animation followed it)."""
    if len(best) < 4:
        return
    now = time.perf_counter() - best[1] if at is None else at
    samples = best[3]
    k = len(samples)
    while k * PROGRESS_INTERVAL <= now:
        samples.append((round(k * PROGRESS_INTERVAL, 6), float(best[0])))
        k += 1
    if final and (not samples or samples[-1][0] < now):
        samples.append((now, float(best[0])))


def _stop_rule(path, stall_moves, steps, work, t_end, best, progress, report,
               certifier=None, hard_end=None):
    """The shortening's stop rule: ``stall_moves`` moves without gain ('converged'), the step
    budget ('budget': ``MOVE_STEPS`` per move) or the clock ('time': ``t_end()``, the deadline
    less the reserve the current path needs, asked again at each gain); ``.why`` says
    which."""
    state = {"stall": 0, "d": path.duration, "last": time.perf_counter(), "moves": 0,
             "end": t_end(), "last_end": time.perf_counter()}

    def stop(moves):
        d = path.duration
        if d < state["d"] - 1e-12:
            state["stall"], state["d"] = 0, d
            state["end"] = t_end()  # the reserve follows the path (fewer segments, less)
        elif time.perf_counter() - state["last_end"] >= RECALIBRATE:
            state["end"], state["last_end"] = t_end(), time.perf_counter()  # ... and the
            # machine's load (Reserve.slowdown)
        else:
            state["stall"] += 1
        work[0] += (moves - state["moves"]) * MOVE_STEPS
        state["moves"] = moves
        _improve(best, d)
        if progress is not None and time.perf_counter() - state["last"] > 0.1:
            state["last"] = time.perf_counter()
            report(work[0])
        if state["stall"] >= stall_moves:
            stop.why = "converged"
            return True
        if steps is not None and work[0] >= steps:
            stop.why = "budget"
            return True
        if time.perf_counter() >= state["end"]:
            # a burst of moves first (cheap: shortcuts replace the search's many twists by a
            # few steering words), then pay the reserve off: check one unchecked direction of
            # the path, and go on if the clock still allows (the path is the same either way)
            tw = [t for t, _ in path.segments()]
            state["late"] = state.get("late", 0) + 1
            if (certifier is not None and state["late"] <= PAYOFF_MOVES
                    and state["stall"] < PAYOFF_MOVES and sum(certifier.pending(tw)) > 1
                    and time.perf_counter() < hard_end()):
                return False
            if certifier is not None and any(certifier.pending(tw)):
                certifier.add(tw, limit=1, fast=True)
                state["end"] = t_end()
                if time.perf_counter() < state["end"]:
                    return False
            stop.why = "time"
            return True
        return False

    hard_end = hard_end or t_end
    stop.why = ""
    return stop


def _finish(result: PlanResult, t_begin: float, cpu0: float) -> PlanResult:
    """The timed part's wall time (already set when an animation followed it) and CPU time."""
    total = result.total_time if result.total_time > 0 else time.perf_counter() - t_begin
    return dataclasses.replace(result, total_time=total, cpu_time=time.process_time() - cpu0)


def traj_duration(durations) -> float:
    return float(np.sum(durations)) if len(durations) else 0.0


def _check_result(traj: Trajectory, world: World, goal, tol_p, tol_a) -> None:
    if not traj.certified:
        bad = int(np.flatnonzero((traj.labels != "P") | (traj.margins <= 0))[0])
        raise PlanningFailed(f"the path's certificate failed: segment {bad} is labelled "
                             f"{traj.labels[bad]} (margin {traj.margins[bad]:.3g})",
                             status="certificate")
    poses = traj.segment_starts()
    for i, (tw, d) in enumerate(zip(traj.twists, traj.durations, strict=True)):
        if not world.motion_clear(poses[i], tw, d):
            raise PlanningFailed(f"segment {i} of the path collides on re-check",
                                 status="collision")
    ep, ea = pose_error(poses[-1], goal)
    if ep > tol_p * (1 + 1e-9) or ea > tol_a * (1 + 1e-9):
        raise PlanningFailed(f"the path ends {ep:.3g} / {math.degrees(ea):.3g} deg from the goal",
                             status="goal")


def _plan_line(cs, world, start, goal, tol_p, tol_a, dt):
    """Section V-C case 2: straight pushes along one line only."""
    d_world = se2_exp([0, 0, start[2]], cs.generators[0], 1.0)[0, :2]
    d_world = d_world / np.linalg.norm(d_world)
    delta = goal[:2] - start[:2]
    along = float(delta @ d_world)
    off = float(abs(delta[0] * d_world[1] - delta[1] * d_world[0]))
    turn = float(abs(wrap_angle(goal[2] - start[2])))
    if off > tol_p or turn > tol_a or (along < 0 and not cs.reverse):
        how = "forwards" if not cs.reverse else "forwards and backwards"
        raise PlanningFailed(
            f"this assembly can only be pushed straight along one line ({how}: no P twist "
            "turns it, Section V-C), and the goal is not on that line ahead of the start "
            f"(off by {off:.4g} across, {along:.4g} along, {math.degrees(turn):.3g} deg in "
            "angle)", status="goal off the line")
    tw = cs.control([[0.0, 0.0, 1.0 if along >= 0 else 0.0]])[0]
    dur = abs(along) / float(np.linalg.norm(tw[:2]))
    n = max(1, math.ceil(dur / dt - 1e-9))
    tw, dur = tw * (dur / (n * dt)), n * dt  # on the time grid, pushed a little slower
    if not world.motion_free(start, tw, dur):
        raise PlanningFailed("the straight push to the goal (the only P motion of this "
                             "assembly) hits an obstacle", status="collision")
    return (tw[None], np.array([dur])), None


def write_outputs(result: PlanResult, scenario, out: Path, *, animate: bool = False,
                  t_begin: float | None = None) -> PlanResult:
    """``trajectory.csv`` and ``path.png`` (with ``animate`` also ``path.gif`` and the
    self-contained ``path.html``), moved into ``out`` as one set
    (:func:`stable_transport.outputs.output_set`). A zero-length plan has no CSV (there is no
    segment to write), only the figure. Returns ``result`` with the animation's note. With
    ``t_begin`` the timed part (``total_time``) ends after ``path.png``: the animation is
    drawn after it (issue 19: it neither counts against the limit nor shortens the search)."""
    from .plotting import plot_path  # noqa: PLC0415

    notes = ()
    timed = {}
    spec = scenario.planning
    traj = result.trajectory
    with output_set(out, PLAN_FILES) as stage:
        if traj.n_segments:
            traj.write_csv(stage / "trajectory.csv", assembly=scenario.assembly,
                           units=scenario.units)
            rows = traj.sample()
            poses = np.column_stack([rows["x"], rows["y"], rows["theta"]])
        else:
            poses = np.asarray(traj.start, float)[None]
        plot_path(stage / "path.png", workspace=spec.workspace, obstacles=spec.obstacles,
                  bodies=assembly_bodies(scenario.assembly), start=spec.start, goal=spec.goal,
                  poses=poses, footprints=traj.segment_starts(),
                  title=f"{scenario.name}: {result.planner}, {traj.duration:.1f} s",
                  goal_tolerance=spec.goal_tolerance_position)
        if t_begin is not None:  # the timed part ends here: the animation is not planning
            now = time.perf_counter()
            timed = {"total_time": now - t_begin,
                     "stage_times": result.stage_times + (
                         ("files", now - t_begin - sum(t for _, t in result.stage_times)),)}
        if animate and traj.n_segments:
            from .animation import write_path_gif, write_path_html  # noqa: PLC0415

            t_anim = time.perf_counter()

            gif = write_path_gif(stage / "path.gif", traj, scenario)
            html = write_path_html(stage / "path.html", traj, scenario)
            result.files["gif"], result.files["html"] = out / "path.gif", out / "path.html"
            notes = (f"animation: {gif.frames} frames, {gif.bytes / 1024:.0f} KiB GIF; "
                     f"{html.bytes / 1024:.0f} KiB HTML, drawn in "
                     f"{time.perf_counter() - t_anim:.2f} s after the timed part",)
    if not traj.n_segments:
        result.files.pop("csv", None)
    return dataclasses.replace(result, notes=result.notes + notes, **timed)
