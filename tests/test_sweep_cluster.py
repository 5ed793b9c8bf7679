"""Sweeps on real Dask clusters: an embedded LocalCluster of two worker processes, a worker
killed mid-sweep, --resume, Ctrl-C, and a `dask scheduler` / `dask worker` pair started as
subprocesses on 127.0.0.1. Every row is checked against the same variant evaluated in this
process (bit for bit; the evaluation time excluded)."""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
from conftest import said
from sweep_helpers import BLOCK_PLAN, TWO_PARTS, direct_rows, read_csv, without_time, write_scenario

from stable_transport import cli
from stable_transport.scenario import load_scenario
from stable_transport.sweep import expand_variants, run_sweep

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def cluster():
    """Two worker processes, one thread each (shared by the tests of this module)."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=logging.CRITICAL) as c:
        yield c


def _check_outputs(out, scenario_path, expected):
    rows = read_csv(out / "sweep.csv")
    assert without_time(rows[1:], rows[0]) == expected  # every row, in variant order
    text = (out / "sweep.csv").read_bytes()
    assert b"\r" not in text and text.endswith(b"\n")
    assert (out / "sweep.png").stat().st_size > 0
    best = load_scenario(out / "best.yaml")  # a complete scenario
    sc = load_scenario(scenario_path)
    best_id = next(r[0] for r in rows[1:] if r[0] in best.name)
    variant = next(v for v in expand_variants(sc) if v.id == best_id)
    from stable_transport.scenario import scenario_from_dict

    assert best.content_hash == scenario_from_dict(variant.data).content_hash
    return rows


def _worker_state() -> dict:
    """What the embedded cluster's set-up left in a worker (tests/test_sweep_cluster.py)."""
    import dask
    from threadpoolctl import threadpool_info

    return {"trim": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            "blas": {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"},
            "profile": dask.config.get("distributed.worker.profile.enabled"),
            "sigint": signal.getsignal(signal.SIGINT) is signal.SIG_IGN,
            # its own process group: the terminal's Ctrl-C for the sweep's group misses it
            # (PyNormaliz sets its own SIGINT handler while it computes, ignoring is not enough)
            "own_group": os.getpgid(0) == os.getpid(),
            "warm": {"PyNormaliz", "highspy", "flint", "scipy.optimize", "scipy.spatial",
                     "stable_transport.cache"} <= set(sys.modules)}


def test_embedded_cluster_rows_equal_direct_evaluation(tmp_path, capsys, monkeypatch):
    from stable_transport.sweep import engine

    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS)
    out = tmp_path / "out"
    states, run_tasks = [], engine.run_tasks

    def checked(client, tasks, on_result):  # the workers' state before the first variant
        states.append(client.run(_worker_state))
        return run_tasks(client, tasks, on_result)

    monkeypatch.setattr(engine, "run_tasks", checked)
    status = cli.main(["sweep", str(f), "--out", str(out), "--workers", "2"])
    stdout, stderr = capsys.readouterr()
    # warmed up at cluster start, one BLAS thread, no profiler, no MALLOC_TRIM_THRESHOLD_
    assert [list(s.values()) for s in states] == [[{"trim": None, "blas": {1},
                                                    "profile": False, "sigint": True,
                                                    "own_group": True, "warm": True}] * 2]
    assert status == 0 and stderr == ""
    assert "8 variants (4 ok, 4 invalid, 0 failed); evaluated 8" in stdout
    assert "on 2 workers" in stdout
    rows = _check_outputs(out, f, direct_rows(f))
    statuses = [r[rows[0].index("status")] for r in rows[1:]]
    assert statuses == ["ok", "invalid"] * 4
    assert sorted(p.name for p in out.iterdir()) == ["best.yaml", "sweep.csv", "sweep.png"]


def test_a_killed_worker_loses_no_row(tmp_path, cluster):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS,
                       vary=[{"key": "contact_mu", "values": [0.0, 0.15, 0.3]},
                             {"key": "parts[1].mass", "values": [0.05, 0.2]}])
    sc = load_scenario(f)
    killed = []
    with distributed.Client(cluster) as client:
        def kill_a_busy_worker(row):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            if busy:  # SIGKILL: no goodbye to the scheduler, the task in hand is lost
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        result = run_sweep(sc, tmp_path / "out", scheduler=cluster.scheduler_address,
                           progress=False, on_row=kill_a_busy_worker)
    assert killed, "no worker was busy when the first row arrived"
    assert [r.status for r in result.rows] == ["ok"] * 6, [r.error for r in result.rows]
    assert result.evaluated == 6
    _check_outputs(tmp_path / "out", f, direct_rows(f))


def test_resume_evaluates_only_missing_failed_and_torn_rows(tmp_path, cluster):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS)
    out = tmp_path / "out"
    first = run_sweep(load_scenario(f), out, scheduler=cluster.scheduler_address,
                      progress=False)
    rows = read_csv(out / "sweep.csv")
    head, body = rows[0], rows[1:]
    k = head.index("status")
    body[2][k], body[2][k + 1] = "failed", "KilledWorker: ..."  # redone on resume
    with open(out / "sweep.csv", "w", newline="") as fh:
        fh.write(",".join(head) + "\n")
        import csv

        w = csv.writer(fh, lineterminator="\n")
        for r in body[:3] + body[4:6]:  # v0003, v0006, v0007 missing
            w.writerow(r)
        fh.write("v0006,torn")  # a line cut by a power loss
    redone = []
    again = run_sweep(load_scenario(f), out, scheduler=cluster.scheduler_address,
                      progress=False, resume=True, on_row=lambda r: redone.append(r.id))
    assert sorted(redone) == ["v0002", "v0003", "v0006", "v0007"] and again.evaluated == 4
    assert without_time(read_csv(out / "sweep.csv")[1:], head) == without_time(
        [list(r.cells) for r in first.rows], head)
    done = run_sweep(load_scenario(f), out, resume=True, progress=False)  # no cluster needed
    assert done.evaluated == 0 and done.workers == 0 and done.best.id == first.best.id


def test_plan_duration_rows_repeat_on_the_cluster(tmp_path, cluster, capsys):
    f = write_scenario(tmp_path / "s.yaml", BLOCK_PLAN)
    out = tmp_path / "out"
    status = cli.main(["sweep", str(f), "--out", str(out), "--scheduler",
                       cluster.scheduler_address])
    stdout, _ = capsys.readouterr()
    assert status == 0, stdout
    rows = _check_outputs(out, f, direct_rows(f))
    k = rows[0].index("plan_duration")
    assert [r[k] == "" for r in rows[1:]] == [False] * 4 + [True] * 2  # off-line goal: no path


def test_ctrl_c_leaves_a_valid_csv_and_closes_the_cluster(tmp_path):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS,
                       vary=[{"key": "contact_mu", "values": [0.0, 0.1, 0.2, 0.3, 0.4]},
                             {"key": "parts[1].mass", "values": [0.05, 0.1, 0.15, 0.2]}])
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "stable_transport", "sweep", str(f),
                             "--out", str(out), "--workers", "2"], env=os.environ,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            if (out / "sweep.csv").exists() and len(read_csv(out / "sweep.csv")) >= 2:
                break
            time.sleep(0.05)
        assert proc.poll() is None, said(proc)
        os.killpg(proc.pid, signal.SIGINT)  # what a Ctrl-C in the terminal does
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == 130, stderr
    assert stdout == "" and stderr.count("\n") == 1, stderr
    assert stderr.startswith("sweep interrupted: ") and "--resume" in stderr
    rows = read_csv(out / "sweep.csv")
    assert 2 <= len(rows) < 21 and all(len(r) == len(rows[0]) for r in rows)
    got = without_time(rows[1:], rows[0])
    expected = {r[0]: r for r in direct_rows(f, ids={r[0] for r in got})}
    assert all(r == expected[r[0]] for r in got)
    assert not (out / "best.yaml").exists()
    assert _alive_in_session(proc.pid) == [], "processes of the sweep are still running"


def _alive_in_session(sid: int, wait: float = 10.0) -> list[str]:
    """Processes of session ``sid`` that are not zombies (waits up to ``wait`` seconds)."""
    deadline = time.monotonic() + wait
    while True:
        ps = subprocess.run(["ps", "-e", "-o", "sid=,stat=,pid=,args="], capture_output=True,
                            text=True).stdout.splitlines()
        alive = [line for line in ps if line.split()[0] == str(sid)
                 and not line.split()[1].startswith("Z")]
        if not alive or time.monotonic() > deadline:
            return alive
        time.sleep(0.2)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_existing_scheduler_and_worker_subprocesses(tmp_path, capsys):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    procs = []
    try:
        procs.append(subprocess.Popen(
            [*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            env=os.environ, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        procs.append(subprocess.Popen(
            [*dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
             "--host", "127.0.0.1"], env=os.environ, stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL))
        f = write_scenario(tmp_path / "s.yaml", TWO_PARTS,
                           vary=[{"key": "contact_mu", "values": [0.0, 0.3]},
                                 {"key": "parts[1].mass", "values": [0.05, 0.2]}])
        out = tmp_path / "out"
        status = cli.main(["sweep", str(f), "--out", str(out), "--scheduler", address])
        stdout, stderr = capsys.readouterr()
        assert status == 0 and stderr == "", stderr
        assert "4 variants (4 ok, 0 invalid, 0 failed); evaluated 4" in stdout
        assert "on 1 worker." in stdout
        _check_outputs(out, f, direct_rows(f))
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)  # dask's clean shutdown
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def test_auto_engine_starts_processes_for_the_rest_and_the_rows_are_the_same(tmp_path, capsys,
                                                                            monkeypatch):
    """``--workers auto`` on work that pays (a start-up estimated as next to free, so that the
    first variant alone decides): one variant here, the seven others on two worker
    processes; every row equals the direct evaluation's."""
    from stable_transport.sweep import engine

    monkeypatch.setattr(engine, "default_workers", lambda: 2)
    monkeypatch.setattr(engine, "startup_estimate", lambda k: 1e-9)
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS)
    out = tmp_path / "out"
    status = cli.main(["sweep", str(f), "--out", str(out), "--workers", "auto"])
    stdout, stderr = capsys.readouterr()
    assert status == 0 and stderr == "", stderr
    assert "(1 in this process, the rest on 2 workers: 7 variants of about " in stdout, stdout
    assert "The whole command" not in stdout  # cli.main called from Python: not a command
    _check_outputs(out, f, direct_rows(f))
