"""Sweeps whose cluster fails under them, with real processes (issue 20): the only worker of
an external scheduler dies (High-10: say so, end after --worker-timeout), the external
scheduler is killed (Medium-8: one line, no Dask log, no internal error), a worker of the
embedded cluster is killed while the cluster starts (Medium-9: the sweep goes on), SIGHUP to
the sweep's process group (Medium-10: one line, no resource_tracker traceback), a sweep of
100 000 variants (High-9: rows flow at once, Ctrl-C ends it promptly with its one line).
Every wait is on a real condition (a row in the CSV, a process in the session) with a
generous time-out; no sleep stands in for an event."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import said
from sweep_helpers import TWO_PARTS, read_csv, write_scenario

pytest.importorskip("distributed")
pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")

ROOT = Path(__file__).resolve().parents[1]
HUNDRED = [{"key": "contact_mu", "range": [0.0, 0.45, 10]},
           {"key": "parts[1].mass", "range": [0.05, 0.5, 10]}]
"""100 valid variants of the two-part fixture."""
LONG = 600.0
"""Seconds any one wait may take on a machine at load 8 before the test gives up."""


def _env(tmp_path: Path) -> dict:
    return dict(os.environ, STABLE_TRANSPORT_CACHE=str(tmp_path / "cache"), MPLBACKEND="Agg",
                PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _sweep(tmp_path: Path, *args) -> subprocess.Popen:
    """``stable-transport sweep`` in a session of its own (its pid is the process group)."""
    return subprocess.Popen([sys.executable, "-m", "stable_transport", "sweep", *map(str, args)],
                            env=_env(tmp_path), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def _wait_for(pred, proc: subprocess.Popen, what: str, timeout: float = LONG) -> None:
    """Until ``pred()`` holds; fails if ``proc`` ends first or after ``timeout`` s."""
    end = time.monotonic() + timeout
    while not pred():
        if proc.poll() is not None:
            raise AssertionError(f"the sweep ended before {what}: {said(proc)}")
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


def _rows(csv: Path) -> int:
    try:
        return max(0, len(read_csv(csv)) - 1)
    except (OSError, ValueError):
        return 0


def _finish(proc: subprocess.Popen, timeout: float = LONG) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        out, err = said(proc)
        raise AssertionError(f"the sweep did not end: {out} {err}") from None
    return proc.returncode, out, err


def _kill_session(proc: subprocess.Popen) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(proc.pid, signal.SIGKILL)
    with contextlib.suppress(Exception):
        proc.communicate(timeout=30)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _external_cluster(tmp_path: Path):
    """A ``dask scheduler`` and one ``dask worker`` (no nanny) on 127.0.0.1, as processes of
    their own: yields (address, scheduler process, worker process)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    env = _env(tmp_path)
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    procs.append(subprocess.Popen([*dask, "worker", address, "--nthreads", "1", "--no-nanny",
                                   "--no-dashboard", "--host", "127.0.0.1"], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True))
    try:
        yield address, procs[0], procs[1]
    finally:
        for p in procs:
            _kill_session(p)


def _check_rows(csv: Path) -> list[list[str]]:
    rows = read_csv(csv)
    assert rows and all(len(r) == len(rows[0]) for r in rows)  # complete rows only
    return rows


def test_the_only_worker_of_a_scheduler_dies_the_sweep_says_so_and_ends(tmp_path):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS, vary=HUNDRED)
    out = tmp_path / "out"
    with _external_cluster(tmp_path) as (address, _, worker):
        proc = _sweep(tmp_path, f, "--out", out, "--scheduler", address,
                      "--worker-timeout", "3")
        try:
            _wait_for(lambda: _rows(out / "sweep.csv") >= 1, proc, "a first row")
            worker.kill()  # SIGKILL: the scheduler is left without a worker
            status, stdout, stderr = _finish(proc)
        finally:
            _kill_session(proc)
    assert status == 1, (stdout, stderr)
    lines = stderr.splitlines()
    assert len(lines) == 2, stderr
    assert lines[0].startswith("sweep: the Dask scheduler has no workers left") \
        and "waiting up to 3 s (--worker-timeout)" in lines[0], lines
    assert "had no workers for 3 s (--worker-timeout)" in lines[1] and "--resume" in lines[1]
    assert "Traceback" not in stderr and "internal error" not in stderr
    rows = _check_rows(out / "sweep.csv")
    assert 2 <= len(rows) < 101


def test_the_scheduler_killed_mid_sweep_is_one_line(tmp_path):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS, vary=HUNDRED)
    out = tmp_path / "out"
    with _external_cluster(tmp_path) as (address, scheduler, _):
        proc = _sweep(tmp_path, f, "--out", out, "--scheduler", address)
        try:
            _wait_for(lambda: _rows(out / "sweep.csv") >= 1, proc, "a first row")
            scheduler.kill()
            status, stdout, stderr = _finish(proc)
        finally:
            _kill_session(proc)
    assert status == 1, (stdout, stderr)
    assert stderr.count("\n") == 1, stderr  # no Dask ERROR line, no traceback
    assert "lost the connection to the Dask scheduler" in stderr and "--resume" in stderr
    assert "internal error" not in stderr
    _check_rows(out / "sweep.csv")


def _session_workers(sid: int) -> list[int]:
    """Pids of the spawned worker processes (multiprocessing's spawn_main) in session
    ``sid``."""
    ps = subprocess.run(["ps", "-ww", "-e", "-o", "sid=,pid=,args="], capture_output=True,
                        text=True).stdout.splitlines()
    return [int(line.split()[1]) for line in ps
            if line.split()[0] == str(sid) and "spawn_main" in line]


def test_a_worker_killed_while_the_cluster_starts_does_not_fail_the_sweep(tmp_path):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS,
                       vary=[{"key": "contact_mu", "values": [0.0, 0.3]},
                             {"key": "parts[1].mass", "values": [0.05, 0.2]}])
    out = tmp_path / "out"
    proc = _sweep(tmp_path, f, "--out", out, "--workers", "2")
    try:
        found: list[int] = []

        def a_worker_started():
            found[:] = _session_workers(proc.pid)
            return bool(found)

        _wait_for(a_worker_started, proc, "a worker process")
        started_rows = _rows(out / "sweep.csv")
        with contextlib.suppress(ProcessLookupError):
            os.kill(found[0], signal.SIGKILL)
        status, stdout, stderr = _finish(proc)
    finally:
        _kill_session(proc)
    assert started_rows == 0  # killed before any variant ran: while the cluster started
    assert status == 0 and stderr == "", stderr
    assert "4 variants (4 ok, 0 invalid, 0 failed); evaluated 4" in stdout
    assert len(_check_rows(out / "sweep.csv")) == 5


@pytest.mark.parametrize("workers", ["2", "auto"])
def test_sighup_to_the_process_group_is_one_line(tmp_path, workers):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS, vary=HUNDRED)
    out = tmp_path / "out"
    proc = _sweep(tmp_path, f, "--out", out, "--workers", workers)
    try:
        _wait_for(lambda: _rows(out / "sweep.csv") >= 1, proc, "a first row")
        os.killpg(proc.pid, signal.SIGHUP)  # the terminal closed
        status, stdout, stderr = _finish(proc)
    finally:
        _kill_session(proc)
    assert status == 128 + signal.SIGHUP, (stdout, stderr)
    assert stderr.count("\n") == 1 and "Traceback" not in stderr, stderr
    assert "interrupted" in stderr
    _check_rows(out / "sweep.csv")


def test_a_sweep_of_100000_variants_streams_and_ctrl_c_ends_it(tmp_path):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS, vary=[
        {"key": "contact_mu", "range": [0.0, 0.45, 10]},
        {"key": "parts[1].mass", "range": [0.05, 0.5, 10]},
        {"key": "parts[0].mass", "range": [0.2, 0.65, 10]},
        {"key": "parts[0].mu_support", "range": [0.1, 0.55, 10]},
        {"key": "parts[1].mu_support", "range": [0.1, 0.55, 10]}])
    out = tmp_path / "out"
    proc = _sweep(tmp_path, f, "--out", out)
    try:
        _wait_for(lambda: _rows(out / "sweep.csv") >= 3, proc, "three rows")
        rss = _rss_mib(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)  # what a Ctrl-C in the terminal does
        status, stdout, stderr = _finish(proc, timeout=120)
    finally:
        _kill_session(proc)
    assert status == 130, (stdout, stderr)
    assert stdout == "" and stderr.count("\n") == 1, stderr
    assert stderr.startswith("sweep interrupted: ") and "of 100000 variants" in stderr
    assert rss < 1024, f"{rss} MiB while streaming"
    rows = _check_rows(out / "sweep.csv")
    assert 4 <= len(rows) < 100001


def _rss_mib(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return 0.0


@pytest.mark.skipif(not hasattr(os, "setpgid"), reason="no process groups here")
def test_a_worker_leaves_the_sweeps_process_group():
    """``engine.leave_process_group`` (each embedded worker's set-up): the process becomes the
    leader of a group of its own, so a Ctrl-C for the sweep's group does not reach it; a second
    call changes nothing. Run in a child process (this one keeps its group)."""
    code = ("import os; from stable_transport.sweep.engine import leave_process_group as leave; "
            "before = os.getpgid(0); leave(); first = os.getpgid(0); leave(); "
            "print(before != os.getpid(), first == os.getpid(), os.getpgid(0) == first)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.split() == ["True", "True", "True"], out.stderr
