"""The one module that talks to OMPL (control-based planning on SE(2)).

Binding decision (checked on this machine, 2026-12-12, CPython 3.11, Linux x86_64):

- PyPI ``ompl`` 2.0.1 (nanobind): ``ompl.control.RRT``, ``KPIECE1`` and ``EST`` construct and
  solve from Python, but ``ompl.control.SST(si)`` and ``PDST(si)`` raise
  ``TypeError: ... no constructor defined!``; ``ControlSampler`` has no Python-overridable
  methods; the interpreter prints nanobind reference-leak reports at exit (exit status 0).
- PyPI ``ompl`` 1.7.0 (Py++/Boost.Python): all of RRT, KPIECE1, EST, SST construct and solve,
  but the interpreter segfaults at exit (status 139) unless ``ompl.dll_loader`` is replaced by
  a no-op before the submodules are imported (the extension modules find ``libompl`` through
  their own run path; tested: status 0).
- Choice: **pin ompl==1.7.0**, because SST (the default planner: it keeps shortening the path
  until the time limit) exists only there. This module disables ``ompl.dll_loader`` before
  importing any submodule. It still runs on 2.0.x for rrt, kpiece1 and est (the few API
  differences are handled below) and says plainly that sst needs 1.7.0 there.

Controls never need a Python control sampler: the control space is the box ``[0, 1]^3`` (a
bounded ``RealVectorControlSpace``) that ``Problem.control`` maps onto the certified cone inside
the state propagator (once per control: the twist is cached for the steps that follow), and OMPL
samples the duration (a whole number of propagation steps between the minimum and maximum control
duration). One propagation step is one call of ``Problem.propagate`` (compiled: the end pose and
the swept collision check, :mod:`stable_transport.planners.fastgeom`); a colliding step yields a
state outside the
bounds, which the validity check (one comparison) rejects.

Cost: the SE(2) space's subspace weights are ``1/speed_linear`` (position) and
``1/speed_angular`` (angle), so its distance, OMPL's default path-length objective, is a travel
time (an upper bound of it for combined moves). Goal: a region with separate position and
angle tolerances (a Python ``GoalSampleableRegion``, so RRT's and SST's goal bias work), widened
by the optional ``connect`` callback to states from which a closed-form final approach reaches
the goal (:mod:`stable_transport.planners.steering`); the found path's states and controls are
returned with the
approach from its last state (``Solution.link``), and :mod:`stable_transport.planners.optimize`
shortens the
whole. OMPL 2.0.x has no ParamSet access from Python, so planner settings go through the setters
it has.

Termination: the wall clock (``time_limit``) always; a step budget (``max_propagations``) when
given, and ``done()`` (the caller's rule, e.g. "a solution exists and enough extra steps were
spent") when given. Determinism: ``ompl.util.RNG.setSeed(seed)`` before anything is built (OMPL
reseeds its seed generator, so later runs in the same process repeat too); a run that ends by
the step budget or ``done()`` (not by the clock) repeats exactly.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import ompl

_V1 = callable(getattr(ompl, "dll_loader", None))
if _V1:  # ompl 1.7.x: its loader makes the interpreter crash at exit; the run path suffices
    ompl.dll_loader = lambda lib, path: None

from ompl import base as ob  # noqa: E402
from ompl import control as oc  # noqa: E402
from ompl import util as ou  # noqa: E402

from stable_transport.outputs import signal_pending, signals_deferred  # noqa: E402

PLANNERS = ("sst", "rrt", "kpiece1", "est")
BINDING = f"ompl {'1.x (Py++)' if _V1 else '2.x (nanobind)'}"


@dataclass(frozen=True)
class Problem:
    """A control-based planning query on SE(2); callbacks are plain Python functions.

    ``control(u0, u1, u2) -> (vx, vy, w)`` maps a box control to a body twist (called once per
    control); ``propagate(x, y, th, vx, vy, w, t) -> (x', y', th', free)`` moves a pose by one
    step and checks its swept motion; ``step`` the propagation step (s);
    ``min_steps``/``max_steps`` bound a control's duration in steps. ``time_limit`` is wall
    clock (always in force); ``max_propagations`` a step budget; ``done(steps, elapsed,
    found)`` an extra stop rule; ``progress(elapsed, steps, best_state_goal_distance)`` is
    called about every ``progress_interval`` seconds.
    """

    bounds: tuple[tuple[float, float], tuple[float, float]]
    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    tol_position: float
    tol_angle: float
    speed_linear: float
    speed_angular: float
    control: Callable[[float, float, float], tuple[float, float, float]]
    propagate: Callable
    step: float
    min_steps: int
    max_steps: int
    planner: str = "sst"
    time_limit: float = 10.0
    seed: int | None = None
    max_propagations: int | None = None
    selection_radius: float | None = None
    pruning_radius: float | None = None
    goal_bias: float | None = None
    control_attempts: int = 1
    connect: Callable[[float, float, float], tuple | None] | None = None
    connect_radius: float = 0.0
    done: Callable[[int, float, bool], bool] | None = None
    progress: Callable[[float, int, bool], None] | None = None
    progress_interval: float = 0.2
    sampler: Callable[[], tuple[float, float, float]] | None = None
    """The planner's state samples (a pose); None: OMPL's uniform sampler."""


@dataclass(frozen=True)
class Solution:
    """Found (exact) or not; the path's ``states`` (poses) and ``segments`` ``(u, duration)``
    between them; planner statistics."""

    found: bool
    status: str
    segments: tuple[tuple[tuple[float, float, float], float], ...]
    planning_time: float
    first_solution_time: float | None
    propagations: int
    planner: str
    binding: str
    closest: float = math.inf
    """Least goal distance seen, ``max(|dxy|, |dtheta| * tol_position / tol_angle)``."""
    link: tuple = ()
    """Final approach ``((twist, duration), ...)`` from the path's last state (``connect``)."""
    states: tuple = ()
    first_solution_steps: int | None = None
    stopped_by: str = ""
    """What ended the search: 'budget', 'done', 'time' or 'planner'."""
    graph_states: int | None = None
    graph_motions: int | None = None
    """The planner's graph after the solve (``PlannerData``: vertices, edges)."""


def available_planners() -> tuple[str, ...]:
    """Planner names this binding can construct (sst needs ompl 1.7.x)."""
    return PLANNERS if _V1 else tuple(p for p in PLANNERS if p != "sst")


def _fn(wrapper_name: str, f):
    return getattr(ob if wrapper_name != "StatePropagatorFn" else oc, wrapper_name)(f) \
        if _V1 else f


def _wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class _Goal(ob.GoalSampleableRegion):
    """Pose region: |dxy| <= tol_position and |dtheta| <= tol_angle (sampleable: goal bias)."""

    def __init__(self, si, goal, tol_position, tol_angle, clock, connect=None, radius=0.0):
        super().__init__(si)
        self._connect, self._radius = connect, radius
        self.links: dict = {}
        self._g = goal
        self._tol = (tol_position, tol_angle)
        self._n = 0
        self._k = tol_position / tol_angle
        self._clock = clock
        self.first = None
        self.first_steps = None
        self.count = None
        self.best = math.inf
        self.setThreshold(tol_position)

    def distanceGoal(self, state):  # noqa: N802  (OMPL's name)
        x, y, th = state.getX(), state.getY(), state.getYaw()
        dxy = math.hypot(x - self._g[0], y - self._g[1])
        d = max(dxy, abs(_wrap_angle(th - self._g[2])) * self._k)
        if d > self.getThreshold() and self._connect is not None and dxy <= self._radius:
            key = (x, y, th)
            link = self.links.get(key)
            if link is None and key not in self.links:
                link = self.links[key] = self._connect(x, y, th)
            if link is not None:
                d = 0.0
        if d < self.best:
            self.best = d
        if self.first is None and d <= self.getThreshold():
            self.first = self._clock()
            self.first_steps = self.count[0] if self.count is not None else None
        return d

    def sampleGoal(self, state):  # noqa: N802
        # a deterministic low-discrepancy walk over the goal region (no extra RNG)
        self._n += 1
        a, b, c = ((self._n * g) % 1.0 for g in (0.7548776662, 0.5698402910, 0.6180339887))
        r = 0.5 * self._tol[0] * math.sqrt(a)
        state.setX(self._g[0] + r * math.cos(2 * math.pi * b))
        state.setY(self._g[1] + r * math.sin(2 * math.pi * b))
        state.setYaw(_wrap_angle(self._g[2] + 0.5 * self._tol[1] * (2 * c - 1)))

    def maxSampleCount(self):  # noqa: N802
        return 1 << 30


def _make_planner(name: str, si, problem: Problem):
    if name not in PLANNERS:
        raise ValueError(f"unknown planner {name!r}; choose one of {', '.join(PLANNERS)}")
    if name not in available_planners():
        raise ValueError(f"planner {name!r} cannot be built with the installed {BINDING} "
                         "bindings (SST is not constructible from Python in ompl 2.0.x); "
                         "install ompl==1.7.0 or choose rrt, kpiece1 or est")
    planner = {"sst": getattr(oc, "SST", None), "rrt": oc.RRT, "kpiece1": oc.KPIECE1,
               "est": oc.EST}[name](si)
    settings = {"goal_bias": problem.goal_bias}
    if name == "sst":
        settings.update(selection_radius=problem.selection_radius,
                        pruning_radius=problem.pruning_radius)
    try:
        params = planner.params()
    except TypeError:  # ompl 2.0.x cannot return a ParamSet: use the setters it has
        params = None
    for k, v in settings.items():
        if v is None:
            continue
        if params is not None and params.hasParam(k):
            params.setParam(k, repr(float(v)))
        else:
            setter = getattr(planner, "set" + "".join(w.title() for w in k.split("_")), None)
            if setter is not None:
                setter(float(v))
    return planner


def _state(space, x, y, th):
    if _V1:
        s = ob.State(space)
        s().setX(x)
        s().setY(y)
        s().setYaw(th)
        return s
    s = space.allocState()
    s.setX(x)
    s.setY(y)
    s.setYaw(th)
    return s


def _graph_size(ss, si) -> tuple[int | None, int | None]:
    """States and motions (edges) of the planner's graph after the solve (OMPL's
    ``PlannerData``, what its Benchmark stores as ``graph states`` / ``graph motions``); None
    when the binding cannot say."""
    try:
        pd = (oc.PlannerData if hasattr(oc, "PlannerData") else ob.PlannerData)(si)
        ss.getPlanner().getPlannerData(pd)
        return int(pd.numVertices()), int(pd.numEdges())
    except (AttributeError, TypeError, RuntimeError):
        return None, None


class _Sampler(ob.StateSampler):
    """States from a Python function (the lead's bias, :mod:`.lead`)."""

    def __init__(self, space, fn):
        super().__init__(space)
        self._fn = fn

    def sampleUniform(self, state):  # noqa: N802  (OMPL's names)
        x, y, th = self._fn()
        state.setX(x)
        state.setY(y)
        state.setYaw(th)

    def sampleUniformNear(self, state, near, distance):  # noqa: N802
        self.sampleUniform(state)

    def sampleGaussian(self, state, mean, stddev):  # noqa: N802
        self.sampleUniform(state)


def _use_sampler(space, fn) -> None:
    keep = []

    def alloc(sp):
        smp = _Sampler(sp, fn)
        keep.append(smp)  # the C++ side holds it; keep the Python object alive too
        return smp

    space._samplers = keep
    space.setStateSamplerAllocator(ob.StateSamplerAllocator(alloc) if _V1 else alloc)


def solve(problem: Problem) -> Solution:
    """Plan with OMPL; never raises for "no path" (``found`` is False then)."""
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    if problem.seed is not None:
        ou.RNG.setSeed(int(problem.seed) + 1)  # OMPL needs a positive seed; 0 -> 1, 1 -> 2
    space = ob.SE2StateSpace()
    b = ob.RealVectorBounds(2)
    for i in range(2):
        b.setLow(i, float(problem.bounds[0][i]))
        b.setHigh(i, float(problem.bounds[1][i]))
    space.setBounds(b)
    if problem.sampler is not None:
        _use_sampler(space, problem.sampler)
    space.setSubspaceWeight(0, 1.0 / problem.speed_linear)
    space.setSubspaceWeight(1, 1.0 / problem.speed_angular)
    cspace = oc.RealVectorControlSpace(space, 3)
    cb = ob.RealVectorBounds(3)
    cb.setLow(0.0)
    cb.setHigh(1.0)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    si = ss.getSpaceInformation()

    count = [0]
    cache: dict = {}
    control, step_fn = problem.control, problem.propagate
    outside = float(problem.bounds[0][0]) - 1e9
    marker = outside * 0.5

    def propagate(start, u, duration, result):
        count[0] += 1
        key = (u[0], u[1], u[2])
        tw = cache.get(key)
        if tw is None:
            if len(cache) > 4096:
                cache.clear()
            tw = cache[key] = control(*key)
        nx, ny, nth, free = step_fn(start.getX(), start.getY(), start.getYaw(), tw[0], tw[1],
                                    tw[2], duration)
        if free:
            result.setX(nx)
            result.setY(ny)
        else:  # mark the state invalid
            result.setX(outside)
            result.setY(outside)
        result.setYaw(_wrap_angle(nth))

    def valid(state):
        return state.getX() > marker

    ss.setStateValidityChecker(_fn("StateValidityCheckerFn", valid))
    ss.setStatePropagator(_fn("StatePropagatorFn", propagate))
    si.setPropagationStepSize(problem.step)
    if problem.control_attempts > 1 and _V1:  # steer: best of k random controls (1.7 only)
        k = int(problem.control_attempts)

        def alloc(si_):
            return oc.SimpleDirectedControlSampler(si_, k)

        si.setDirectedControlSamplerAllocator(
            oc.DirectedControlSamplerAllocator(alloc) if _V1 and hasattr(
                oc, "DirectedControlSamplerAllocator") else alloc)
    si.setMinMaxControlDuration(int(problem.min_steps), int(problem.max_steps))

    t0 = time.perf_counter()
    goal = _Goal(si, problem.goal, problem.tol_position, problem.tol_angle,
                 lambda: time.perf_counter() - t0, problem.connect, problem.connect_radius)
    goal.count = count
    ss.setStartState(_state(space, *problem.start))
    ss.setGoal(goal)
    ss.setPlanner(_make_planner(problem.planner, si, problem))
    ss.setup()

    budget, limit, done = problem.max_propagations, problem.time_limit, problem.done
    progress, interval = problem.progress, problem.progress_interval
    why = ["planner"]
    next_report = [interval]

    def stop():
        if signal_pending():  # Ctrl-C or SIGTERM: stop OMPL, raise once it has returned
            why[0] = "signal"
            return True
        elapsed = time.perf_counter() - t0
        if progress is not None and elapsed >= next_report[0]:
            next_report[0] = elapsed + interval
            progress(elapsed, count[0], goal.first is not None)
        if budget is not None and count[0] >= budget:
            why[0] = "budget"
            return True
        if done is not None and done(count[0], elapsed, goal.first is not None):
            why[0] = "done"
            return True
        if elapsed >= limit:
            why[0] = "time"
            return True
        return False

    ptc = ob.PlannerTerminationCondition(_fn("PlannerTerminationConditionFn", stop))
    t0 = time.perf_counter()
    with signals_deferred():  # never raise inside OMPL's C++ loop (a signal there crashed it)
        status = ss.solve(ptc)
    elapsed = time.perf_counter() - t0
    graph = _graph_size(ss, si)
    exact = bool(ss.haveExactSolutionPath())
    segments: list = []
    states: list = []
    link: tuple = ()
    if exact:
        path = ss.getSolutionPath()
        for i in range(path.getControlCount()):
            c = path.getControl(i)
            segments.append(((float(c[0]), float(c[1]), float(c[2])),
                             float(path.getControlDuration(i))))
        for i in range(path.getStateCount()):
            st = path.getState(i)
            states.append((float(st.getX()), float(st.getY()), float(st.getYaw())))
        x, y, th = states[-1]
        d = max(math.hypot(x - problem.goal[0], y - problem.goal[1]),
                abs(_wrap_angle(th - problem.goal[2])) * goal._k)
        if d > goal.getThreshold():
            key = (path.getState(len(states) - 1).getX(), path.getState(len(states) - 1).getY(),
                   path.getState(len(states) - 1).getYaw())
            link = goal.links.get(key) or (problem.connect(*key) if problem.connect else None)
            if not link:
                exact = False
    return Solution(found=exact, status=str(status), segments=tuple(segments),
                    planning_time=elapsed, first_solution_time=goal.first,
                    propagations=count[0], planner=problem.planner, binding=BINDING,
                    closest=goal.best, link=tuple(link or ()), states=tuple(states),
                    first_solution_steps=goal.first_steps, stopped_by=why[0],
                    graph_states=graph[0], graph_motions=graph[1])
