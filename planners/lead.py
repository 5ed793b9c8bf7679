"""Search strategy ``lead`` (issue 22): OMPL's SST guided by a lead through free space.

Syclop's idea (Plaku, Kavraki, Vardi: a discrete lead through a workspace decomposition guides
the control-based tree), on the free configuration-space grid of :mod:`.reachability`: the
cheapest chain of free cells from start to goal (:func:`.reachability.lead`) is cut into
waypoints about ``SPACING`` assembly sizes apart (and wherever the lead's heading has turned
by ``TURN``); SST then plans leg by leg, from the pose it reached to the next waypoint (a loose
pose region, ``LEG_TOL_*``), each leg stopping at its first solution; the last leg aims at the
real goal with the closed-form final approach. A leg that fails within its share of the time
(or of the step budget) is skipped: the next leg starts from the same pose. Every leg is an
ordinary :func:`.ompl_adapter.solve` on the certified controls, so the joined path is made of
certified, swept-checked motions; shortening and the certificate follow as for any planner.
Deterministic with a step budget (each leg ends at its first solution or its budget).
"""

from __future__ import annotations

import bisect
import dataclasses
import math
import random
import time

import numpy as np

from . import ompl_adapter as oa

SPACING = 2.5
"""Waypoints at most this many assembly sizes of lead length apart."""
TURN = math.radians(60)
"""... and wherever the lead's heading has turned this much since the last waypoint."""
LEG_TOL_POSITION, LEG_TOL_ANGLE = 0.75, math.pi
"""A leg ends within this many assembly sizes and this angle of its waypoint."""
LEG_SHARE = 3.0
"""A leg may use this many times its even share of the time (or steps) left."""
MAX_BACKTRACKS = 20
"""A leg whose start no motion leaves makes the previous leg run again (new seed), at most
this many times."""
LEG_TIME = 0.15
"""... or after this share of the strategy's time."""
LEG_STEPS = 40_000
"""A leg (not the last) stops after this many propagation steps (a fixed budget: legs repeat
exactly whatever the clock)."""
UNDERLYING = "sst"
"""The OMPL planner that runs each leg."""


def waypoints(chain: np.ndarray, size: float) -> list[tuple[float, float, float]]:
    """Poses picked along the lead ``chain`` (n, 3) (the module docstring), the start's cell
    and the goal's cell left out (the legs start at the real start and end at the real goal)."""
    out: list[tuple[float, float, float]] = []
    if chain is None or len(chain) < 3:
        return out
    th = np.unwrap(chain[:, 2])
    last, run = 0, 0.0
    for i in range(1, len(chain) - 1):
        run += float(np.hypot(*(chain[i, :2] - chain[i - 1, :2])))
        if run >= SPACING * size or abs(th[i] - th[last]) >= TURN:
            out.append((float(chain[i, 0]), float(chain[i, 1]), float(chain[i, 2])))
            last, run = i, 0.0
    # the last waypoint not too near the goal: the final leg needs room to turn in
    while out and math.hypot(out[-1][0] - chain[-1, 0], out[-1][1] - chain[-1, 1]) < size:
        out.pop()
    return out


def _boxed(base: oa.Problem, pose) -> bool:
    """No control of the box's ``u0`` grid moves the pose one step without collision."""
    for i in range(64):
        for u2 in (0.25, 0.75):
            tw = base.control((i + 0.5) / 64, 0.5, u2)
            if base.propagate(*pose, *tw, base.step)[3]:
                return False
    return True


def solve(base: oa.Problem, wps: list, size: float) -> oa.Solution:
    """The legs of the module docstring; ``base`` is the whole query (its start, goal,
    ``connect``, ``done``, ``time_limit``, ``max_propagations``, seed). Returns one
    :class:`~.ompl_adapter.Solution` for the joined path (``found`` when the last leg reached
    the goal)."""
    t0 = time.perf_counter()
    stack: list = []  # per leg taken: (segments, states) of that leg
    props, tries = 0, 0
    graph = [0, 0]
    last: oa.Solution | None = None
    targets = [*wps, None]
    k, backtracks = 0, 0
    while k < len(targets):
        wp = targets[k]
        final = wp is None
        cur = stack[-1][1][-1] if stack else tuple(base.start)
        left_t = base.time_limit - (time.perf_counter() - t0)
        if left_t <= 0:
            break
        left_s = None if base.max_propagations is None else base.max_propagations - props
        if left_s is not None and left_s <= 0:
            break
        share = min(1.0, LEG_SHARE / (len(targets) - k))
        prog = base.progress
        if prog is not None:
            offset = time.perf_counter() - t0

            def prog(elapsed, nsteps, found, _p=base.progress, _o=offset, _s=props, _f=final):
                _p(elapsed + _o, nsteps + _s, found and _f)
        leg = dataclasses.replace(
            base, planner=UNDERLYING, start=cur,
            time_limit=left_t if final or left_s is not None else
            min(left_t * share, LEG_TIME * base.time_limit),  # a step budget: steps decide
            max_propagations=left_s if final else
            min(LEG_STEPS, LEG_STEPS if left_s is None else max(1, int(left_s * share))),
            seed=None if base.seed is None else base.seed * 1009 + tries,
            progress=prog,
            **({} if final else dict(
                goal=wp, tol_position=LEG_TOL_POSITION * size, tol_angle=LEG_TOL_ANGLE,
                connect=None, connect_radius=0.0,
                done=lambda nsteps, elapsed, found: found)))
        if stack and not final and _boxed(base, cur):
            stack.pop()  # no motion leaves this pose: take the last leg again
            k -= 1
            continue
        tries += 1
        sol = oa.solve(leg)
        props += sol.propagations
        graph[0] += sol.graph_states or 0
        graph[1] += sol.graph_motions or 0
        last = sol
        if not sol.found:
            if stack and backtracks < MAX_BACKTRACKS:
                # the leg's start may be a bad pose (boxed in, turned away): take the last leg again
                stack.pop()
                backtracks += 1
                k = len(stack) if k == len(stack) + 1 else k - 1
                continue
            if final or (not stack and k > 0):  # give up this chain: start again, new seeds
                stack, k, backtracks = [], 0, 0
                continue
            k += 1
            continue  # skip this waypoint: the next leg starts from the same pose
        stack.append((sol.segments, sol.states))
        if final:
            segments = [sg for leg_segs, _ in stack for sg in leg_segs]
            states = [tuple(base.start)] + [st for _, sts in stack for st in sts[1:]]
            first = time.perf_counter() - t0 - sol.planning_time + (sol.first_solution_time
                                                                     or 0.0)
            return oa.Solution(
                found=True, status=sol.status, segments=tuple(segments),
                planning_time=time.perf_counter() - t0, first_solution_time=first,
                propagations=props, planner="lead", binding=sol.binding,
                closest=sol.closest, link=sol.link, states=tuple(states),
                first_solution_steps=None if sol.first_solution_steps is None
                else props - sol.propagations + sol.first_solution_steps,
                stopped_by=sol.stopped_by, graph_states=graph[0], graph_motions=graph[1])
        k += 1
    stopped = last.stopped_by if last is not None else "time"
    return oa.Solution(found=False, status=last.status if last else "TIMEOUT", segments=(),
                       planning_time=time.perf_counter() - t0, first_solution_time=None,
                       propagations=props, planner="lead", binding=oa.BINDING,
                       closest=last.closest if last else math.inf,
                       stopped_by=stopped if stopped in ("time", "budget") else "time",
                       graph_states=graph[0], graph_motions=graph[1])


BIAS = 0.6
"""Share of the state samples drawn along the lead (the rest uniform over the floor)."""
AHEAD, BEHIND = 3.0, 1.0
"""Lead samples come from the stretch this many assembly sizes ahead of / behind the
frontier (the farthest lead point a tree state has come near)."""
SPREAD_XY, SPREAD_TH = 0.5, math.radians(30)
"""Standard deviations of a lead sample about its lead pose (assembly sizes; radians)."""


def biased(base: oa.Problem, chain: np.ndarray, size: float, cell: float) -> oa.Problem:
    """``base`` with a state sampler biased to the lead (Syclop's idea in one SST tree): a
    share ``BIAS`` of the samples lies about the lead poses just ahead of the frontier, the
    farthest lead point near which a propagated state has landed (tracked in the propagation);
    the rest uniform, so every state stays reachable by sampling. Deterministic: the samples
    come from a generator seeded by the problem's seed."""
    n = len(chain)
    steps_len = np.r_[0.0, np.cumsum(np.hypot(*np.diff(chain[:, :2], axis=0).T))]
    lo = np.asarray(base.bounds[0], float)
    hi = np.asarray(base.bounds[1], float)
    shape = np.maximum(1, np.ceil((hi - lo) / cell).astype(int) + 1)
    near = -np.ones(tuple(shape), np.int64)  # floor cell -> the farthest lead index near it
    reach = int(math.ceil(0.75 * size / cell))
    for i, (x, y, _) in enumerate(chain):
        ci, cj = int((x - lo[0]) // cell), int((y - lo[1]) // cell)
        sl = (slice(max(0, ci - reach), ci + reach + 1), slice(max(0, cj - reach), cj + reach + 1))
        near[sl] = np.maximum(near[sl], i)
    frontier = [0]
    rng = random.Random(0 if base.seed is None else int(base.seed) * 7 + 3)  # plain floats:
    # this runs once per OMPL iteration, where numpy's scalar calls would cost more than a step
    prop = base.propagate
    near_l = near.tolist()
    cum = steps_len.tolist()
    pts = chain.tolist()
    (x_lo, y_lo), (x_hi, y_hi) = lo.tolist(), hi.tolist()
    nx_, ny_ = int(shape[0]), int(shape[1])
    sd_xy = SPREAD_XY * size

    def propagate(x, y, th, vx, vy, w, t):
        out = prop(x, y, th, vx, vy, w, t)
        if out[3]:
            ci, cj = int((out[0] - x_lo) // cell), int((out[1] - y_lo) // cell)
            if 0 <= ci < nx_ and 0 <= cj < ny_:
                k = near_l[ci][cj]
                if k > frontier[0]:
                    frontier[0] = k
        return out

    def sample():
        if rng.random() >= BIAS:
            return (rng.uniform(x_lo, x_hi), rng.uniform(y_lo, y_hi),
                    rng.uniform(-math.pi, math.pi))
        f = cum[frontier[0]]
        a = bisect.bisect_left(cum, f - BEHIND * size)
        b = bisect.bisect_right(cum, f + AHEAD * size)
        x, y, th = pts[rng.randrange(a, max(a + 1, min(n, b)))]
        x = min(x_hi, max(x_lo, x + rng.gauss(0.0, sd_xy)))
        y = min(y_hi, max(y_lo, y + rng.gauss(0.0, sd_xy)))
        th = (th + rng.gauss(0.0, SPREAD_TH) + math.pi) % (2 * math.pi) - math.pi
        return x, y, th

    return dataclasses.replace(base, propagate=propagate, sampler=sample)
