"""Planned versus executed (issue 19): the executed poses of a replayed plan as trajectory CSVs.

``simulate --trajectory PLAN.csv --out DIR`` writes ``executed_pusher.csv`` (the pusher, i.e.
the assembly frame, as it moved) and ``executed_part<i>.csv`` for every part i (the part's
pose: the pose its assembly frame would have if the part sat at its nominal place, so a part
that stays assembled follows the plan and its drift is the difference). They are trajectory
CSVs (:mod:`stable_transport.trajectory`, one reader, with the assembly hash and length unit),
so ``stable-transport export --format tum|ros2-bag`` turns them into the files evo and ROS read,
and ``evo_ape tum planned.tum executed_part0.tum`` compares plan and execution.

* Times are the *plan's* times: the replay is slowed to the simulator's push speed and starts
  with a smooth ramp (:func:`.motion.trajectory_motion`); ``Motion.clock`` maps push time to
  the plan time the pusher had reached. The rows are the plan's rows (those the replay
  reached): the pusher at the plan's pose, each part at that pose composed with its recorded
  pose in the pusher frame (interpolated between samples), so evo associates them exactly.
* Row k holds the body twist that moves the recorded pose k to pose k+1 in the time between
  them (the SE(2) logarithm), so the reader's check that poses follow from twists holds; the
  label and margin are the classifier's verdict on that executed twist (``export`` re-checks
  that every row is P: a part that slid off the plan's motion is refused there, on purpose).
"""

from __future__ import annotations

import numpy as np

from .. import se2
from ..trajectory import Trajectory


def se2_log(delta: np.ndarray) -> np.ndarray:
    """Body twists (..., 3) with ``se2.exp(xi, 1) == delta`` (angles in (-pi, pi])."""
    d = np.asarray(delta, dtype=float)
    a = se2.wrap(d[..., 2])
    s = np.sinc(a / np.pi)
    c = np.sin(a / 2) * np.sinc(a / (2 * np.pi))
    det = s * s + c * c
    vx = (s * d[..., 0] + c * d[..., 1]) / det
    vy = (-c * d[..., 0] + s * d[..., 1]) / det
    return np.stack([vx, vy, a], axis=-1)


def executed_trajectory(times: np.ndarray, poses: np.ndarray, assembly) -> Trajectory:
    """A :class:`Trajectory` through ``poses`` (K, 3) at increasing ``times`` (K,): one segment
    per interval, twist = log(pose_k^-1 pose_k+1) / dt, labelled by the classifier."""
    from ..labels import classify, margin

    t = np.asarray(times, dtype=float)
    p = np.asarray(poses, dtype=float)
    dt = np.diff(t)
    twists = se2_log(se2.relative(p[:-1], p[1:])) / dt[:, None]
    moving = np.any(twists != 0, axis=1)
    labels = np.full(len(twists), "U", dtype="<U1")
    margins = np.full(len(twists), np.nan)
    if moving.any():
        labels[moving] = classify(assembly, twists[moving])
        margins[moving] = margin(assembly, twists[moving])
    return Trajectory(start=p[0], twists=twists, durations=dt, labels=labels, margins=margins,
                      dt=float(dt.max()) * 2)


def executed_files(result, motion, assembly, plan_times=None, plan_poses=None
                   ) -> dict[str, Trajectory]:
    """``{file name: Trajectory}``: the pusher's and every part's executed trajectory in the
    plan's time (module docstring). ``result`` in scenario units.

    Given the plan's rows (``plan_times`` (K,), ``plan_poses`` (K, 3)), the rows are at the
    plan's own times (those the replay reached): the pusher at the plan's pose (it is moved
    kinematically along the plan), each part at that pose composed with its pose in the pusher
    frame, interpolated linearly between the recorded samples (it changes only as the part
    drifts). So evo associates planned and executed rows exactly, by time. Without them, the
    recorded samples, stamped with the plan time they reached."""
    if motion.clock is None:
        raise ValueError("executed trajectories need a planned trajectory's motion")
    s = motion.clock(np.asarray(result.times, dtype=float))
    keep = np.concatenate([[True], np.diff(s) > 1e-9 * max(1.0, float(np.abs(s).max()))])
    s = s[keep]
    if plan_times is None:
        t0 = s[0]
        pusher = result.pusher[keep]
        parts = result.parts[keep]
        times = s
    else:
        pt = np.asarray(plan_times, dtype=float)
        sel = pt <= s[-1] * (1 + 1e-12) + 1e-12
        times, pusher = pt[sel], np.asarray(plan_poses, dtype=float)[sel]
        t0 = times[0]
        rel = result.relative[keep].copy()
        rel[..., 2] = np.unwrap(rel[..., 2], axis=0)
        n = assembly.n_parts
        r = np.stack([np.stack([np.interp(times, s, rel[:, i, c]) for c in range(3)], axis=-1)
                      for i in range(n)], axis=1)  # (K, n, 3)
        parts = se2.compose(pusher[:, None, :], r)
    times = times - t0
    out = {"executed_pusher.csv": executed_trajectory(times, pusher, assembly)}
    for i in range(assembly.n_parts):
        out[f"executed_part{i}.csv"] = executed_trajectory(times, parts[:, i], assembly)
    return out


def executed_names(n_parts: int) -> tuple[str, ...]:
    """The file names :func:`executed_files` writes for an assembly of ``n_parts``."""
    return ("executed_pusher.csv", *(f"executed_part{i}.csv" for i in range(n_parts)))


__all__ = ["executed_files", "executed_names", "executed_trajectory", "se2_log"]
