"""A fresh machine (issue 19.3): the planning kernels' compilation is announced before it
starts, with a line per kernel compiled; a second run, from numba's cache, says nothing."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CODE = """
from stable_transport.cache import notes_to
from stable_transport.planners import fastgeom
with notes_to(lambda m: print("note:", m, flush=True)):
    fastgeom.warm_up()
print("warm", fastgeom.compiled_now(), flush=True)
"""


@pytest.mark.slow
def test_kernel_compilation_is_announced_before_it_starts(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    first = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                           env=env, timeout=1200, check=True).stdout.splitlines()
    assert first[0].startswith("note: compiling 7 planning kernels with numba")
    assert [line.split(":")[1].strip() for line in first[1:8]] == [
        f"planning kernel {k}/7 compiled" for k in range(1, 8)]
    assert first[-1] == "warm True"
    again = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                           env=env, timeout=1200, check=True).stdout.splitlines()
    assert again == ["warm False"]  # loaded from the cache: nothing to announce
