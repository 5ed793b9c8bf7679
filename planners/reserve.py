"""The time the end of a ``plan`` run needs, kept back from the search (issue 22).

The end of a run certifies the path's twists (:mod:`.certificate`), re-checks its motion for
collisions and draws ``path.png``. :class:`Reserve` measures those costs on the map at start-up
in CPU seconds and stretches them by the machine's load at the moment (:class:`.pace.Pace`):

    reserve = pace x (RESERVE_SAFETY x (certificate + re-check + figure) + fixed)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from stable_transport import control_set as csm

from .pace import Pace

if TYPE_CHECKING:
    from .certificate import Certifier

RESERVE_SAFETY = 1.5
"""The measured costs of the certificate, the re-check and the figure are kept back this many
times over (the machine's load can change between the measurement and the end)."""
RESERVE_FIXED = (0.05, 0.03)
"""Plus ``RESERVE_FIXED[0] + RESERVE_FIXED[1] * limit`` seconds for the rest (CSV, output set,
the clock's last look)."""
FIGURE_PROBE = (2000, 40)
"""The start-up measure of ``path.png`` draws a path of this many poses with this many
footprints (a long plan's figure, not an empty one)."""
CHECK_PROBE = 4
"""Propagation steps of each motion the start-up re-checks to time the re-check's step."""
RECALIBRATE = 0.5
"""Seconds of the windows over which the reserve's pace is measured (:meth:`Reserve.slowdown`)
and between the shortening's looks at it."""


@dataclass(frozen=True)
class Reserve:
    """The time the end of a run needs (certificate, collision re-check, figure, files),
    measured on this map at start-up (issue 22) in CPU seconds and stretched by the machine's
    load at the moment (:class:`.pace.Pace`). The certificate's part is what the run's
    :class:`Certifier` has not checked yet, at its measured cost per direction with the
    decision-rule LP (the check the end falls back to when the paper's LPs would not fit)."""

    certifier: Certifier
    check: float
    """CPU seconds of the final re-check per propagation step of path duration."""
    figure: float
    """CPU seconds to draw ``path.png`` with this map's obstacles (0 without files)."""
    fixed: float
    step: float
    pace: Pace = field(default_factory=Pace, compare=False, repr=False)
    """Wall seconds per CPU second of the process lately (``RECALIBRATE`` s windows)."""

    def slowdown(self) -> float:
        """How much the load stretches CPU-bound work now (at least 1, :class:`.pace.Pace`)."""
        return self.pace()

    def __call__(self, twists, duration: float, extra_turns: int = 0,
                 safety: float = RESERVE_SAFETY) -> float:
        """Seconds for a path of ``twists`` lasting ``duration`` (plus ``extra_turns``
        unchecked turning directions: a path not found yet): ``safety`` times the measured
        CPU seconds, plus the fixed part, times the :meth:`slowdown`."""
        d = duration if math.isfinite(duration) else 0.0
        c = self.certifier
        cert = c.seconds(twists) + extra_turns * (c.fast_cost or c.turn_cost)
        return self.slowdown() * (safety * (cert + d / self.step * self.check + self.figure)
                                  + self.fixed)

    def of(self, path, safety: float = RESERVE_SAFETY) -> float:
        """The reserve of a :class:`stable_transport.planners.optimize.Path`."""
        return self([tw for tw, _ in path.segments()], path.duration, safety=safety)

    @classmethod
    def measure(cls, scenario, cs, world, step: float, limit: float, *, files: bool,
                certifier: Certifier) -> Reserve:
        """Time one certificate (a full-speed turning generator and a translation: the words
        of the steering use them), one step's re-check and (with ``files``) the map's
        figure, in CPU seconds. The re-check's step is that of the dearer of the two twists
        (a turn sweeps more of the footprint per second, so it needs more samples: on the
        Bench-MR bug trap 0.0012 s a step against 0.0005 s for the translation, which alone
        had been timed; a path's whole re-check there took 0.0017 s a step), the faster of
        two runs of each (the first call into the obstacles' index costs more: 0.0195 s a
        step on the warehouse map)."""
        spec = scenario.planning
        start = np.asarray(spec.start, float)
        gens = cs.turning_generators() if cs.kind == "cone" else np.zeros((0, 3))
        if len(gens) == 0:
            gens = cs.generators
        tw = csm.scale_to_speed(np.atleast_2d(gens)[:1], cs.speed_linear, cs.speed_angular)
        if cs.kind == "cone":
            tw = np.vstack([tw, csm.scale_to_speed(cs.translations(1), cs.speed_linear,
                                                   cs.speed_angular)])
        certifier.add(tw)
        if len(gens) > 1 and cs.kind == "cone":  # the decision-rule LP's cost, on another
            certifier.add(csm.scale_to_speed(np.atleast_2d(gens)[1:2], cs.speed_linear,
                                             cs.speed_angular), fast=True)
        t_check = max(min(_cpu(world.motion_clear, start, t, CHECK_PROBE * step)
                          for _ in range(2)) for t in tw) / CHECK_PROBE
        t_fig = 0.0
        if files:
            import io  # noqa: PLC0415

            from .plotting import plot_path  # noqa: PLC0415
            from .plotting import warm_up as warm_plots  # noqa: PLC0415

            warm_plots()  # matplotlib's import and font set-up are start-up, not the figure
            c0 = time.process_time()
            line = start + np.linspace(0.0, 1.0, FIGURE_PROBE[0])[:, None] * (
                np.asarray(spec.goal, float) - start)  # a path's worth of drawing
            plot_path(io.BytesIO(), workspace=spec.workspace, obstacles=spec.obstacles,
                      bodies=world.bodies, start=spec.start, goal=spec.goal, poses=line,
                      footprints=line[::FIGURE_PROBE[0] // FIGURE_PROBE[1]], title="x",
                      goal_tolerance=spec.goal_tolerance_position)
            t_fig = time.process_time() - c0
        return cls(certifier=certifier, check=t_check, figure=t_fig,
                   fixed=RESERVE_FIXED[0] + RESERVE_FIXED[1] * limit, step=step,
                   pace=certifier.pace)


def _cpu(fn, *args) -> float:
    """CPU seconds of ``fn(*args)``."""
    c0 = time.process_time()
    fn(*args)
    return time.process_time() - c0


def clock_stop(end):
    """``stop()`` for :func:`stable_transport.planners.optimize.cut_loops`: True once the
    clock passes ``end()``; ``.fired`` remembers it (the run is then clock-dependent)."""
    def stop():
        if time.perf_counter() >= end():
            stop.fired = True
        return stop.fired

    stop.fired = False
    return stop
