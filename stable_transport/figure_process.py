"""Figures drawn in forked processes while the parent computes (issue 13: ``map`` in a second).

A warm ``map`` spends more time importing matplotlib and drawing its two PNGs than labelling
twists. :class:`FigureProcess` forks as soon as it is made; the child imports the plotting
module while the parent labels, then :meth:`FigureProcess.draw` hands it the figure jobs
through a pipe, and the child forks once more per extra job so that the figures are drawn at
the same time. The critical path becomes ``max(labelling, matplotlib import) + the slowest
figure`` instead of their sum. A job is ``(function name in the plotting module, args, kwargs,
PNG path)``; the PNG is ``save_figure(function(*args, **kwargs), path)``, the same code as in
process, so the files are byte-identical to drawing in process.

Used only where it is cheap and safe: Linux (``fork`` without ``exec``; macOS and Windows
draw in process), two or more usable CPUs, and no other Python thread at the fork (any other
thread is a native BLAS pool, which re-initialises itself in a forked child; the command line
forks before numpy is even loaded). ``STABLE_TRANSPORT_SERIAL_FIGURES=1`` turns it off.
Anything that goes wrong (no fork or pipe to be had, a job that cannot be pickled, an
exception or a crash in a child) makes :meth:`~FigureProcess.draw` return False, with
:attr:`~FigureProcess.error` saying why, and the caller draws in process, where an error
surfaces as usual.

The figure processes behave as if the figures were drawn in process:

* Their standard error goes to temporary files, one per process (``sys.stderr`` too, whatever
  the parent had made of it), handed to the parent with the reply and written to the
  parent's standard error by :meth:`~FigureProcess.draw` one process after the other, in
  whole lines: two figures that write at the same time never mix within a line. What
  matplotlib says on import, such as a cache-directory warning, appears only when figures
  are drawn, as it would in process; a run that fails earlier prints its one line only.
* They leave with ``os._exit`` (never running the parent's ``finally`` blocks, ``atexit``
  handlers or buffered output), after removing the temporary configuration directory that
  matplotlib makes (and would remove at exit) when the user's is not writable.
* Signals: they run in a process group of their own (a Ctrl-C reaches the parent only; the
  children ignore SIGINT anyway); the parent stops its child with SIGUSR1, and on SIGUSR1,
  SIGTERM or SIGHUP the child kills and reaps its own children first. A signal the user
  ignores (``nohup``) stays ignored. The parent blocks SIGINT, SIGTERM and SIGHUP while it
  forks and while it stops and reaps its child (a second Ctrl-C is delivered just after), and
  kills the whole group if the child has not gone within ``STOP_SECONDS`` (and then waits
  until no process of the group is still running: the child's children, orphaned, may be
  left as zombies for init to reap, which do nothing); so when
  :meth:`~FigureProcess.draw` or :meth:`~FigureProcess.close` returns or raises, no figure
  process is running, and none writes into a staging directory after the parent has removed
  it (``outputs.output_set``).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import signal
import sys
import threading
import time
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

from ._signal_mask import held_back

Job = tuple[str, tuple, dict, str]
"""``(function name in the plotting module, args, kwargs, PNG path)``."""

STOP_SECONDS = 2.0
"""How long a figure process may take to stop when asked before its group is killed."""

_HANGUP = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))
_SIGNALS = (signal.SIGINT, *_HANGUP)
_STOP = getattr(signal, "SIGUSR1", signal.SIGTERM)
"""How the parent asks its figure process to stop (never ignored there, unlike a SIGTERM the
user chose to ignore)."""
_CHILD_STOPS = (_STOP, *_HANGUP)

_LIVE: dict[int, FigureProcess] = {}
"""This process's figure processes still running, by ``id`` (:func:`_forget_in_child`)."""


def _forget_in_child() -> None:
    """In any child forked from this process (``os.register_at_fork``): close this process's
    ends of its figure processes' pipes and forget them. A child that kept the write end of a
    jobs pipe (a second ``FigureProcess``, a fork-context ``multiprocessing`` pool) left that
    figure process waiting for the end of its jobs, and its parent waiting for the reply,
    forever; one that kept a figure process would also stop it when done."""
    for figures in list(_LIVE.values()):
        for fd in (figures._jobs_fd, figures._reply_fd):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        figures._jobs_fd = figures._reply_fd = -1
        figures.pid = None
    _LIVE.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)


def parallel_figures_available() -> bool:
    """Whether figures can be drawn in forked processes here (see the module docstring)."""
    if os.environ.get("STABLE_TRANSPORT_SERIAL_FIGURES", "").strip() not in ("", "0"):
        return False
    if not sys.platform.startswith("linux") or not hasattr(os, "fork"):
        return False
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - Linux has it
        cpus = os.cpu_count() or 1
    return cpus >= 2 and threading.active_count() == 1


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP held back by the kernel (delivered, and their handlers'
    exceptions raised, when the block ends)."""
    with held_back(_SIGNALS):
        yield


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _read_to_end(fd: int) -> bytes:
    chunks = []
    while chunk := os.read(fd, 1 << 16):
        chunks.append(chunk)
    return b"".join(chunks)


def _stderr_to(fd: int) -> None:
    """Standard error (fd 2 and ``sys.stderr``, whatever the parent had made of it, such as a
    capturing test runner's object) written to ``fd``, line-buffered."""
    with contextlib.suppress(Exception):
        sys.stderr.flush()
    os.dup2(fd, 2)
    sys.stderr = open(2, "w", buffering=1, closefd=False, errors="backslashreplace")  # noqa: SIM115


def _flush_stderr() -> None:
    with contextlib.suppress(Exception):
        sys.stderr.flush()


def _whole_lines(said: bytes) -> bytes:
    """``said`` ending with a newline (unless empty), so that the next process's output
    starts a line of its own."""
    return said if not said or said.endswith(b"\n") else said + b"\n"


def _fork() -> int:
    with warnings.catch_warnings():
        # Python 3.12+ warns when the process has other OS threads: here only a native BLAS
        # pool (fork-safe, see the module docstring); Python threads are ruled out before.
        warnings.simplefilter("ignore", DeprecationWarning)
        return os.fork()


def _keep_ignored(sig: int, handler) -> None:
    """Install ``handler`` for ``sig`` unless the signal is ignored (``nohup``)."""
    if signal.getsignal(sig) != signal.SIG_IGN:
        signal.signal(sig, handler)


def _draw(module, job: Job) -> None:
    """``module.save_figure(module.<name>(*args, **kwargs), path)``."""
    name, args, kwargs, path = job
    module.save_figure(getattr(module, name)(*args, **kwargs), path)


def _import_for_drawing(module_name: str):
    """Import ``module_name`` in a process that only draws and exits, without matplotlib's
    property tables for the docstrings of every ``Artist.set`` (``matplotlib.artist.kwdoc``,
    run once per Artist subclass as matplotlib is imported: about a fifth of its import time
    here). Nothing in this process reads a docstring; signatures, behaviour and pixels are
    unchanged (the PNGs are byte-identical to those drawn in process, a test checks it)."""
    try:
        import matplotlib.artist as artist
    except ImportError:  # pragma: no cover - a dependency
        return importlib.import_module(module_name)
    kwdoc = getattr(artist, "kwdoc", None)
    if callable(kwdoc):
        artist.kwdoc = lambda _artist: ""
    try:
        return importlib.import_module(module_name)
    finally:
        if callable(kwdoc):
            artist.kwdoc = kwdoc


_MADE_DIRS: list[str] = []
"""Temporary ``matplotlib-*`` directories made in this (figure) process
(:func:`_record_matplotlib_temporary_dirs`)."""


def _record_matplotlib_temporary_dirs() -> None:
    """In the figure process, before matplotlib is imported: remember every directory that
    ``tempfile.mkdtemp(prefix="matplotlib-")`` makes (matplotlib's configuration directory when
    the user's is not writable), with the stop signals held back from the ``mkdir`` to the
    note. A stop that lands inside matplotlib's own ``__init__``, after the directory was made
    and before the module could say where it is, then still finds it (one such run in a
    clean-clone CI at load 2.4 left one behind, stop 31)."""
    import tempfile

    made = tempfile.mkdtemp

    def mkdtemp(*args, **kwargs):
        with held_back(_CHILD_STOPS):
            path = made(*args, **kwargs)
            if os.path.basename(str(path)).startswith("matplotlib-"):
                _MADE_DIRS.append(os.fspath(path))
            return path

    tempfile.mkdtemp = mkdtemp


def _remove_matplotlib_temporary_dir() -> None:
    """Remove the configuration directory matplotlib made with ``mkdtemp`` (it found no
    writable one, and would remove it at exit, which ``os._exit`` skips), if it made one:
    the ones :func:`_record_matplotlib_temporary_dirs` saw made, and the one matplotlib
    reports."""
    import shutil
    import tempfile

    for path in _MADE_DIRS:
        shutil.rmtree(path, ignore_errors=True)
    mpl = sys.modules.get("matplotlib")
    try:
        path = mpl.get_configdir() if hasattr(mpl, "get_configdir") else None
    except Exception:  # noqa: BLE001 - only a clean-up
        return
    if path and os.path.dirname(os.path.abspath(path)) == os.path.abspath(
            tempfile.gettempdir()) and os.path.basename(path).startswith("matplotlib-"):
        shutil.rmtree(path, ignore_errors=True)


def _child(jobs_fd: int, reply_fd: int, module_name: str,
           said: list) -> tuple[bool, str]:
    """The drawing process: import, wait for the jobs, draw them in parallel; returns whether
    every figure was drawn and what failed (the caller replies). The standard error of each
    process drawing another job is appended to ``said`` (one file each, read once reaped)."""
    import tempfile

    module = _import_for_drawing(module_name)  # matplotlib, while the parent labels
    payload = _read_to_end(jobs_fd)  # the parent closes its end after the jobs
    if not payload:
        return True, ""  # the parent needs no figures after all
    jobs: list[Job] = pickle.loads(payload)
    kids: list[int] = []

    def stop(signum, frame):  # terminate the figures being drawn with us, then go
        for pid in kids:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
        _remove_matplotlib_temporary_dir()
        os._exit(1)

    signal.signal(_STOP, stop)
    for sig in _HANGUP:
        _keep_ignored(sig, stop)
    errs = []
    for job in jobs[1:]:
        err = tempfile.TemporaryFile()  # this figure's standard error, a file of its own
        errs.append(err)
        _flush_stderr()  # nothing buffered is written twice
        signal.pthread_sigmask(signal.SIG_BLOCK, _CHILD_STOPS)  # no stop() before the append
        try:
            pid = _fork()
            if pid == 0:
                code = 1
                try:
                    for sig in _CHILD_STOPS:
                        _keep_ignored(sig, signal.SIG_DFL)
                    signal.pthread_sigmask(signal.SIG_UNBLOCK, _CHILD_STOPS)
                    _stderr_to(err.fileno())
                    _draw(module, job)
                    code = 0
                finally:
                    _flush_stderr()
                    os._exit(code)
            kids.append(pid)
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, _CHILD_STOPS)
    failures = []
    try:
        _draw(module, jobs[0])
    except Exception as exc:  # noqa: BLE001 - reported; the parent draws again in process
        failures.append(f"{jobs[0][0]}: {type(exc).__name__}: {exc}")
    for job, pid, err in zip(jobs[1:], list(kids), errs, strict=True):
        # wait without reaping (a zombie's pid is not reused, so stop() may still kill it),
        # then reap with stop() held back
        os.waitid(os.P_PID, pid, os.WEXITED | os.WNOWAIT)
        signal.pthread_sigmask(signal.SIG_BLOCK, _CHILD_STOPS)
        try:
            _, status = os.waitpid(pid, 0)
            kids.remove(pid)
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, _CHILD_STOPS)
        code = os.waitstatus_to_exitcode(status)
        if code:
            failures.append(f"{job[0]}: its process ended with status {code}")
        err.seek(0)
        said.append(err.read())
        err.close()
    return not failures, "; ".join(failures)


class _Stopped(BaseException):
    """The parent asked the figure process to stop before it had jobs (a failed run)."""


def _stopped(signum, frame):
    raise _Stopped


def _child_main(jobs_fd: int, reply_fd: int, module_name: str) -> int:
    """Everything the forked child does, down to its exit status."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(_STOP, _stopped)  # until the jobs arrive: abandon the import, clean up
    for sig in _HANGUP:
        _keep_ignored(sig, signal.SIG_DFL)
    _record_matplotlib_temporary_dirs()  # before the import below can make one
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _SIGNALS)  # blocked by the parent for the fork
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)  # a group of its own, so that the parent can stop it all at once
    import tempfile

    err = tempfile.TemporaryFile()
    _stderr_to(err.fileno())  # said while drawing goes to the parent with the reply
    ok, why = False, "no reply"
    others: list[bytes] = []
    try:
        ok, why = _child(jobs_fd, reply_fd, module_name, others)
    except _Stopped:
        why = "stopped"
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        why = f"{type(exc).__name__}: {exc}"
    finally:
        _remove_matplotlib_temporary_dir()
    with contextlib.suppress(Exception):
        sys.stderr.flush()
        err.seek(0)
        said = [err.read(), *others]  # one process's output after the other's
        _write_all(reply_fd, pickle.dumps((ok, why, said)))
    return 0 if ok else 1


def _running_in_group(pgid: int) -> list[int]:
    """Processes of group ``pgid`` that are still running (zombies and dead ones excepted;
    Linux's /proc, empty where there is none)."""
    running = []
    try:
        entries = os.listdir("/proc")
    except OSError:  # pragma: no cover - Linux has it
        return running
    for entry in entries:
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat", "rb") as f:
                fields = f.read().rsplit(b")", 1)[1].split()
        except (OSError, IndexError):  # ended meanwhile
            continue
        if len(fields) > 2 and int(fields[2]) == pgid and fields[0] not in (b"Z", b"X"):
            running.append(int(entry))
    return running


def _stop_and_reap(pid: int, wait: bool, end: float) -> None:
    """Reap child ``pid`` (not reaped yet, so the pid is still ours): wait for it, asking it
    to stop unless ``wait``; kill its group after ``end``, and then wait (at most another
    ``STOP_SECONDS``) until nothing of the group runs. Safe to call again if interrupted."""
    if os.waitpid(pid, os.WNOHANG)[0] == pid:
        return
    if not wait:
        os.kill(pid, _STOP)
    while os.waitpid(pid, os.WNOHANG)[0] == 0:
        if time.monotonic() > end:
            with contextlib.suppress(OSError):
                os.killpg(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            # the child's own children were killed with it and, orphaned, are reaped by init
            # (zombies meanwhile): wait until the kernel has ended them all
            last = time.monotonic() + STOP_SECONDS
            while _running_in_group(pid) and time.monotonic() < last:
                time.sleep(0.001)
            return
        time.sleep(0.001)


class FigureProcess:
    """A forked figure-drawing process (see the module docstring); a context manager.

    >>> with FigureProcess() as figures:                       # doctest: +SKIP
    ...     m = cor_map(assembly)                              # matplotlib imports meanwhile
    ...     jobs = [("plot_sphere", (sphere_points(m),), {}, "sphere.png")]
    ...     if not figures.draw(jobs):
    ...         figures.draw_in_process(jobs)
    """

    def __init__(self, module: str = "stable_transport.plotting", *, enabled: bool = True):
        self.module = module
        self.pid: int | None = None
        self.error: str | None = None
        """Why :meth:`draw` returned False (None when it has not)."""
        self._jobs_fd = self._reply_fd = -1
        if not (enabled and parallel_figures_available()):
            return
        fds: list[int] = []
        with _signals_held():  # no signal's exception between the fork and the bookkeeping
            try:
                fds.extend(os.pipe())
                fds.extend(os.pipe())
                pid = _fork()
            except OSError as exc:  # no process or pipe to be had: figures drawn in process
                for fd in fds:
                    os.close(fd)
                self.error = f"no figure process ({exc})"
                return
            jobs_r, jobs_w, reply_r, reply_w = fds
            if pid == 0:  # the child
                code = 1
                try:
                    os.close(jobs_w)
                    os.close(reply_r)
                    code = _child_main(jobs_r, reply_w, module)
                finally:
                    os._exit(code)
            with contextlib.suppress(OSError):
                os.setpgid(pid, pid)  # also here, so that the group exists for close()
            os.close(jobs_r)
            os.close(reply_w)
            self.pid, self._jobs_fd, self._reply_fd = pid, jobs_w, reply_r
            _LIVE[id(self)] = self

    @property
    def active(self) -> bool:
        """Whether a drawing process is running and waiting for jobs."""
        return self.pid is not None

    def draw(self, jobs: Sequence[Job]) -> bool:
        """Draw ``jobs`` in the child (the first there, each other one in a process of its
        own); True when every PNG was written, False when nothing was drawn or something
        failed (then draw them in process; :attr:`error` says why). What the figure
        processes wrote to standard error is written to this process's. However it ends
        (also by a signal's exception), no figure process is left running."""
        if self.pid is None or not jobs:
            return False
        reply = b""
        try:
            try:
                payload = pickle.dumps([(name, args, kwargs, os.path.abspath(path))
                                        for name, args, kwargs, path in jobs],
                                       protocol=pickle.HIGHEST_PROTOCOL)
            except (pickle.PicklingError, TypeError, AttributeError) as exc:
                self.error = f"a figure job cannot be sent ({type(exc).__name__}: {exc})"
                return False
            _write_all(self._jobs_fd, payload)
            self._close_fd("_jobs_fd")
            reply = _read_to_end(self._reply_fd)  # until the child (and its children) closed it
        except OSError as exc:  # the child is gone (a broken pipe)
            self.error = f"the figure process is gone ({exc})"
        finally:
            self.close(wait=bool(reply))
        try:
            ok, why, said = pickle.loads(reply)
        except Exception:  # noqa: BLE001 - a crash mid-reply
            self.error = self.error or "the figure process ended without a reply"
            return False
        for chunk in said if isinstance(said, list) else [said]:
            if chunk:  # one process's output whole, in whole lines
                sys.stderr.write(_whole_lines(chunk).decode(errors="replace"))
                sys.stderr.flush()
        if not ok:
            self.error = why or "a figure failed"
        return bool(ok)

    def draw_in_process(self, jobs: Sequence[Job]) -> None:
        """Draw ``jobs`` here, one after the other (where :meth:`draw` returned False)."""
        module = importlib.import_module(self.module)
        for job in jobs:
            _draw(module, job)

    def _close_fd(self, name: str) -> None:
        fd = getattr(self, name)
        setattr(self, name, -1)  # first, so that the number is never closed twice
        if fd >= 0:
            with contextlib.suppress(OSError):
                os.close(fd)

    def close(self, *, wait: bool = False) -> None:
        """Reap the child: after waiting for it to leave with ``wait`` (it has replied), or
        after stopping it (SIGUSR1: it kills and reaps its own children first; its whole
        group is killed if it has not gone within ``STOP_SECONDS``). A signal meanwhile is
        held back (in this thread), and a signal's exception raised anyway (a signal taken
        by another thread runs its Python handler here) is raised only once the child is
        reaped."""
        self._close_fd("_jobs_fd")
        self._close_fd("_reply_fd")
        _LIVE.pop(id(self), None)
        pid = self.pid
        if pid is None:
            return
        end = time.monotonic() + STOP_SECONDS
        caught: BaseException | None = None
        with _signals_held():
            while True:
                try:
                    _stop_and_reap(pid, wait, end)
                    break
                except ChildProcessError:  # pragma: no cover - reaped elsewhere
                    break
                except BaseException as exc:  # noqa: BLE001 - re-raised below
                    caught = caught or exc
                    wait = False  # now it must stop
        self.pid = None
        if caught is not None:
            raise caught

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
