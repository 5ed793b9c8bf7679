"""How much the machine's load stretches this process's work right now (issue 22: a time limit
that holds at any load).

On a shared machine a CPU-bound stage takes ``cpu / share`` wall seconds, with ``share`` the
part of a core the scheduler gives the process. A short probe re-timed now and then does not
see the share: it runs inside one time slice. The ratio of wall time to CPU time of the
process (``time.process_time``: every thread) over the last stretch does:

    pace = max(1, max over the last two windows of  d(wall) / d(cpu))

with windows of at least ``window`` seconds (the larger of the last two, so a burst of load is
remembered for a window), at most ``MAX_PACE``; the first window of a run is read as it grows,
from ``FIRST_WINDOW`` seconds on. The end of a run measures its costs in CPU
seconds at start-up and multiplies them by the pace: the wall time they will take at the load
of the moment. The pace errs only on the long side: time spent waiting (I/O, another process)
counts as load.
"""

from __future__ import annotations

import time
from collections.abc import Callable

FIRST_WINDOW = 0.1
"""Until the first whole window has passed since :meth:`Pace.restart`, the pace is read over
the time since then once it is this many seconds long (the stages early in a run, the first
look and the bound, then see the load: at load 6.6 a bound's share stretched by a pace that
still read 1 did not end, and the bound fell to the straight line's)."""
MAX_PACE = 10.0
"""The pace reported at most (a process given less than a tenth of a core cannot keep a time
limit whatever it keeps back)."""


class Pace:
    """``pace()``: wall seconds per CPU second lately, at least 1 (module docstring)."""

    def __init__(self, window: float = 0.5, clock: Callable[[], float] = time.perf_counter,
                 cpu: Callable[[], float] = time.process_time):
        self.window, self.clock, self.cpu = float(window), clock, cpu
        self.restart()

    def restart(self) -> None:
        """Forget what was measured (a run's timed part measures only itself: start-up reads
        files, and its waits are no load)."""
        self._mark = (self.clock(), self.cpu())
        self._ratios = [1.0, 1.0]
        self._first = True  # no whole window since the restart yet

    def __call__(self) -> float:
        wall, cpu = self.clock(), self.cpu()
        dw, dc = wall - self._mark[0], cpu - self._mark[1]
        ratio = dw / dc if dc * MAX_PACE > dw else MAX_PACE
        if dw >= self.window:
            self._ratios = [self._ratios[1], ratio]
            self._mark, self._first = (wall, cpu), False
        elif self._first and dw >= FIRST_WINDOW:  # the first window, read as it grows
            return min(MAX_PACE, max(1.0, ratio))
        return min(MAX_PACE, max(1.0, *self._ratios))
