"""The certificate of a planned path: every segment's twist re-labelled, independently of the
facets (:func:`stable_transport.labels.certify`), once per direction and remembered for the run,
so that what the end of a run still has to check is known (and kept back, :mod:`.reserve`)."""

from __future__ import annotations

import time

import numpy as np

from stable_transport.errors import PlanningFailed
from stable_transport.trajectory import Trajectory

from .pace import Pace
from .reserve import RECALIBRATE, RESERVE_SAFETY


def _direction_keys(twists) -> list:
    """One hashable key per twist: its unit vector rounded to 1e-12. The label and margin of a
    twist depend on its direction only (a positive multiple is the same push, slower or
    faster), so one check per key serves every twist of that direction."""
    t = np.atleast_2d(np.asarray(twists, float)).reshape(-1, 3)
    n = np.linalg.norm(t, axis=1, keepdims=True)
    unit = np.round(t / np.where(n > 0, n, 1.0), 12) + 0.0
    return [tuple(map(float, u)) for u in unit]


class Certifier:
    """The independent re-labelling of a run's twists (:func:`stable_transport.labels.certify`),
    once per direction and remembered for the run, so that the reserve kept for the final
    certificate is what is still unchecked (issue 22) and can be paid off before the end."""

    def __init__(self, assembly, pace: Pace | None = None):
        self.assembly = assembly
        self.pace = pace if pace is not None else Pace(RECALIBRATE)
        """The load's stretch of CPU seconds into wall seconds (:class:`.pace.Pace`)."""
        self.known: dict = {}
        self.checks: list = []
        self.notes: list = []
        self.lp_solves = 0
        self.turn_cost = 0.0
        """CPU seconds per turning direction, the largest measured so far."""
        self.move_cost = 0.0
        """CPU seconds per translation direction, the largest measured so far."""
        self.fast_cost = 0.0
        """CPU seconds per turning direction with the decision-rule LP (``add(fast=True)``)."""

    def pending(self, twists) -> tuple[int, int]:
        """Unchecked ``(turning, translation)`` directions among ``twists``."""
        seen, turn, move = set(), 0, 0
        for k in _direction_keys(twists):
            if k in self.known or k in seen:
                continue
            seen.add(k)
            if abs(k[2]) > 0:
                turn += 1
            else:
                move += 1
        return turn, move

    def seconds(self, twists, fast: bool = True) -> float:
        """CPU seconds to check what is unchecked in ``twists`` (``fast``: with the
        decision-rule LP, the check the end of a run falls back to)."""
        turn, move = self.pending(twists)
        return turn * (self.fast_cost if fast and self.fast_cost else self.turn_cost) \
            + move * self.move_cost

    def add(self, twists, limit: int | None = None, fast: bool = False) -> None:
        """Check the unchecked directions of ``twists`` (at most ``limit`` of them): the
        paper's LPs, or with ``fast`` the decision-rule LP for rotations (sufficient for P,
        about ten times cheaper; a rotation it cannot prove gets the paper's LPs)."""
        from stable_transport.labels import certify as recheck  # noqa: PLC0415

        t = np.atleast_2d(np.asarray(twists, float)).reshape(-1, 3)
        keys, todo, rows = _direction_keys(t), set(), []
        for k, row in zip(keys, t, strict=True):
            if k not in self.known and k not in todo:
                todo.add(k)
                rows.append(row)
        rows = rows[:limit] if limit is not None else rows
        for kind in (True, False):  # turning twists, then translations (their costs differ)
            batch = [r for r in rows if (abs(r[2]) > 0) == kind]
            if not batch:
                continue
            quick = fast and kind
            c0 = time.process_time()
            cert = recheck(self.assembly, np.array(batch), max_lps=0 if quick else None)
            cost = (time.process_time() - c0) / len(batch)
            if quick:
                self.fast_cost = max(self.fast_cost, cost)
            elif kind:
                self.turn_cost = max(self.turn_cost, cost)
            else:
                self.move_cost = max(self.move_cost, cost)
            self._keep(cert, batch)
            if quick:  # what the sufficient test did not prove: the paper's LPs
                again = [r for r, k in zip(batch, _direction_keys(batch), strict=True)
                         if self.known[k][0] != "P"]
                if again:
                    for k in _direction_keys(again):
                        del self.known[k]
                    self._keep(recheck(self.assembly, np.array(again)), again)

    def _keep(self, cert, batch) -> None:
        if cert.check not in self.checks:
            self.checks.append(cert.check)
        if cert.note and cert.note not in self.notes:
            self.notes.append(cert.note)
        self.lp_solves += int(cert.lp_solves)
        for k, lab, flab, mar in zip(_direction_keys(batch), cert.labels, cert.facet_labels,
                                     cert.margins, strict=True):
            self.known[k] = (str(lab), str(flab), float(mar))

    def certificate(self, twists, deadline: float | None = None):
        """The :class:`stable_transport.labels.Certificate` of ``twists`` (checking what is
        still unchecked: with the paper's LPs when they fit before ``deadline``, else with the
        decision-rule LP)."""
        from stable_transport.labels import Certificate  # noqa: PLC0415

        t = np.atleast_2d(np.asarray(twists, float)).reshape(-1, 3)
        fast = deadline is not None and (
            time.perf_counter() + RESERVE_SAFETY * self.pace() * self.seconds(t, fast=False)
            > deadline)
        self.add(t, fast=fast)
        got = [self.known[k] for k in _direction_keys(t)]
        return Certificate(twists=t, labels=np.array([g[0] for g in got], dtype="<U1"),
                           facet_labels=np.array([g[1] for g in got], dtype="<U1"),
                           margins=np.array([g[2] for g in got], float),
                           check="; ".join(self.checks) or "none (no segments)",
                           lp_solves=self.lp_solves, note="; ".join(self.notes))


def certify(assembly, start, twists, durations, dt, certifier: Certifier | None = None,
            deadline: float | None = None) -> tuple[Trajectory, object]:
    """Re-label every segment's twist, with the facets and with an independent check
    (:func:`stable_transport.labels.certify`: the paper's LPs over all corner combinations
    when 8^n allows, else one facet-free decision-rule LP per twist), once per direction
    (:class:`Certifier`). Any disagreement or a twist that is not P fails the plan; returns
    the trajectory and the certificate."""
    twists = np.atleast_2d(np.asarray(twists, float)).reshape(-1, 3)
    cert = (certifier or Certifier(assembly)).certificate(twists, deadline)
    traj = Trajectory(start=start, twists=twists, durations=np.asarray(durations, float),
                      labels=np.asarray(cert.facet_labels), margins=np.asarray(cert.margins),
                      dt=dt)
    if len(twists) and not cert.certified:
        raise PlanningFailed(f"the path's certificate failed: {cert.summary()}",
                             status="certificate")
    return traj, cert
