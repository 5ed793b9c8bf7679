"""Stepping: settle the parts against the still pusher, push along a motion, record poses.

Each step the pusher's joints are set to the motion's pose and velocity at the start of the
step, the ``coulomb`` floor's support-friction coefficients are set from the parts' velocities
(support.py), and MuJoCo steps once. Poses are recorded every ``record_dt`` in the world and in
the pusher frame; the run stops early once a drift exceeds ``stop_factor`` x its threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .. import se2
from ..model import PUSHER
from .build import SimModel
from .motion import Motion


@dataclass(frozen=True)
class SimResult:
    """Recorded run, in scenario units (angles in radians). ``times`` start at the push."""

    times: np.ndarray
    pusher: np.ndarray
    """(T, 3) pusher (assembly frame) pose in the world."""
    parts: np.ndarray
    """(T, n, 3) part poses in the world (identity = as placed in the assembly frame)."""
    relative: np.ndarray
    """(T, n, 3) part poses in the pusher frame (identity at the nominal assembly)."""
    touching_pusher: np.ndarray
    """(T, n) bool: the part touches the pusher."""
    max_penetration: float
    """Deepest contact penetration seen (scenario length units)."""
    settle_shift: float
    """Largest vertex displacement during settling (scenario units)."""
    steps: int
    stopped_early: bool
    part_names: tuple[str, ...]
    size: float
    """Assembly size (scenario units)."""
    description: str


def _part_poses(d: mujoco.MjData, sm: SimModel) -> np.ndarray:
    a = sm.part_qpos
    return np.stack([d.qpos[a], d.qpos[a + 1], d.qpos[a + 2]], axis=-1)


def _part_vels(d: mujoco.MjData, sm: SimModel) -> np.ndarray:
    a = sm.part_dof
    return np.stack([d.qvel[a], d.qvel[a + 1], d.qvel[a + 2]], axis=-1)


def _set_support(d: mujoco.MjData, sm: SimModel) -> None:
    """The step's linearised smooth Coulomb support friction (support.py): the two damping
    actuators of every support point (gear along the slip direction and across it, in the body
    frame) and the constant part as joint forces."""
    fr = sm.friction
    if fr is None:
        return
    poses, vels = _part_poses(d, sm), _part_vels(d, sm)
    c_par, c_perp, u, f0 = fr.linearized(poses, vels)
    m = sm.model
    m.actuator_gear[0::2, 0] = u[:, 0]
    m.actuator_gear[0::2, 1] = u[:, 1]
    m.actuator_gear[1::2, 0] = -u[:, 1]
    m.actuator_gear[1::2, 1] = u[:, 0]
    d.ctrl[0::2] = c_par
    d.ctrl[1::2] = c_perp
    q = fr.joint_forces(poses, f0, sm.assembly.n_parts)
    for i, a in enumerate(sm.part_dof):
        d.qfrc_applied[a:a + 3] = q[i]


def _set_pusher(d: mujoco.MjData, sm: SimModel, pose: np.ndarray, vel: np.ndarray) -> None:
    d.qpos[sm.pusher_qpos] = pose
    d.qvel[sm.pusher_dof] = vel


def _vertex_shift(polys: tuple[np.ndarray, ...], rel: np.ndarray, rel0: np.ndarray
                  ) -> np.ndarray:
    """Largest displacement of each part's vertices between relative poses rel0 -> rel, (..., n)."""
    out = []
    for i, poly in enumerate(polys):
        a = se2.apply(rel0[..., i, :], poly)
        b = se2.apply(rel[..., i, :], poly)
        out.append(np.linalg.norm(b - a, axis=-1).max(axis=-1))
    return np.stack(out, axis=-1)


def drifted(sm: SimModel, pusher_pose: np.ndarray, parts: np.ndarray, rel0: np.ndarray
            ) -> bool:
    """The early stop: some part's pose in the pusher frame has moved from its settled ``rel0``
    by more than ``stop_factor`` times a drift threshold (vertex shift or angle)."""
    cfg = sm.config
    if cfg.stop_factor <= 0:
        return False
    rel = se2.relative(pusher_pose[None, :], parts)
    shift = _vertex_shift(sm.polygons_si, rel[None], rel0[None])[0]
    ang = np.abs(se2.wrap(rel[:, 2] - rel0[:, 2]))
    return bool(shift.max() > cfg.stop_factor * cfg.drift_ratio * sm.size
                or ang.max() > cfg.stop_factor * math.radians(cfg.drift_angle_deg))


def recorded(sm: SimModel, motion: Motion, times, pusher, parts, touching, *, penetration: float,
             settle_shift: float, steps: int, stopped: bool) -> SimResult:
    """The :class:`SimResult` of a run recorded in SI units (any engine), in scenario units."""
    ls = sm.length_scale
    pusher, parts = np.array(pusher), np.array(parts)
    rel = se2.relative(pusher[:, None, :], parts)

    def to_units(poses: np.ndarray) -> np.ndarray:
        out = poses.copy()
        out[..., :2] /= ls
        return out

    return SimResult(times=np.array(times), pusher=to_units(pusher), parts=to_units(parts),
                     relative=to_units(rel), touching_pusher=np.array(touching),
                     max_penetration=penetration / ls, settle_shift=settle_shift / ls,
                     steps=steps, stopped_early=stopped,
                     part_names=tuple(p.name for p in sm.assembly.parts), size=sm.size / ls,
                     description=motion.description)


def start_poses(sm: SimModel, p0: np.ndarray, start: np.ndarray | None) -> np.ndarray:
    """(n, 3) world poses (SI) of the parts at the start: the nominal placement (the pusher's
    pose ``p0``), or ``start`` (n, 3), each part's pose in the assembly frame in scenario
    units (identity = nominal), composed with ``p0``."""
    n = sm.assembly.n_parts
    if start is None:
        return np.tile(p0, (n, 1))
    q = np.array(start, dtype=float).reshape(n, 3)
    q[:, :2] *= sm.length_scale
    return se2.compose(p0, q)


def simulate(sm: SimModel, motion: Motion, start: np.ndarray | None = None) -> SimResult:
    """Settle, then push along ``motion``; record poses every ``record_dt``. ``start``: the
    parts' initial poses in the assembly frame (scenario units; default nominal)."""
    cfg, m = sm.config, sm.model
    d = mujoco.MjData(m)
    p0 = motion.pose0
    for a, q in zip(sm.part_qpos, start_poses(sm, p0, start), strict=True):
        d.qpos[a:a + 3] = q  # the body sits at z = h/2 already; its foot's z joint at 0
    _set_pusher(d, sm, p0, np.zeros(3))
    mujoco.mj_forward(m, d)
    n = sm.assembly.n_parts
    start = _part_poses(d, sm)
    pen = 0.0

    def penetration() -> float:
        if d.ncon == 0:
            return 0.0
        dist = d.contact.dist[: d.ncon] - d.contact.includemargin[: d.ncon]
        return float(max(0.0, -dist.min()))

    for _ in range(int(round(cfg.settle_time / cfg.timestep))):
        _set_pusher(d, sm, p0, np.zeros(3))
        _set_support(d, sm)
        mujoco.mj_step(m, d)
    settled = _part_poses(d, sm)
    settle_shift = float(_vertex_shift(sm.polygons_si, settled, start).max())
    rel0 = se2.relative(p0, settled)
    every = max(1, int(round(cfg.record_dt / cfg.timestep)))
    n_steps = int(math.ceil(motion.duration / cfg.timestep))
    rec_t, rec_pusher, rec_parts, rec_touch = [], [], [], []
    owner = sm.geom_owner
    touch_tol = 0.25 * cfg.drift_ratio * sm.size

    def record(t: float, pusher_pose: np.ndarray):
        rec_t.append(t)
        rec_pusher.append(pusher_pose.copy())
        rec_parts.append(_part_poses(d, sm))
        touch = np.zeros(n, dtype=bool)
        if d.ncon:
            g1, g2 = d.contact.geom1[: d.ncon], d.contact.geom2[: d.ncon]
            near = d.contact.dist[: d.ncon] - d.contact.includemargin[: d.ncon] < touch_tol
            o1, o2 = owner[g1], owner[g2]
            for a, b in ((o1, o2), (o2, o1)):
                hit = near & (a == PUSHER) & (b >= 0)
                touch[b[hit]] = True
        rec_touch.append(touch)

    record(0.0, p0)
    stopped = False
    step = 0
    dt = cfg.timestep
    # pusher state held during step k: the motion at the start of the step
    poses, vels = motion.sample(np.arange(n_steps + 1) * dt)
    qa, va = sm.pusher_qpos, sm.pusher_dof
    for step in range(1, n_steps + 1):
        d.qpos[qa] = poses[step - 1]
        d.qvel[va] = vels[step - 1]
        _set_support(d, sm)
        mujoco.mj_step(m, d)
        pen = max(pen, penetration())
        if step % every == 0 or step == n_steps:
            d.qpos[qa] = poses[step]
            d.qvel[va] = vels[step]
            mujoco.mj_kinematics(m, d)
            record(step * dt, poses[step])
            if drifted(sm, poses[step], rec_parts[-1], rel0):
                stopped = True
                break
    return recorded(sm, motion, rec_t, rec_pusher, rec_parts, rec_touch, penetration=pen,
                    settle_shift=settle_shift, steps=step, stopped=stopped)

