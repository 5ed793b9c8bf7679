"""``sweep.engine.gather``: Dask futures' results without waiting for ever (a scheduler with
no worker left made ``future.result()`` in the perturbation studies wait for ever; the
sweep's ``run_tasks`` already watched for that). Run in a child process with a deadline, so
that the in-process Dask threads never reach this test process."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CODE = """
import time
from distributed import Client, LocalCluster
from stable_transport.sweep import engine

def square(x):
    return x * x

def fail():
    raise ValueError("the task's own error")

with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                  dashboard_address=None) as cluster, Client(cluster) as client:
    print("results", engine.gather(client, [client.submit(square, i) for i in range(5)]))
    try:
        engine.gather(client, [client.submit(fail, pure=False)])
    except ValueError as exc:
        print("raised", exc)
with LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster, \\
        Client(cluster) as client:
    t0 = time.monotonic()
    try:
        engine.gather(client, [client.submit(square, 3)], worker_timeout=2.0)
    except engine.NoWorkers as exc:
        print("no workers", round(time.monotonic() - t0) >= 2, exc)
"""


def test_gather_gives_results_in_order_raises_task_errors_and_ends_without_workers():
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [
        str(ROOT), os.environ.get("PYTHONPATH")])))
    run = subprocess.run([sys.executable, "-c", _CODE], capture_output=True, text=True,
                         env=env, timeout=240)
    assert run.returncode == 0, run.stderr[-3000:]
    lines = run.stdout.splitlines()
    assert lines[0] == "results [0, 1, 4, 9, 16]"
    assert lines[1] == "raised the task's own error"
    assert lines[2].startswith("no workers True the Dask scheduler had no workers for 2 s; ")
    assert "dask worker ADDRESS" in lines[2]
