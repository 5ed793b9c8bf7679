"""Search strategies (issue 22, ARCHITECTURE "Search strategies"): one interface for the ways a
``plan`` round searches, all of them around OMPL's control-based planners.

A strategy is made once per run (:func:`make`), may look at the map once before the rounds
(:meth:`Strategy.prepare`, inside the time limit, under its own deadline) and then answers each
round's :class:`.ompl_adapter.Problem` with an :class:`.ompl_adapter.Solution`
(:meth:`Strategy.solve`). Everything else (bound, rounds, shortening, certificate, files) is the
same for every strategy (:mod:`.plan`).

- an OMPL planner by name (``sst``, ``rrt``, ``kpiece1``, ``est``, ...): :class:`Ompl`, the
  problem as it is;
- ``lead``: one SST tree whose samples follow a lead through free space (:func:`.lead.biased`);
  once a path exists, every other round is plain SST (other homotopy classes);
- ``legs``: SST leg by leg between waypoints of the lead (:func:`.lead.solve`); later rounds go
  leg by leg between the states of the round before;
- ``lattice``: hybrid A* over the certified primitives (:mod:`.lattice`) finds the first path,
  which round 0 returns as it is; the next rounds search lattices of other resolutions and
  weights (``LATTICE_ROUNDS``), later rounds are SST. It looks first, before the no-plan
  proof (:meth:`Strategy.early`, a short share of the limit): a path found then makes the
  proof moot, and a goal with no plan is still refused within about a second. When its
  lattice is exhausted from the start, or backwards from the goal region, and again twice as
  fine, it says so (:meth:`Strategy.no_path`) and the run ends with that resolution-limited no;
  a backward search that reaches the start's region gives a path instead (round 1 beside the
  forward search's, or round 0 when that found nothing).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import ompl_adapter as oa

LEAD_SHARE, LEAD_MAX = 0.1, 1.5
"""The lead's grid search stops after this share of the limit, at most this many seconds."""
LEAD_MARGIN = 0.5
"""The lead keeps this many lead cells of extra clearance (it is retried without)."""
LATTICE_EARLY, LATTICE_EARLY_MAX = 0.05, 0.5
"""The lattice's first look stops after this share of the limit, at most this many seconds."""
LATTICE_CONFIRM, LATTICE_CONFIRM_MAX = 0.3, 3.0
"""When a lattice search is exhausted, the finer lattice that confirms it stops after this
share of the limit, at most this many seconds (then no claim is made and SST rounds follow:
on such a query the finer lattice is the better search, so it may take the lattice's share)."""
BACKWARD, BACKWARD_MAX = 0.08, 0.8
"""When the first look neither finds a path nor is exhausted, the backward lattice search from
the goal region (:func:`.lattice.backward`) stops after this share of the limit, at most this
many seconds: a goal that can be entered from a handful of poses only is found out at once,
and a goal pose that is easier to leave than to enter gets its first path (stop 28: 0.08-0.30
s on three random queries that nothing else solved in 60 s; 4 % and 0.4 s before)."""
BACKWARD_TURN = 0.1
"""Seconds of each turn the backward search and the forward lattice take
(:meth:`Lattice._backward_turns`, backward first): whichever of them finds a path first ends
both, about twice as late as alone at worst (a random intel-lab query's backward search had
used its whole 0.81 s without a path before the forward lattice went on and found one in
0.33-0.74 s)."""
CONFIRM_LATTICE = (96, 0.125, 1)
"""The confirming lattice: heading bins, cell (assembly sizes), propagation steps per move:
twice as fine in each as the first look's (48, 0.25, 2)."""
LATTICE_SHARE = 0.3
"""The lattice search (when the first look found nothing) stops after this share of the
limit; SST rounds follow. Each of the later lattice rounds stops after this share too."""
LATTICE_WITH_BACK = 0.15
"""The share instead of ``LATTICE_SHARE`` when the backward search already has a path: the
forward lattice goes on only briefly, and the rounds get the rest. Of 63 random queries
(``random_queries.py``, seeds 7, 8 held out, 44), 9 ran the backward search and 4 of those
got its path; the forward search then found one within 0.95 s once, and none within its 3 s
three times (``--time-limit 10``)."""
GO_ON = 0.5
"""When the first lattice found no path before the rounds, round 0 lets it go on
(:class:`.lattice.Search`: none of its work is lost) for this share of the time the rounds
have; SST rounds have the rest."""
LATTICE_ROUNDS = ((1.0, 48, 0.25), (1.2, 72, 0.125), (1.0, 72, 0.125), (1.0, 96, 1 / 6),
                  (1.0, 64, 0.2), (1.0, 36, 1 / 3))
"""Rounds 1, 2, ... after the first path: lattice searches of other weights, heading bins and
cells (``(weight, headings, cell in assembly sizes)``): each lattice's best path is another
start for the shortening (seeds 1-2 on the nine public maps: the ratio improved by up to 3 %,
never worsened). SST rounds follow them. Under a step budget a round is stopped only by the
budget or by the end of the limit (which the run then reports), so the path stays the same on
any machine."""


@dataclass(frozen=True)
class Context:
    """What a strategy may use to prepare: the moving bodies and their size, the planner's
    grown obstacles and shrunk workspace, the query, the speeds, the certified directions of
    motion (angles of the primitives' linear velocities), the limit (s), the collision world,
    control set, primitives and steps."""

    bodies: tuple
    size: float
    obstacles: tuple
    inner: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    tol_position: float
    tol_angle: float
    speed_linear: float
    speed_angular: float
    directions: np.ndarray
    limit: float
    world: object = None
    """The planner's collision world (:class:`.collision.World`)."""
    control_set: object = None
    turns: np.ndarray | None = None
    pushes: np.ndarray | None = None
    """The certified primitives of the search (full-speed turning twists, translations)."""
    step: float = 0.0
    dt: float = 0.0
    steps: int | None = None
    """The propagation step (s), the steering's time grid (s: a word's segments last whole
    steps of it) and the run's step budget."""
    avoid_loops: bool = False
    """``planning.loops: avoid``: the path must not make a full turn (the lattice rounds after
    the first search look for one in heading windows; the first search, under the clock, does
    not, so a step budget still gives the same path on any machine)."""
    steer: Callable | None = None
    """The run's exact steering (:meth:`.steering.Steering.steer`), the one the shortening
    uses."""
    end: Callable[[], float] | None = None
    """The ``perf_counter`` time by which the work before the rounds must end, whatever its
    own shares (the run's deadline less the reserve for a first path: :meth:`until`)."""

    def until(self, seconds: float) -> float:
        """The deadline of a search that may take ``seconds`` from now, never past
        :attr:`end`."""
        t = time.perf_counter() + seconds
        return t if self.end is None else min(t, self.end())


class Strategy:
    """The interface (module docstring). ``planner``: the OMPL planner the rounds run."""

    name: str = ""
    planner: str = ""

    def warm_up(self) -> None:
        """At start-up (before the limit): compile or load what the strategy runs."""

    def early(self, ctx: Context) -> bool:
        """A first look before the no-plan proof (inside the limit); True when it found a path
        (the proof is then skipped)."""
        return False

    def prepare(self, ctx: Context) -> tuple[str, ...]:
        """Once, before the first round; returns notes for the summary."""
        return ()

    def no_path(self, ctx: Context) -> str | None:
        """After :meth:`early` and the no-plan proof (when it did not close), and again after
        :meth:`prepare`: why the strategy's own search, at its resolution, reaches no goal pose
        (a resolution-limited no, not a proof), or None when it cannot say. The planner then
        answers at once instead of searching the rest of the limit."""
        return None

    def has_path(self) -> bool:
        """A path is known before the rounds (the first look or the preparation found one)."""
        return False

    def solve(self, problem: oa.Problem, rnd: int, last_states) -> oa.Solution:
        """Round ``rnd``'s search; ``last_states``: the poses of the last path found (or
        None). The answer is an OMPL solution (states and controls), or any object with its
        fields plus ``links`` and ``wps``: a path of certified twists as found (waypoint
        poses and ``((twist, duration), ...)`` links), and ``t_start`` when the search ran
        before the round (its first-solution time counts from then)."""
        return oa.solve(problem)


class Ompl(Strategy):
    """An OMPL planner on the problem as it is."""

    def __init__(self, name: str):
        self.name = self.planner = name


class _Led(Strategy):
    """A strategy that first computes the lead (:func:`.reachability.lead`)."""

    planner = "sst"

    def __init__(self):
        self.chain = None
        self.wps = None
        self.size = 0.0

    def prepare(self, ctx: Context) -> tuple[str, ...]:
        from . import lead as lead_mod  # noqa: PLC0415
        from .reachability import LEAD_CELLS_PER_SIZE  # noqa: PLC0415
        from .reachability import lead as reach_lead  # noqa: PLC0415

        self.size, self.cell = ctx.size, ctx.size / LEAD_CELLS_PER_SIZE
        t_lead = ctx.until(min(LEAD_MAX, LEAD_SHARE * ctx.limit))
        for margin in (LEAD_MARGIN * self.cell, 0.0):
            self.chain = reach_lead(ctx.bodies, ctx.obstacles, ctx.inner, ctx.start, ctx.goal,
                                    ctx.tol_position, ctx.tol_angle,
                                    speed_linear=ctx.speed_linear,
                                    speed_angular=ctx.speed_angular, margin=margin,
                                    directions=ctx.directions, deadline=t_lead)
            if self.chain is not None or time.perf_counter() > t_lead:
                break
        if self.chain is None:
            return ("lead: no free-space chain found in time: plain SST",)
        self.wps = lead_mod.waypoints(self.chain, self.size)
        return ()


class Lead(_Led):
    name = "lead"

    def solve(self, problem, rnd, last_states):
        from . import lead as lead_mod  # noqa: PLC0415

        if self.chain is not None and (last_states is None or rnd % 2 == 0):
            return oa.solve(lead_mod.biased(problem, self.chain, self.size, self.cell))
        return oa.solve(problem)


class Legs(_Led):
    name = "legs"

    def solve(self, problem, rnd, last_states):
        from . import lead as lead_mod  # noqa: PLC0415

        wps = self.wps if last_states is None else list(last_states)
        if wps:
            return lead_mod.solve(problem, wps, self.size)
        return oa.solve(problem)


class Lattice(Strategy):
    name, planner = "lattice", "sst"

    def __init__(self):
        self.found = None
        self.exhausted = None
        self.backward_done = False
        self.back = None
        self.coarse = None  # the first lattice, once exhausted
        self.fine_share = 0.0  # the seconds the confirming lattice had
        self.open_searches = {}  # the lattice searches the clock stopped, to go on with
        self.spent = 0.0  # seconds the first lattice has searched

    def warm_up(self) -> None:
        from . import lattice  # noqa: PLC0415

        lattice.warm_up()

    @staticmethod
    def _query(ctx: Context, seconds: float, before_rounds: bool = True,
               **kw) -> tuple[tuple, dict]:
        """The positional and keyword arguments of the lattice's searches
        (:func:`.lattice.solve_round`, :func:`.lattice.backward`) for this query, stopping
        ``seconds`` from now (and, ``before_rounds``, at the end of the work before the
        rounds: :meth:`Context.until`)."""
        deadline = ctx.until(seconds) if before_rounds else time.perf_counter() + seconds
        return (ctx.control_set, ctx.world, ctx.turns, ctx.pushes), dict(
            step=ctx.step, dt=ctx.dt, start=ctx.start, goal=ctx.goal,
            tol_position=ctx.tol_position, tol_angle=ctx.tol_angle, size=ctx.size,
            deadline=deadline, **kw)

    @staticmethod
    def _confirm_seconds(ctx: Context) -> float:
        return min(LATTICE_CONFIRM_MAX, LATTICE_CONFIRM * ctx.limit)

    @staticmethod
    def _lattice(ctx: Context, seconds: float, max_steps, before_rounds: bool = True, **kw):
        from . import lattice  # noqa: PLC0415

        args, kwargs = Lattice._query(ctx, seconds, before_rounds, max_steps=max_steps, **kw)
        return lattice.solve_round(*args, **kwargs)

    def _go_on(self, ctx: Context, key, seconds: float, max_steps, before_rounds: bool = True,
               **kw):
        """The lattice search ``key`` (one per set of lattice parameters ``kw``) for
        ``seconds`` more: the one the clock or the budget stopped last time goes on where it
        was (:class:`.lattice.Search`), none of its work is done twice (under the same step
        budget it ends at once, as a search run again from the start would)."""
        sol = self._lattice(ctx, seconds, max_steps, before_rounds=before_rounds,
                            resume=self.open_searches.pop(key, None), **kw)
        if sol.search is not None:  # stopped by the clock or the step budget
            self.open_searches[key] = sol.search
        return sol

    def _search(self, ctx: Context, seconds: float, confirm: bool = True) -> None:
        """The first lattice; when it is exhausted (every cell the certified moves reach from
        the start expanded, none in the goal region: a boxed-in start, as random queries on
        the public maps give), a lattice twice as fine in cell, heading and move length
        searches again (``CONFIRM_LATTICE``, for ``seconds`` or its confirming share, the
        longer): a path it finds is kept, and its exhaustion too is the resolution-limited no
        of :meth:`no_path`. ``seconds`` is the first lattice's time in all, the first look's
        included. Called again (:meth:`prepare`), a search the clock stopped goes on
        (:meth:`_go_on`) to its longer share; an exhausted one is not run again. Without
        ``confirm`` only the first lattice searches (a turn of :meth:`_backward_turns`)."""
        if self.coarse is None:
            t0 = time.perf_counter()
            sol = self._go_on(ctx, "coarse", max(0.0, seconds - self.spent), ctx.steps)
            self.spent += time.perf_counter() - t0
            self.found = sol if sol.found else None
            self.last = sol
            if sol.found or sol.result.status != "exhausted":
                return
            self.coarse = sol
        if not confirm:
            return
        headings, cell, steps = CONFIRM_LATTICE
        share = max(self._confirm_seconds(ctx), seconds)
        if share <= self.fine_share:
            return
        more, self.fine_share = share - self.fine_share, share
        fine = self._go_on(ctx, "fine", more, ctx.steps, headings=headings, cell=cell,
                           steps=steps)
        self.last = fine
        if fine.found:
            self.found = fine
        elif fine.result.status == "exhausted":
            from .lattice import CELL, HEADINGS  # noqa: PLC0415

            self.exhausted = (
                f"the lattice of certified motions is exhausted: from the start it reaches "
                f"{self.coarse.result.nodes} poses at {CELL:g} assembly sizes and {HEADINGS} "
                f"heading bins, and {fine.result.nodes} at {cell:g} sizes, {headings} bins and "
                "half-length moves, none in the goal region")

    def early(self, ctx: Context) -> bool:
        self._search(ctx, min(LATTICE_EARLY_MAX, LATTICE_EARLY * ctx.limit))
        return self.found is not None

    def no_path(self, ctx: Context) -> str | None:
        """An exhausted search from the start (:meth:`_search`), else, once, the backward
        check of :meth:`_backward` (after the proof: a goal the proof refuses costs it
        nothing)."""
        if self.found is None and self.exhausted is None and not self.backward_done:
            self.backward_done = True
            self._backward(ctx)
        return self.exhausted

    def _backward(self, ctx: Context) -> None:
        """The lattice run backwards from the goal region (:func:`.lattice.backward`). When it
        reaches the start's region, that path run forwards, joined to the exact start by a
        steering word (:func:`.lattice.forward_of`), is a path of the run (:meth:`prepare`,
        :meth:`solve`): a goal pose that few poses lead into is easier to leave than to enter
        (not under ``--steps``: the search ran under the clock, and the path must not depend
        on it). When it is exhausted, it runs again twice as fine
        (``CONFIRM_LATTICE``): both exhausted is the resolution-limited no of :meth:`no_path`
        (a goal pose between obstacles that only a few poses lead into, none of them reached
        from the start)."""
        from . import lattice  # noqa: PLC0415

        t0 = time.perf_counter()
        coarse = self._backward_turns(ctx)
        if coarse is None:  # the forward lattice found a path meanwhile
            return
        if coarse.path is not None and ctx.steps is None:
            self._adopt(ctx, coarse.path, t0)
        if coarse.status != "exhausted":
            return
        headings, cell, steps = CONFIRM_LATTICE
        args, kw = self._query(ctx, self._confirm_seconds(ctx), max_steps=ctx.steps,
                               headings=headings, cell=cell, steps=steps)
        fine = lattice.backward(*args, **kw)
        if fine.status == "exhausted":
            self.exhausted = (
                f"the lattice of certified motions enters the goal region from only "
                f"{coarse.poses} poses at {lattice.CELL:g} assembly sizes and "
                f"{lattice.HEADINGS} heading bins, and {fine.poses} at {cell:g} sizes, "
                f"{headings} bins and half-length moves (searched backwards from the goal "
                "region), none of them reached from the start")

    def _backward_turns(self, ctx: Context):
        """The coarse backward search for its share (``BACKWARD``, ``BACKWARD_MAX``), taking
        turns of ``BACKWARD_TURN`` s with the first forward lattice going on where the clock
        stopped it (:meth:`_search` without its confirmation, within ``LATTICE_SHARE`` of the
        limit); the backward search runs alone for the rest of its share once the forward one
        cannot go on (it ended, or its share is used) and under a step budget (the forward
        one's path must not depend on the clock). The turns end at the end of the work before
        the rounds (:attr:`Context.end`). The backward search's :class:`.lattice.Backward`, or
        None when the forward lattice found a path first."""
        from . import lattice  # noqa: PLC0415

        def past_end() -> bool:
            return ctx.end is not None and time.perf_counter() >= ctx.end()

        left = min(BACKWARD_MAX, BACKWARD * ctx.limit)
        got = None
        while True:
            alone = ctx.steps is not None or "coarse" not in self.open_searches or \
                self.spent >= LATTICE_SHARE * ctx.limit  # (an ended search is not kept)
            t0 = time.perf_counter()
            args, kw = self._query(ctx, left if alone else min(left, BACKWARD_TURN),
                                   max_steps=ctx.steps,
                                   resume=None if got is None else got.search)
            got = lattice.backward(*args, **kw)
            left -= time.perf_counter() - t0
            if alone or got.search is None or left <= 0 or past_end():
                return got
            self._search(ctx, min(self.spent + BACKWARD_TURN, LATTICE_SHARE * ctx.limit),
                         confirm=False)
            if self.found is not None:
                return None
            if past_end():
                return got

    def _adopt(self, ctx: Context, path, t0: float) -> None:
        """A backward search's path (:meth:`_backward`), when a steering word joins the exact
        start to it: ``self.back``."""
        from . import lattice  # noqa: PLC0415

        got = lattice.forward_of(path, ctx.start, ctx.steer, ctx.size)
        if got is None:
            return
        wps, links = got
        self.back = lattice.RoundSolution(
            found=True, status="found", stopped_by="done",
            propagations=path.checks * lattice.STEPS,
            first_solution_time=time.perf_counter() - t0, graph_states=path.nodes,
            graph_motions=max(0, path.nodes - 1), wps=wps, links=links, result=path,
            t_start=t0, binding="lattice (hybrid A*, numba; backwards from the goal region)")

    def has_path(self) -> bool:
        return self.found is not None

    def prepare(self, ctx: Context) -> tuple[str, ...]:
        """The first look's search again, longer (it is deterministic), when it found
        nothing (``LATTICE_SHARE``; ``LATTICE_WITH_BACK`` when the backward search has a
        path); then the first path is its path, else the backward search's (which is
        otherwise round 1: both are shortened and the faster is kept; on a random parking
        query the forward path ended 6 % faster)."""
        self.ctx = ctx
        if self.found is None:
            share = LATTICE_SHARE if self.back is None else LATTICE_WITH_BACK
            self._search(ctx, share * ctx.limit)
        if self.found is None and self.back is not None:
            self.found, self.back = self.back, None
        if self.found is None:
            return (f"lattice: no path ({self.last.status}): SST rounds",)
        return ()

    def solve(self, problem, rnd, last_states):
        """Round 0: the first path, or, when there is none yet, the first lattice going on
        (``GO_ON``); round 1: the backward search's path when there is one besides it; then
        the lattice rounds (``LATTICE_ROUNDS``), then SST."""
        if rnd == 0 and self.found is not None:
            return self.found
        extra = int(self.back is not None)
        if extra and rnd == 1:
            return self.back
        if rnd == 0 and self.found is None and problem.max_propagations is None and \
                "coarse" in self.open_searches:
            # the first lattice, stopped by its share (or, at load, by the work before the
            # rounds), goes on for part of the time left; SST rounds follow
            sol = self._go_on(self.ctx, "coarse", GO_ON * problem.time_limit, None,
                              before_rounds=False)
            if sol.found:
                self.found = sol
            return sol
        if self.found is not None and rnd - extra <= len(LATTICE_ROUNDS):
            weight, headings, cell = LATTICE_ROUNDS[rnd - extra - 1]
            budget = problem.max_propagations
            seconds = problem.time_limit if budget is not None else min(
                problem.time_limit, LATTICE_SHARE * self.ctx.limit)
            sol = self._lattice(self.ctx, seconds, budget, before_rounds=False, weight=weight,
                                headings=headings, cell=cell, avoid_loops=self.ctx.avoid_loops)
            if budget is not None and sol.stopped_by == "lattice time":
                sol = dataclasses.replace(sol, stopped_by="time")  # the limit's end
            return sol
        return oa.solve(problem)


STRATEGIES = {"lead": Lead, "legs": Legs, "lattice": Lattice}
"""Strategies beside OMPL's planners (each runs ``.planner``)."""


def make(name: str) -> Strategy:
    """The strategy called ``name``: one of ``STRATEGIES`` or an OMPL planner."""
    return STRATEGIES[name]() if name in STRATEGIES else Ompl(name)


def planner_of(name: str) -> str:
    """The OMPL planner the strategy ``name`` runs."""
    return STRATEGIES[name].planner if name in STRATEGIES else name
