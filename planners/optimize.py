"""Shortening a found path with exact steering (issue 8): the objective is its duration.

A path is a chain of waypoint poses ``W[0] = start, ..., W[n]`` (``W[n]`` inside the goal
region) joined by links, each a word of certified twists
(:class:`stable_transport.planners.steering.Steering`)
or one of the search's own segments. Its duration, the objective, is the sum of the links'
durations (the terminal approach included). Moves, chosen at random and accepted only when the
duration drops:

- **shortcut**: steer from ``W[i]`` to ``W[j]`` for any ``i < j - 1`` (between any two path
  states, not only towards the goal), replacing the links between them;
- **perturb**: move one waypoint by a random amount (scale log-uniform between
  ``PERTURB_MIN`` and ``PERTURB_MAX`` assembly sizes; headings proportionally) and re-steer both
  of its links;
- **end**: move the last waypoint within half the goal tolerances and re-steer its link;
- **split**: put a new waypoint where one segment of a link meets the next (no change in the
  path; it gives later moves more freedom).

Before the random moves, :func:`into_goal` tries one certified twist from every waypoint into
the goal *region* (:meth:`stable_transport.planners.steering.Steering.into`) and keeps the
largest saving: a short manoeuvre that the search made long (the heading turned the long way
round, because no word reaches the exact goal pose) becomes one arc.

Every link is collision-checked segment by segment with the planner's swept check while it is
built, and every twist comes from the certified control set, so the shortened path keeps the
certificate (re-checked by :func:`stable_transport.planners.certificate.certify` and the
final collision re-check).
Loops vanish: a full turn is never faster than the shortcut around it when that is free.
With ``max_turn`` a move after which the path's heading spans ``max_turn`` or more is undone
(``planning.loops: avoid``: no full turn even where one would be faster).
The work is counted in moves: ``stop(moves)`` is asked before each move, so a move budget gives
the same path on any machine (the random moves come from ``numpy.random.default_rng(seed)``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .kinematics import se2_exp, wrap_angle

PERTURB_MIN, PERTURB_MAX = 0.02, 2.0
"""Waypoint perturbation scale range, in assembly sizes."""
MOVE_WEIGHTS = {"shortcut": 0.35, "perturb": 0.45, "end": 0.1, "split": 0.1}
MAX_WAYPOINTS = 40
FULL_TURN = 2 * math.pi - math.radians(1)
"""A heading range this large is a full turn (a 1 degree allowance: a path that comes back to
its heading after one turn is a loop)."""


def link_time(link) -> float:
    return float(sum(t for _, t in link))


def end_pose(pose, link) -> np.ndarray:
    p = np.asarray(pose, float)
    for tw, t in link:
        p = se2_exp(p, tw, t)[0]
    return p


class Path:
    """Waypoints and links (module docstring)."""

    def __init__(self, waypoints, links):
        self.w = [np.asarray(p, float) for p in waypoints]
        self.links = [tuple(lk) for lk in links]
        self.cost = [link_time(lk) for lk in self.links]

    @property
    def duration(self) -> float:
        return float(sum(self.cost))

    @property
    def n_segments(self) -> int:
        return sum(len(lk) for lk in self.links)

    def segments(self) -> list:
        return [seg for lk in self.links for seg in lk]


INTO_CHECKS = 4
"""Candidate twists :func:`into_goal` collision-checks per waypoint (the fastest ones)."""


def into_goal(path: Path, steering, *, goal, tol_position: float, tol_angle: float,
              max_turn: float | None = None, stop: Callable[[], bool] | None = None) -> bool:
    """Replace the path's tail after waypoint ``i`` by one certified twist into the goal region
    (:meth:`.steering.Steering.into`, its ``INTO_CHECKS`` fastest candidates) for the ``i``
    that saves most; True when the path changed. With ``max_turn`` a tail whose path would
    span ``max_turn`` of heading is not taken; ``stop()`` is asked before each waypoint (the
    last waypoints first: the savings are near the goal)."""
    n = len(path.links)
    rest = np.cumsum(path.cost[::-1])[::-1]  # duration from waypoint i to the end
    found = []
    for i in range(n - 1, -1, -1):
        if stop is not None and stop():
            break
        lk = steering.into(path.w[i], goal, tol_position, tol_angle, max_time=rest[i] - 1e-9,
                           max_checks=INTO_CHECKS)
        if lk is not None:
            found.append((float(rest[i]) - link_time(lk), i, lk))
    for _saving, i, lk in sorted(found, key=lambda f: (-f[0], f[1])):
        links = [*path.links[:i], lk]
        if max_turn is not None and heading_span(path.w[0][2], links) >= max_turn:
            continue
        path.w[i + 1:] = [end_pose(path.w[i], lk)]
        path.links[i:] = [lk]
        path.cost[i:] = [link_time(lk)]
        return True
    return False


TRIM_SHRINK = 0.999
""":func:`trim_tail` ends the path this far inside the goal tolerances (as ``into_goal``'s end
poses: a written trajectory's rounding stays inside)."""


def trim_tail(path: Path, *, goal, tol_position: float, tol_angle: float,
              grid: float) -> float:
    """Cut ``path`` in place at the first time on the steering ``grid`` (within each segment,
    from its start) when the pose is inside the goal region (``TRIM_SHRINK`` of the
    tolerances): all motion after it only costs time, and a prefix of a free, certified path
    is free and certified. Returns the time saved (0 when the path enters the region only at
    its end, or would be left with no motion)."""
    goal = np.asarray(goal, float)
    tp, ta = tol_position * TRIM_SHRINK, tol_angle * TRIM_SHRINK
    for i, lk in enumerate(path.links):
        pose = path.w[i]
        for s, (tw, t) in enumerate(lk):
            if math.hypot(pose[0] - goal[0], pose[1] - goal[1]) - math.hypot(tw[0], tw[1]) * t \
                    > tp:  # the origin moves at |(vx, vy)|: this segment stays out of reach
                pose = end_pose(pose, ((tw, t),))
                continue
            n = max(1, int(math.ceil(t / grid - 1e-6)))
            times = np.minimum(np.arange(n + 1) * grid, t)
            poses = se2_exp(pose, tw, times)
            ep = np.hypot(poses[:, 0] - goal[0], poses[:, 1] - goal[1])
            ea = np.abs(wrap_angle(poses[:, 2] - goal[2]))
            inside = np.flatnonzero((ep <= tp) & (ea <= ta))
            if len(inside):
                k = int(inside[0])
                if i == len(path.links) - 1 and s == len(lk) - 1 and k == n:
                    return 0.0  # first inside at the very end
                head = lk[:s] + (((tw, float(times[k])),) if k > 0 else ())
                if i == 0 and not head:
                    return 0.0  # the start is inside: leave the path to the caller
                before = path.duration
                if head:
                    path.links[i:] = [head]
                    path.cost[i:] = [link_time(head)]
                    path.w[i + 1:] = [end_pose(path.w[i], head)]
                else:  # waypoint i itself is inside
                    path.links[i:] = []
                    path.cost[i:] = []
                    path.w[i + 1:] = []
                return before - path.duration
            pose = poses[-1]
    return 0.0


def shorten(path: Path, steering, *, goal, tol_position: float, tol_angle: float,
            size: float, rng: np.random.Generator, stop: Callable[[int], bool],
            pose_free: Callable, on_improve: Callable | None = None,
            max_turn: float | None = None) -> tuple[Path, int]:
    """Shorten ``path`` in place until ``stop(moves)``; returns it and the number of moves.
    ``max_turn``: undo every move after which :func:`heading_range` is at least this."""
    goal = np.asarray(goal, float)
    names = list(MOVE_WEIGHTS)
    probs = np.array([MOVE_WEIGHTS[k] for k in names])
    probs = probs / probs.sum()
    moves = 0
    ang_per_len = 1.0 / size  # radians of heading perturbation per unit of position
    if not stop(moves):  # the goal region in one twist, from the waypoint that saves most
        moves += 1
        before = path.duration
        changed = into_goal(path, steering, goal=goal, tol_position=tol_position,
                            tol_angle=tol_angle, max_turn=max_turn,
                            stop=lambda: stop(moves))
        if changed and on_improve is not None and path.duration < before - 1e-12:
            on_improve(path.duration)
    while not stop(moves):
        moves += 1
        n = len(path.links)
        kind = names[int(rng.choice(len(names), p=probs))]
        before = path.duration
        if max_turn is not None:
            kept = (path.w[:], path.links[:], path.cost[:])
        if kind == "shortcut" and n >= 2:
            i = int(rng.integers(0, n - 1))
            j = int(rng.integers(i + 2, n + 1))
            old = sum(path.cost[i:j])
            lk = steering.steer(path.w[i], path.w[j], max_time=old - 1e-9)
            if lk is not None:
                path.w[i + 1:j] = []
                path.links[i:j] = [lk]
                path.cost[i:j] = [link_time(lk)]
        elif kind == "perturb" and n >= 2:
            k = int(rng.integers(1, n))
            scale = size * math.exp(rng.uniform(math.log(PERTURB_MIN), math.log(PERTURB_MAX)))
            d = rng.normal(0.0, 1.0, 3) * np.array([scale, scale, scale * ang_per_len])
            p = path.w[k] + d
            if not pose_free(*p):
                continue
            old = path.cost[k - 1] + path.cost[k]
            a = steering.steer(path.w[k - 1], p, max_time=old - 1e-9)
            if a is None:
                continue
            b = steering.steer(p, path.w[k + 1], max_time=old - link_time(a) - 1e-9)
            if b is None:
                continue
            path.w[k] = end_pose(path.w[k - 1], a)
            path.links[k - 1:k + 1] = [a, b]
            path.cost[k - 1:k + 1] = [link_time(a), link_time(b)]
        elif kind == "end":
            d = rng.uniform(-0.5, 0.5, 3) * np.array([tol_position / math.sqrt(2),
                                                       tol_position / math.sqrt(2), tol_angle])
            p = goal + d
            if not pose_free(*p):
                continue
            lk = steering.steer(path.w[n - 1], p, max_time=path.cost[n - 1] - 1e-9)
            if lk is not None:
                path.w[n] = end_pose(path.w[n - 1], lk)
                path.links[n - 1] = lk
                path.cost[n - 1] = link_time(lk)
        elif kind == "split" and len(path.w) < MAX_WAYPOINTS:
            k = int(rng.integers(0, n))
            lk = path.links[k]
            if len(lk) < 2:
                continue
            m = int(rng.integers(1, len(lk)))
            mid = end_pose(path.w[k], lk[:m])
            path.w.insert(k + 1, mid)
            path.links[k:k + 1] = [lk[:m], lk[m:]]
            path.cost[k:k + 1] = [link_time(lk[:m]), link_time(lk[m:])]
        if max_turn is not None and heading_range(path) >= max_turn:
            path.w[:], path.links[:], path.cost[:] = kept
        if on_improve is not None and path.duration < before - 1e-12:
            on_improve(path.duration)
    return path, moves


def _unwrapped_headings(path: Path) -> np.ndarray:
    """The frame's unwrapped heading at each waypoint (start heading plus the integral of
    the turning rate along the links)."""
    th = [float(path.w[0][2])]
    for lk in path.links:
        th.append(th[-1] + sum(float(tw[2]) * t for tw, t in lk))
    return np.array(th)


def _link_ranges(path: Path) -> list:
    """``(lowest, highest)`` unwrapped heading within each link (a link may turn a full turn;
    the heading is linear in time along each twist, so its extremes lie at the joints)."""
    th = _unwrapped_headings(path)
    out = []
    for i, lk in enumerate(path.links):
        a = float(th[i])
        vals = [a]
        for tw, t in lk:
            a += float(tw[2]) * t
            vals.append(a)
        out.append((min(vals), max(vals)))
    return out


def heading_span(theta0: float, links) -> float:
    """The range of the frame's unwrapped heading from ``theta0`` along ``links`` (radians;
    linear in time along each twist, so its extremes lie at the joints)."""
    a = lo = hi = float(theta0)
    for lk in links:
        for tw, t in lk:
            a += float(tw[2]) * t
            lo, hi = min(lo, a), max(hi, a)
    return hi - lo


def heading_range(path: Path) -> float:
    """:func:`heading_span` of the whole path: a full turn when it reaches ``FULL_TURN``."""
    return heading_span(path.w[0][2], path.links)


def cut_loops(path: Path, steering, *, max_checks: int = 400,
              stop: Callable[[], bool] | None = None) -> int:
    """Remove full turns the path does not need (issue 22): for waypoints ``i < j`` between
    which the unwrapped heading spans a full turn or more (inside the links too), steer
    ``W[i] -> W[j]`` directly (the steering's words turn by the wrapped angle) and keep the
    word when it is free and not longer. Deterministic (no random moves); returns the number
    of loops cut. The shortest spans are tried first; ``stop()`` (the clock) ends the pass."""
    cut = 0
    checks = 0
    while checks < max_checks:
        n = len(path.links)
        lo_hi = _link_ranges(path)
        pairs = []
        for i in range(n):
            lo, hi = lo_hi[i]
            for j in range(i + 1, n + 1):
                if j > i + 1:
                    lo, hi = min(lo, lo_hi[j - 1][0]), max(hi, lo_hi[j - 1][1])
                if hi - lo >= 2 * math.pi - 1e-9:
                    pairs.append((j - i, i, j))
        if not pairs:
            return cut
        done = False
        for _, i, j in sorted(pairs):
            if stop is not None and stop():
                return cut
            checks += 1
            old = sum(path.cost[i:j])
            lk = steering.steer(path.w[i], path.w[j], max_time=old + 1e-9)
            if lk is not None:
                path.w[i + 1:j] = []
                path.links[i:j] = [lk]
                path.cost[i:j] = [link_time(lk)]
                cut += 1
                done = True
                break
            if checks >= max_checks:
                break
        if not done:
            return cut
    return cut
