"""The Dask engine of sweeps: a ``distributed`` client on an embedded ``LocalCluster`` of
worker processes, or on an existing scheduler (``dask scheduler`` / ``dask worker``,
dask-jobqueue, Kubernetes); every variant is one task, and results are handed on as they
complete.

* Processes, one thread each: OMPL and HiGHS callbacks hold the GIL, so threads do not scale.
  The embedded cluster has one worker per core (``dask.system.CPU_COUNT``, which
  honours CPU affinity and cgroup limits) unless told otherwise; its workers leave the sweep's
  process group and ignore SIGINT, so a Ctrl-C reaches the sweep alone, which closes the
  cluster.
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
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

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
    in a worker the nanny restarts), before any variant.

    A Ctrl-C in the terminal (or a closing terminal) signals the sweep's whole process group,
    and the sweep, not its workers, decides what happens. So each worker moves to a process
    group of its own (:func:`leave_process_group`) and ignores SIGINT. Ignoring alone is not
    enough: PyNormaliz installs its own SIGINT handler while it computes facets, so a Ctrl-C
    in the middle of a variant raised ``KeyboardInterrupt`` inside the worker, and the worker
    printed a traceback on the sweep's terminal.

    :func:`~stable_transport.sweep.metrics.warm_up` then pays the first-use imports and first
    calls, so that they count in the cluster's start-up, not in a variant's ``eval_time``."""

    name = "stable-transport-worker-setup"

    def __init__(self, metrics=MODEL_METRICS):
        self.metrics = tuple(metrics)

    def setup(self, worker) -> None:
        leave_process_group()
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        warm_up(self.metrics)


def leave_process_group() -> None:
    """Make this process the leader of a process group of its own (POSIX ``setpgid(0, 0)``),
    so that signals for the group it was started in (the terminal's Ctrl-C, ``killpg``) do not
    reach it; a no-op where there are no process groups, or when it already leads its group or
    a session."""
    if hasattr(os, "setpgid"):
        with contextlib.suppress(OSError):  # a session leader cannot change its group
            os.setpgid(0, 0)


def default_workers() -> int:
    from dask.system import CPU_COUNT

    return max(1, int(CPU_COUNT))


QUIET_LOGGERS = ("distributed", "tornado", "asyncio", "bokeh")


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Dask's own log lines (worker restarts, lost connections, a scheduler gone) stay off the
    terminal: what happened to a variant is in its row, what happened to the run in its one
    line. Every logger of those libraries is set, children too: Dask's configuration gives
    some of them levels of their own (``distributed.client: warning``)."""
    names = [n for n in logging.root.manager.loggerDict
             if n.split(".")[0] in QUIET_LOGGERS] + list(QUIET_LOGGERS)
    old = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for n, level in old.items():
            logging.getLogger(n).setLevel(level)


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
    from distributed import Client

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
                check_workers(n)
                cluster, client = _start_embedded(n, metrics, dashboard)
            if cluster is None:  # the embedded workers ran WorkerSetup, which imports it all
                try:
                    client.run(_probe, tuple(metrics))
                except Exception as exc:  # noqa: BLE001 - whatever the workers raised
                    raise UsageError(f"the Dask workers cannot run stable-transport "
                                     f"({type(exc).__name__}: {exc}); install it on every "
                                     "worker", argument="--scheduler") from None
            yield client
        finally:
            with _sigint_ignored():
                _close(client, cluster)


STARTS = 3
"""Attempts at starting the embedded cluster: a worker process killed while the cluster
starts (issue 20, Medium-9) fails that attempt, not the sweep."""
CLOSE_TIMEOUT = 10.0
"""Seconds for closing the client and the embedded cluster; its worker processes are killed
if they are still there after that."""


def _start_embedded(n: int, metrics, dashboard: bool):
    """The embedded cluster of ``n`` worker processes and its client, its workers set up
    (:class:`WorkerSetup`); up to ``STARTS`` attempts (each with new credentials)."""
    import dask
    from distributed import Client, LocalCluster
    from distributed.deploy.spec import SpecCluster

    config = dict(EMBEDDED_CONFIG)
    if not dashboard:  # the HTTP server Dask always starts serves nothing
        config.update(NO_HTTP_ROUTES)
    _tracker_ignoring_sighup()
    for attempt in range(1, STARTS + 1):
        cluster = client = None
        before = set(SpecCluster._instances)  # (a cluster cut short in its constructor)
        try:
            credentials = embedded_security()
            with dask.config.set(config):  # the nannies hand it on
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", protocol="tls://",
                                       security=credentials, dashboard_address="127.0.0.1:0",
                                       scheduler_kwargs={"dashboard": dashboard},
                                       silence_logs=logging.CRITICAL)
            client = Client(cluster)
            client.register_plugin(WorkerSetup(metrics))
            if n_workers(client) < n:  # one died after joining: the nanny brings it back
                client.wait_for_workers(n, timeout=WORKER_TIMEOUT)
            return cluster, client
        except (OSError, RuntimeError, TimeoutError, ValueError) as exc:
            with _sigint_ignored():
                _close(client, cluster)
            if attempt == STARTS:
                raise StableTransportError(
                    f"the embedded Dask cluster of {n} worker processes did not start in "
                    f"{STARTS} attempts ({type(exc).__name__}: {' '.join(str(exc).split())}); "
                    "a script that starts a sweep needs an 'if __name__ == \"__main__\":' "
                    "guard (worker processes are spawned)") from None
        except BaseException:  # an interruption while it starts: none of it is left running
            with _sigint_ignored():
                half = [c for c in set(SpecCluster._instances) - before if c is not cluster]
                _close(client, cluster)
                for c in half:
                    _close(None, c)
            raise
    raise AssertionError("unreachable")  # pragma: no cover


def _tracker_ignoring_sighup() -> None:
    """Start multiprocessing's resource tracker (a process that every spawned worker shares)
    deaf to SIGHUP, before the workers: SIGHUP to the sweep's process group (its terminal
    closed) would otherwise kill it, and the tracker started again while the cluster closes
    prints a traceback for every semaphore it never saw (issue 20, Medium-10). It still ends
    with the sweep (when the last process holding its pipe does)."""
    if not hasattr(signal, "SIGHUP"):
        return
    from multiprocessing import resource_tracker

    from .._signal_mask import held_back

    # blocked, not ignored: the tracker inherits the mask (and unblocks only SIGINT and
    # SIGTERM, which it ignores); a SIGHUP for this process meanwhile is delivered after
    try:
        with held_back({signal.SIGHUP}):
            resource_tracker.ensure_running()
    except Exception:  # noqa: BLE001, S110 - the workers will start it, as before
        pass


def _close(client, cluster) -> None:
    """Close the client and the cluster, whatever state they are in (a scheduler gone, a
    cluster half started): errors are not the run's, and after ``CLOSE_TIMEOUT`` the
    embedded cluster's worker processes are killed."""
    if client is not None:
        with contextlib.suppress(Exception):
            client.close(timeout=CLOSE_TIMEOUT)
    if cluster is not None:
        pids = _worker_pids(cluster)
        try:
            cluster.close(timeout=CLOSE_TIMEOUT)
        except Exception:  # noqa: BLE001 - a close that timed out or failed
            _kill(pids)


def _worker_pids(cluster) -> list[int]:
    pids = []
    for w in getattr(cluster, "workers", {}).values():
        proc = getattr(getattr(w, "process", None), "process", None)
        pid = getattr(proc, "pid", None)
        if pid:
            pids.append(pid)
    return pids


def _kill(pids) -> None:
    import os

    for pid in pids:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def n_workers(client) -> int:
    return len(client.scheduler_info().get("workers", {}))


MAX_WORKERS_PER_CORE = 4
"""``--workers`` is at most this many per core (``dask.system.CPU_COUNT``): each worker is a
process of its own (150 to 250 MB, a second or two of CPU to start) that runs one variant at
a time on one thread, so beyond one per core more workers add memory and start-up, not
speed; a bigger cluster is ``--scheduler``'s (issue 20, High-6)."""


def max_workers() -> int:
    return MAX_WORKERS_PER_CORE * default_workers()


def check_workers(n: int) -> None:
    """A UsageError (``--workers``) unless 1 <= n <= :func:`max_workers`."""
    top = max_workers()
    if not 1 <= n <= top:
        raise UsageError(f"give 1 to {top} worker processes ({MAX_WORKERS_PER_CORE} per core "
                         f"on this machine's {default_workers()}: each is a process of its "
                         "own running one variant at a time, so more only add memory and "
                         "start-up; use --scheduler for a bigger cluster), not "
                         f"{_short(n)}", argument="--workers")


def _short(n: int) -> str:
    text = str(n)
    return text if len(text) <= 12 else f"{text[:6]}...({len(text)} digits)"


WORKER_LOSS_TIMEOUT = 60.0
"""Default seconds (``--worker-timeout``) a sweep waits while its scheduler has no worker
(issue 20, High-10)."""
POLL = 1.0
"""Seconds between looks at the scheduler while no result arrives."""


class NoWorkers(StableTransportError):
    """The scheduler had no worker for ``timeout`` seconds with variants still to run."""


class SchedulerLost(StableTransportError):
    """The connection to the scheduler is gone (it was killed, or its machine)."""


def in_flight_limit(client) -> int:
    """Tasks handed to the scheduler at a time: two per worker thread and a few more, so that
    no worker waits, and a sweep of 100 000 variants holds a few of them, not all (issue 20,
    High-9)."""
    with contextlib.suppress(Exception):
        return 2 * max(1, sum(client.nthreads().values())) + 4
    return 8


def _client_gone(client) -> bool:
    return getattr(client, "status", "running") not in ("running", "connecting", "newly-created")


class _WorkerWatch:
    """The scheduler, looked at while no result arrives: a scheduler that is gone raises
    :class:`SchedulerLost`; with no worker left ``note`` says so once, and after ``timeout``
    seconds without one (None: for ever) :class:`NoWorkers` is raised (its message names
    ``flag`` and ends with ``then``); a worker that joins again resets the clock."""

    def __init__(self, client, timeout: float | None, note: Callable[[str], None] | None,
                 waiting: str, then: str, flag: str = ""):
        self.client, self.timeout, self.note = client, timeout, note
        self.waiting, self.then, self.flag = waiting, then, flag
        self.since: float | None = None  # when the scheduler was first seen without workers

    def wait(self, futures) -> set:
        """Those of ``futures`` done within ``POLL`` seconds; none after a look at the
        scheduler (:meth:`idle`)."""
        from distributed import wait

        try:
            done = set(wait(list(futures), timeout=POLL, return_when="FIRST_COMPLETED").done)
        except TimeoutError:
            done = set()
        except Exception as exc:  # noqa: BLE001 - the scheduler went away
            if _disconnected(self.client, exc):
                raise _lost(self.client, exc) from None
            raise
        if not done:
            self.idle(len(futures))
        return done

    def idle(self, n_waiting: int) -> None:
        if _client_gone(self.client):
            raise _lost(self.client, None)
        workers = _count_workers(self.client)
        if workers == 0:
            now = time.monotonic()
            if self.since is None:
                self.since = now
                if self.note is not None:
                    wait_for = ("for ever" if self.timeout is None
                                else f"up to {self.timeout:g} s{self.flag}")
                    self.note(f"the Dask scheduler has no workers left ({n_waiting} "
                              f"{self.waiting} waiting); waiting {wait_for} for one to join")
            elif self.timeout is not None and now - self.since >= self.timeout:
                raise NoWorkers(f"the Dask scheduler had no workers for {self.timeout:g} s"
                                f"{self.flag}; {self.then}")
        elif workers and self.since is not None:
            self.since = None
            if self.note is not None:
                self.note(f"{workers} Dask worker{'s' if workers > 1 else ''} joined; going on")


def gather(client, futures: list, *,
           worker_timeout: float | None = WORKER_LOSS_TIMEOUT) -> list:
    """The results of ``futures`` in order, waiting as :func:`run_tasks` does: a scheduler
    that is gone raises :class:`SchedulerLost`, one with no worker for ``worker_timeout``
    seconds :class:`NoWorkers` (``future.result()`` alone waits for ever then). A task's own
    exception is raised as it is."""
    watch = _WorkerWatch(client, worker_timeout, None, "tasks",
                         "start some with 'dask worker ADDRESS' and run again")
    pending = set(futures)
    while pending:
        pending -= watch.wait(pending)
    return [f.result() for f in futures]


def run_tasks(client, tasks: Iterable[Task], on_result: Callable[[Task, dict], None], *,
              worker_timeout: float | None = WORKER_LOSS_TIMEOUT,
              note: Callable[[str], None] | None = None) -> None:
    """Hand the tasks to the scheduler in order, a few at a time (:func:`in_flight_limit`:
    ``tasks`` may be a generator of any length), and call ``on_result(task, row)`` in the
    main thread as each one completes. A task whose result cannot be fetched (its worker died
    between finishing and handing it over, a lost connection) is submitted again, up to
    ``RESUBMIT`` times; ``KilledWorker`` (the task outlived ``allowed-failures`` workers:
    likely the variant's own doing) is a failed row.

    While no result arrives the scheduler is looked at every ``POLL`` seconds: with no worker
    left, ``note`` (a callable taking one line) says so once, and after ``worker_timeout``
    seconds without one (None: for ever) :class:`NoWorkers` is raised; a scheduler that is
    gone raises :class:`SchedulerLost`."""
    from distributed.scheduler import KilledWorker

    it = iter(tasks)
    futures: dict = {}
    tries: dict = {}
    limit = in_flight_limit(client)
    watch = _WorkerWatch(client, worker_timeout, note, "variants",
                         "start some with 'dask worker ADDRESS' and run again with --resume",
                         flag=" (--worker-timeout)")

    def submit(task: Task) -> None:
        try:
            futures[client.submit(evaluate, task, pure=False)] = task
        except Exception as exc:  # noqa: BLE001 - a client that lost its scheduler
            if _client_gone(client):
                raise _lost(client, exc) from None
            raise

    def fill() -> None:
        while len(futures) < limit:
            task = next(it, None)
            if task is None:
                return
            submit(task)

    fill()
    while futures:
        done = watch.wait(futures)
        if not done:
            continue
        for future in [f for f in futures if f in done]:
            task = futures.pop(future)
            try:
                result = future.result()
            except KilledWorker as exc:
                result = _failed(task, f"KilledWorker: every worker that ran this variant "
                                       f"died ({exc})")
            except Exception as exc:  # noqa: BLE001 - the infrastructure's, never the variant's
                if _disconnected(client, exc):
                    raise _lost(client, exc) from None
                tries[task.id] = tries.get(task.id, 0) + 1
                if tries[task.id] <= RESUBMIT:
                    future.release()
                    submit(task)
                    continue
                result = _failed(task, f"{type(exc).__name__}: {exc} (after {RESUBMIT} "
                                       "resubmissions)")
            future.release()
            tries.pop(task.id, None)
            on_result(task, result)
        fill()


def _disconnected(client, exc: BaseException) -> bool:
    """Did ``exc`` come from losing the scheduler (the client is reconnecting or closed, or
    the scheduler cancelled the futures as it went)?"""
    import asyncio

    return (getattr(client, "status", "running") != "running"
            or isinstance(exc, asyncio.CancelledError) or "Cancelled" in type(exc).__name__)


def _count_workers(client) -> int | None:
    """Workers the scheduler has now (None: it did not answer)."""
    try:
        return len(client.nthreads())
    except Exception:  # noqa: BLE001 - a scheduler that does not answer this once
        return None


def _lost(client, exc) -> SchedulerLost:
    address = getattr(getattr(client, "scheduler", None), "address", None) or "its address"
    why = f" ({type(exc).__name__})" if exc is not None else ""
    return SchedulerLost(f"lost the connection to the Dask scheduler at {address}{why}; when "
                         "it is back, run again with --resume")


STARTUP_SECONDS = 3.0
"""Wall seconds of starting the embedded cluster's worker processes (spawn, imports, TLS,
warm-up) on a quiet machine with a core per worker: issue 18 measured 3.0 to 5.6 s for two
workers on this 2-core machine (whole command, 2 workers against 1); 3 s is the quiet end
(docs/sweeps.md, "Which engine"). :func:`startup_estimate` scales it with the load."""
PAYOFF = 2.0
"""Worker processes are started only when they are estimated to save this many times their
start-up: a start-up twice as slow as estimated still does not make the sweep slower."""


def startup_estimate(k: int) -> float:
    """Estimated wall seconds to start ``k`` worker processes now: ``STARTUP_SECONDS``, longer
    in proportion when the processes (with what else runs: the load average, less this
    process) outnumber the cores."""
    import os

    cores = default_workers()
    try:
        others = max(0.0, os.getloadavg()[0] - 1.0)
    except OSError:
        others = 0.0
    return STARTUP_SECONDS * max(1.0, (others + k) / cores)


def processes_pay(remaining: int, cost: float, k: int) -> bool:
    """Do ``k`` worker processes pay for the ``remaining`` variants, each estimated at
    ``cost`` seconds in this process? Yes when they save (``remaining * cost * (1 - 1/k)``)
    at least ``PAYOFF`` times their start-up (:func:`startup_estimate`)."""
    if k < 2 or remaining < 2 * k:
        return False
    return remaining * cost * (1.0 - 1.0 / k) >= PAYOFF * startup_estimate(k)


@dataclass(frozen=True)
class EngineUsed:
    """What ran a sweep's variants: ``in_process`` of them here, the rest on ``workers``
    worker processes (0: none), and why (``reason``, one phrase)."""

    in_process: int
    workers: int
    reason: str


def run_local(tasks: Iterable[Task], total: int, on_result: Callable[[Task, dict], None], *,
              workers: int | None = None, metrics=MODEL_METRICS, dashboard: bool = False,
              note: Callable[[str], None] | None = None) -> EngineUsed:
    """Run ``total`` tasks on this machine. ``workers`` given: on an embedded cluster of that
    many processes (:func:`dask_client`). None (``--workers auto``): the work decides (issue
    18, item 3). The variants are evaluated in this process, one after the other, timing each,
    and worker processes (one per core) are started for the rest as soon as they pay
    (:func:`processes_pay`: a few quick variants never start any; a slow one starts them after
    its first variant). Rows are the same either way, bit for bit."""
    if workers is not None:
        check_workers(workers)
        with dask_client(None, workers, metrics, dashboard=dashboard) as client:
            _say_dashboard(client, dashboard, note)
            run_tasks(client, tasks, on_result)
            return EngineUsed(0, n_workers(client) or workers, "--workers")
    it = iter(tasks)
    k = default_workers()
    done, first, spent = 0, 0.0, 0.0  # spent: seconds of the variants after the first
    cost = None
    while True:
        n = min(k, total - done)
        # the first variant also pays this process's first-use imports: the estimate is the
        # mean of the later ones, or the first alone when it is as slow as a start-up
        cost = (spent / (done - 1) if done >= 2 else
                first if done == 1 and first >= startup_estimate(n) else None)
        if cost is not None and processes_pay(total - done, cost, n):
            break
        task = next(it, None)
        if task is None:
            est = spent / (done - 1) if done >= 2 else first
            why = ("this machine has one core" if k < 2 else
                   f"{total} variants of about {_seconds(est)} each do not pay for starting "
                   f"worker processes (about {startup_estimate(k):.2g} s now)")
            return EngineUsed(done, 0, why)
        t0 = time.perf_counter()
        result = evaluate(task)
        dt = time.perf_counter() - t0
        if done == 0:
            first = dt
        else:
            spent += dt
        on_result(task, result)
        done += 1
    reason = f"{total - done} variants of about {_seconds(cost)} pay for {n} worker processes"
    with contextlib.ExitStack() as stack:
        try:
            client = stack.enter_context(dask_client(None, n, metrics, dashboard=dashboard))
        except StableTransportError as exc:  # the processes would not start: go on here
            if note is not None:
                note(f"worker processes did not start ({exc}); going on in this process")
            for task in it:
                on_result(task, evaluate(task))
                done += 1
            return EngineUsed(done, 0, "worker processes did not start")
        _say_dashboard(client, dashboard, note)
        run_tasks(client, it, on_result)
        return EngineUsed(done, n_workers(client) or n, reason)


def _say_dashboard(client, dashboard: bool, note) -> None:
    if dashboard and note is not None:
        with contextlib.suppress(Exception):
            note(f"dashboard: {client.dashboard_link}")


def _seconds(x: float | None) -> str:
    return "?" if x is None else f"{x:.2g} s"


def _failed(task: Task, message: str) -> dict:
    return {"id": task.id, "content": task.content, "values": {}, "status": "failed",
            "error": " ".join(message.split()), "eval_time": None}
