"""Bounded memory of the facet engine (issue 20 High-7): a row of 100 blocks under
``classify`` grew Normaliz's worker ~400 MB/s until its 60 s time limit (2.7 GiB at 22 s).
The worker's address space is capped at ``limits.MAX_FACET_MEMORY`` (set from outside right
after it starts); above it Normaliz fails and the cone falls back to linear programs, as after
a timeout. Measured figures: docs/limits.md, "What the limits cost"."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from stable_transport import facets, limits
from stable_transport.errors import SolverError

# a 4-dimensional cone with a few generators: Normaliz's answer takes kilobytes
COLUMNS = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [1, 1, 1, -1]]

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prlimit")


def test_the_worker_runs_under_the_memory_cap(monkeypatch):
    """With the cap below what Python and Normaliz need to start, the worker fails (a
    SolverError, never a label); with the documented cap it answers."""
    res = facets.normaliz_facets(COLUMNS, time_limit=120, in_process=False)
    assert res is not None and len(res.hyperplanes) >= 4
    monkeypatch.setattr(limits, "MAX_FACET_MEMORY", 8 * 2**20)
    with pytest.raises(SolverError):
        facets.normaliz_facets(COLUMNS, time_limit=120, in_process=False)


def test_the_cap_is_set_on_the_worker_process(monkeypatch):
    """The worker's /proc limits show the cap (read while it waits for its input)."""
    seen = {}
    real = facets._limit_memory

    def spy(pid: int) -> None:
        real(pid)
        text = Path(f"/proc/{pid}/limits").read_text()
        seen["line"] = next(ln for ln in text.splitlines() if ln.startswith("Max address"))

    monkeypatch.setattr(facets, "_limit_memory", spy)
    facets.normaliz_facets(COLUMNS, time_limit=120, in_process=False)
    assert str(limits.MAX_FACET_MEMORY) in seen["line"], seen
