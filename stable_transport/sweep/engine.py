"""The Dask engine of sweeps: a ``distributed`` client on an embedded ``LocalCluster`` of
worker processes, or on an existing scheduler (``dask scheduler`` / ``dask worker``,
dask-jobqueue, Kubernetes); every variant is one task, and results are handed on as they
complete.

* Processes, one thread each: OMPL and HiGHS callbacks hold the GIL, so threads do not scale.
  The embedded cluster has one worker per core (``dask.system.CPU_COUNT``, which
  honours CPU affinity and cgroup limits) unless told otherwise; its workers ignore SIGINT, so
  a Ctrl-C reaches the sweep alone, which closes the cluster.
* A worker lost mid-task (killed, out of memory) is Dask's business: the scheduler re-runs its
  tasks on the other workers (and on the worker the nanny restarts), up to
  ``distributed.scheduler.allowed-failures`` times; a task that outlives that many workers is
  a ``failed`` row (``KilledWorker``). A result lost between its worker and the client is
  submitted again (:func:`run_tasks`). Variants do not raise (their errors are rows), so
  there is nothing for ``retries=`` to repeat.
* An existing cluster's workers need stable-transport installed: the client checks that every
  worker imports it before submitting.
"""

from __future__ import annotations

import contextlib
import logging
import signal
import threading
from collections.abc import Callable, Iterable, Iterator

from ..errors import StableTransportError, UsageError
from .metrics import MODEL_METRICS, Task, evaluate, warm_up

CONNECT_TIMEOUT = 20.0
"""Seconds to reach a ``--scheduler``."""
WORKER_TIMEOUT = 60.0
"""Seconds to wait for an existing scheduler's first worker."""
RESUBMIT = 2
"""Times a task whose result was lost in transit is submitted again."""
EMBEDDED_CONFIG = {"distributed.worker.profile.enabled": False,
                   "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                   "distributed.admin.tick.interval": "1s",
                   "distributed.admin.system-monitor.interval": "2s",
                   "distributed.worker.memory.monitor-interval": "500ms"}
"""Dask settings of the embedded cluster (docs/sweeps.md, "The engine"), measured with
benchmarks/bench_sweep.py and a 2-worker cluster left idle:

* no statistical profiler in the workers (a stack sample every 10 ms: ~20% more CPU per
  variant);
* no ``MALLOC_TRIM_THRESHOLD_=65536`` from the nannies: that setting also freezes glibc's
  mmap threshold at 128 KiB, so every large numpy temporary of the classifier is a fresh
  ``mmap`` whose pages fault in again (the Fig. 9 sweep in one worker: 480 000 page faults
  instead of 28 000, +0.9 s of system time on 2.7 s of work). The nannies still set
  ``OMP/MKL/OPENBLAS_NUM_THREADS=1``: one BLAS thread per worker, one worker per core;
* the event-loop health check every 1 s (not 20 ms), the system monitor (dashboard graphs)
  every 2 s (not 0.5 s) and the nannies' memory check every 0.5 s (not 0.1 s): an idle
  2-worker cluster burnt 13% of a core with the defaults, 4% with these (on 2 cores the
  difference is taken from the variants).

No dashboard unless asked for (``dashboard=True``, ``sweep --dashboard``): then on 127.0.0.1,
any free port (``:0``), not 8787, which another cluster may hold."""

NO_HTTP_ROUTES = {"distributed.scheduler.http.routes": [],
                  "distributed.worker.http.routes": []}
"""Without a dashboard: Dask's scheduler and workers still start an HTTP server (on
127.0.0.1, any free port), which then has no pages at all (not the worker and task listings,
logs and metrics it serves by default)."""


def embedded_security():
    """The embedded cluster's credentials (issue 20, High-5): TLS with a key pair and a
    self-signed CA made for this run only (``distributed.security.Security.temporary``), kept
    in this process's memory and handed to the worker processes through their spawn pipes.
    The scheduler, the nannies and the workers accept only peers that present a certificate of
    that CA (TLS both ways), so another local user, who can reach 127.0.0.1 but never sees the
    key, can neither submit nor ``run`` anything."""
    try:
        from distributed.security import Security

        return Security.temporary()
    except ImportError as exc:  # cryptography is a dependency: a broken installation
        raise StableTransportError(f"the embedded Dask cluster needs TLS credentials and "
                                   f"cannot make them ({exc}); pip install cryptography") from None

try:
    from distributed.diagnostics.plugin import WorkerPlugin
except ImportError:  # pragma: no cover - dask[distributed] is a dependency
    WorkerPlugin = object


class WorkerSetup(WorkerPlugin):
    """The embedded workers' set-up, run once per worker process when the cluster starts (and
    in a worker the nanny restarts), before any variant: SIGINT is ignored (a Ctrl-C in the
    terminal reaches the whole process group, and the sweep, not its workers, decides what
    happens), and :func:`~stable_transport.sweep.metrics.warm_up` pays the first-use imports
    and first calls, so that they count in the cluster's start-up, not in a variant's
    ``eval_time``."""

    name = "stable-transport-worker-setup"

    def __init__(self, metrics=MODEL_METRICS):
        self.metrics = tuple(metrics)

    def setup(self, worker) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        warm_up(self.metrics)


def default_workers() -> int:
    from dask.system import CPU_COUNT

    return max(1, int(CPU_COUNT))


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Dask's own log lines (worker restarts, lost connections) stay off the terminal: what
    happened to a variant is in its row."""
    log = logging.getLogger("distributed")
    old = log.level
    log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        log.setLevel(old)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def _probe(metrics=None) -> int:
    """Runs on every worker before the sweep: the evaluation modules import there (and, given
    the sweep's ``metrics``, the worker is warmed up: an existing cluster's workers get no
    plugin)."""
    import os

    import stable_transport.labels  # noqa: F401
    from stable_transport.sweep.metrics import warm_up as warm

    if metrics is not None:
        warm(metrics)
    return os.getpid()


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None,
                metrics=MODEL_METRICS, *, security=None, dashboard: bool = False):
    """A ``distributed.Client`` on ``scheduler`` (an address such as ``tcp://host:8786``) or on
    an embedded ``LocalCluster`` of ``workers`` processes; closed (with its cluster) on exit,
    whatever happens, with SIGINT held off while closing. The embedded cluster speaks TLS
    with this run's own credentials (:func:`embedded_security`) and has a dashboard (on
    127.0.0.1) only when ``dashboard`` is true; ``security`` (a ``distributed.Security``)
    is how the client authenticates to ``scheduler`` (default: Dask's configuration,
    ``distributed.comm.tls.*``; see docs/sweeps.md, "Securing --scheduler"). Every worker
    is warmed up for the sweep's ``metrics`` before the client is handed out
    (:class:`WorkerSetup` on the embedded cluster, :func:`_probe` on an existing one's current
    workers)."""
    import dask
    from distributed import Client, LocalCluster

    cluster = client = None
    with _quiet():
        try:
            if scheduler:
                try:
                    client = Client(scheduler, timeout=CONNECT_TIMEOUT, security=security)
                except (OSError, TimeoutError, ValueError, TypeError) as exc:
                    raise UsageError(f"cannot reach a Dask scheduler at {scheduler} "
                                     f"({type(exc).__name__}: {exc}); start one with 'dask "
                                     "scheduler' or drop --scheduler",
                                     argument="--scheduler") from None
                try:
                    client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
                except TimeoutError:
                    raise UsageError(f"the scheduler at {scheduler} has no workers after "
                                     f"{WORKER_TIMEOUT:g} s; start some with 'dask worker "
                                     f"{scheduler}'", argument="--scheduler") from None
            else:
                n = default_workers() if workers is None else int(workers)
                try:
                    credentials = embedded_security()
                    config = dict(EMBEDDED_CONFIG)
                    if not dashboard:  # the HTTP server Dask always starts serves nothing
                        config.update(NO_HTTP_ROUTES)
                    with dask.config.set(config):  # the nannies hand it on
                        cluster = LocalCluster(n_workers=n, threads_per_worker=1,
                                               processes=True, host="127.0.0.1",
                                               protocol="tls://", security=credentials,
                                               dashboard_address="127.0.0.1:0",
                                               scheduler_kwargs={"dashboard": dashboard},
                                               silence_logs=logging.CRITICAL)
                except (OSError, RuntimeError, TimeoutError) as exc:
                    raise StableTransportError(
                        f"the embedded Dask cluster of {n} worker processes did not start "
                        f"({type(exc).__name__}: {exc}); a script that starts a sweep needs "
                        "an 'if __name__ == \"__main__\":' guard (worker processes are "
                        "spawned)") from None
                client = Client(cluster)
                client.register_plugin(WorkerSetup(metrics))
            try:
                client.run(_probe, None if cluster is not None else tuple(metrics))
            except Exception as exc:  # noqa: BLE001 - whatever the workers raised
                raise UsageError(f"the Dask workers cannot run stable-transport "
                                 f"({type(exc).__name__}: {exc}); install it on every worker",
                                 argument="--scheduler" if scheduler else "--workers") from None
            yield client
        finally:
            with _sigint_ignored():
                if client is not None:
                    client.close()
                if cluster is not None:
                    cluster.close()


def n_workers(client) -> int:
    return len(client.scheduler_info().get("workers", {}))


def run_tasks(client, tasks: Iterable[Task], on_result: Callable[[Task, dict], None]) -> None:
    """Submit every task at once (in order: Dask starts the earliest first) and call
    ``on_result(task, row)`` in the main thread as each one completes. A task whose result
    cannot be fetched (its worker died between finishing and handing it over, a lost
    connection) is submitted again, up to ``RESUBMIT`` times; ``KilledWorker`` (the task
    outlived ``allowed-failures`` workers: likely the variant's own doing) is a failed row."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    futures, tries = {}, {}
    for task in tasks:
        futures[client.submit(evaluate, task, pure=False)] = task
    pending = as_completed(list(futures))
    for future in pending:
        task = futures.pop(future)
        try:
            result = future.result()
        except KilledWorker as exc:
            result = _failed(task, f"KilledWorker: every worker that ran this variant died "
                                   f"({exc})")
        except Exception as exc:  # noqa: BLE001 - the infrastructure's, never the variant's
            tries[task.id] = tries.get(task.id, 0) + 1
            if tries[task.id] <= RESUBMIT:
                again = client.submit(evaluate, task, pure=False)
                futures[again] = task
                pending.add(again)
                future.release()
                continue
            result = _failed(task, f"{type(exc).__name__}: {exc} (after {RESUBMIT} "
                                   "resubmissions)")
        future.release()
        on_result(task, result)


def _failed(task: Task, message: str) -> dict:
    return {"id": task.id, "content": task.content, "values": {}, "status": "failed",
            "error": " ".join(message.split()), "eval_time": None}
