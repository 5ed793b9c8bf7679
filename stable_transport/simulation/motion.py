"""The pusher's motion: pose at push time t = pose0 o exp(s(t) xi) (closed-form SE(2)
exponential, :mod:`stable_transport.se2`) with a smooth start ramp in the progress s(t),
sampled in one batch for all steps; a planned trajectory is followed segment by segment.

Work is limited: a motion longer than ``SimConfig.max_time`` (600 s of simulated time) raises
:class:`~stable_transport.errors.ScenarioError` with the reason, it is never truncated silently.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .. import se2
from ..errors import ScenarioError, UsageError
from .build import SimModel, _fmt


def max_point_speed(twists: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Largest speed |(vx - w py, vy + w px)| of ``points`` (k,2) under twists (N,3) -> (N,)."""
    tw = np.atleast_2d(np.asarray(twists, dtype=float))
    vx = tw[:, None, 0] - tw[:, None, 2] * points[None, :, 1]
    vy = tw[:, None, 1] + tw[:, None, 2] * points[None, :, 0]
    return np.hypot(vx, vy).max(axis=1)


def check_duration(duration: float, limit: float, argument: str = "--duration") -> None:
    """Refuse a non-positive, non-finite or too long push duration (a bad argument)."""
    if not (np.isfinite(duration) and duration > 0):
        raise UsageError(f"must be a positive number of seconds, got {duration:g}",
                         argument=argument)
    if duration > limit:
        raise UsageError(f"{duration:g} s is more than the {limit:g} s of simulated time "
                         "one run may take", argument=argument)


def _ramp_progress(t: np.ndarray, ramp: float) -> tuple[np.ndarray, np.ndarray]:
    """Progress s(t) and rate ds/dt for a smoothstep start of length ``ramp`` (batched)."""
    t = np.maximum(np.asarray(t, dtype=float), 0.0)
    if ramp <= 0:
        return t, np.where(t > 0, 1.0, 0.0)
    u = np.minimum(t / ramp, 1.0)
    s = np.where(t < ramp, ramp * (u**3 - u**4 / 2), t - ramp / 2)
    return s, 3 * u * u - 2 * u**3


def _world_velocity(poses: np.ndarray, twists: np.ndarray, rate: np.ndarray) -> np.ndarray:
    """Joint velocities (x', y', theta') of poses (K,3) moving along body twists (K,3)."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    vx, vy, w = twists[:, 0], twists[:, 1], twists[:, 2]
    return rate[:, None] * np.stack([c * vx - s * vy, s * vx + c * vy, w], axis=-1)


@dataclass(frozen=True)
class Motion:
    """The pusher's motion in SI units.

    ``sample(t)`` maps push times (K,) to the pusher poses (K,3) and joint velocities (K,3);
    ``duration`` is the push time (s) after settling.
    """

    sample: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] = field(repr=False)
    duration: float
    pose0: np.ndarray
    description: str
    clock: Callable[[np.ndarray], np.ndarray] | None = field(default=None, repr=False)
    """Planned trajectories: push times (K,) to the plan's own times (the replay is slowed
    and ramped), so executed poses can be stamped and compared with the plan."""


def twist_motion(sm: SimModel, twist, *, duration: float | None = None,
                 pose0=(0.0, 0.0, 0.0)) -> Motion:
    """Push along a body twist (scenario units; only its direction matters).

    pose(t) = pose0 o exp(s(t) xi). The twist is scaled so the fastest assembly vertex moves at
    ``speed_ratio`` sizes/s; the default duration lets that vertex travel ``travel_ratio`` sizes.
    ``pose0`` in scenario units.
    """
    xi = np.array(twist, dtype=float).reshape(3)
    xi[:2] *= sm.length_scale
    pts = np.vstack(sm.polygons_si)
    vmax = float(max_point_speed(xi, pts)[0])
    if not vmax > 0:
        raise ScenarioError("the twist must not be zero", key="twist")
    cfg = sm.config
    speed = cfg.speed_ratio * sm.size
    xi = xi * (speed / vmax)
    if duration is None:
        duration = cfg.travel_ratio * sm.size / speed + cfg.ramp_time / 2
    check_duration(float(duration), cfg.max_time)
    p0 = np.array(pose0, dtype=float)
    p0[:2] *= sm.length_scale

    def sample(t: np.ndarray):
        s, rate = _ramp_progress(t, cfg.ramp_time)
        poses = se2.compose(p0, se2.exp(xi, s))
        return poses, _world_velocity(poses, np.broadcast_to(xi, poses.shape), rate)

    return Motion(sample=sample, duration=float(duration), pose0=p0,
                  description=f"twist {_fmt(np.array(twist, dtype=float))}")


def trajectory_motion(sm: SimModel, times, poses, twists, *, duration: float | None = None
                      ) -> Motion:
    """Follow a planned trajectory: rows (t_k, pose_k, body twist xi_k held until t_{k+1}).

    Within a segment, pose(t) = pose_k o exp((t - t_k) xi_k); after the last row the pusher
    stops. Time is slowed down (never sped up) so that the fastest assembly point moves at most
    ``speed_ratio`` sizes/s; ``duration`` (s) cuts the push short. Inputs in scenario units
    (angles in radians).
    """
    t = np.asarray(times, dtype=float)
    if len(t) < 2:
        raise ScenarioError("a trajectory needs at least two rows", key="trajectory")
    P = np.array(poses, dtype=float).reshape(-1, 3)
    X = np.array(twists, dtype=float).reshape(-1, 3)
    P[:, :2] *= sm.length_scale
    X[:, :2] *= sm.length_scale
    pts = np.vstack(sm.polygons_si)
    vmax = float(max_point_speed(X[:-1], pts).max()) if len(X) > 1 else 0.0
    speed = sm.config.speed_ratio * sm.size
    slow = min(1.0, speed / vmax) if vmax > 0 else 1.0
    ramp = sm.config.ramp_time
    total = (t[-1] - t[0]) / slow + ramp / 2
    if duration is not None:
        check_duration(float(duration), sm.config.max_time)
        total = min(total, float(duration))
    if not total <= sm.config.max_time:
        raise ScenarioError(
            f"replaying it takes {total:.4g} s of simulated time (its {t[-1] - t[0]:.4g} s, "
            f"slowed x{1 / slow:.3g} to {sm.config.speed_ratio:g} assembly sizes/s); the "
            f"limit is {sm.config.max_time:g} s: pass --duration to replay a part of it",
            key="trajectory")

    def sample(tt: np.ndarray):
        s, rate = _ramp_progress(tt, ramp)
        s = t[0] + s * slow
        k = np.clip(np.searchsorted(t, s, side="right") - 1, 0, len(t) - 1)
        done = s >= t[-1]
        dt = np.where(done, 0.0, s - t[k])
        out = se2.compose(P[k], se2.exp(X[k], dt))
        vel = _world_velocity(out, X[k], np.where(done, 0.0, rate * slow))
        return out, vel

    def clock(tt: np.ndarray) -> np.ndarray:
        return np.minimum(t[0] + _ramp_progress(tt, ramp)[0] * slow, t[-1])

    return Motion(sample=sample, duration=float(total), pose0=P[0].copy(),
                  description=f"trajectory of {len(t)} rows (time x{1 / slow:.3g})",
                  clock=clock)


