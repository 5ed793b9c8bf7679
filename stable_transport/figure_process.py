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
Anything that goes wrong in a child (an exception, a crash, a signal) makes
:meth:`~FigureProcess.draw` return False and the caller draws in process, where an error
surfaces as usual.

Signals: the children ignore SIGINT (a Ctrl-C reaches the whole process group; the parent
decides) and, on SIGTERM or SIGHUP, kill and reap their own children before exiting; the
parent terminates and reaps its child whenever it leaves the ``with`` block, so no child
writes into a staging directory after the parent has removed it (``outputs.output_set``).
Children leave with ``os._exit``: they never run the parent's ``finally`` blocks or
``atexit`` handlers, and never flush the parent's buffered output.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import signal
import struct
import sys
import threading
import warnings
from collections.abc import Sequence
from typing import Any

Job = tuple[str, tuple, dict, str]
"""``(function name in the plotting module, args, kwargs, PNG path)``."""

_HANGUP = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))
_HEADER = struct.Struct("<Q")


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


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _read_exactly(fd: int, n: int) -> bytes | None:
    chunks, left = [], n
    while left:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            return None  # end of file: the other side went away
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _fork() -> int:
    with warnings.catch_warnings():
        # Python 3.12+ warns when the process has other OS threads: here only OpenBLAS's pool
        # (fork-safe, see the module docstring); Python threads are ruled out before forking.
        warnings.simplefilter("ignore", DeprecationWarning)
        return os.fork()


def _draw(module, job: Job) -> None:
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


def _child(jobs_fd: int, reply_fd: int, module_name: str) -> bool:
    """The drawing process: import, wait for the jobs, draw them in parallel, report
    ``b"1"``, or ``b"0"`` and what failed."""
    module = _import_for_drawing(module_name)  # matplotlib, while the parent labels
    header = _read_exactly(jobs_fd, _HEADER.size)
    payload = None if header is None else _read_exactly(jobs_fd, _HEADER.unpack(header)[0])
    if payload is None:
        return True  # the parent needs no figures after all
    jobs: list[Job] = pickle.loads(payload)
    kids: list[int] = []

    def stop(signum, frame):  # terminate the figures being drawn with us, then go
        for pid in kids:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
        os._exit(1)

    for sig in _HANGUP:
        signal.signal(sig, stop)
    for job in jobs[1:]:
        signal.pthread_sigmask(signal.SIG_BLOCK, _HANGUP)  # no stop() between fork and append
        try:
            pid = _fork()
            if pid == 0:
                code = 1
                try:
                    for sig in _HANGUP:
                        signal.signal(sig, signal.SIG_DFL)
                    signal.pthread_sigmask(signal.SIG_UNBLOCK, _HANGUP)
                    _draw(module, job)
                    code = 0
                finally:
                    os._exit(code)
            kids.append(pid)
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, _HANGUP)
    failures = []
    try:
        _draw(module, jobs[0])
    except Exception as exc:  # noqa: BLE001 - reported; the parent draws again in process
        failures.append(f"{jobs[0][0]}: {type(exc).__name__}: {exc}")
    for job, pid in zip(jobs[1:], list(kids), strict=True):
        # wait without reaping (a zombie's pid is not reused, so stop() may still kill it),
        # then reap with stop() held back
        os.waitid(os.P_PID, pid, os.WEXITED | os.WNOWAIT)
        signal.pthread_sigmask(signal.SIG_BLOCK, _HANGUP)
        try:
            _, status = os.waitpid(pid, 0)
            kids.remove(pid)
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, _HANGUP)
        code = os.waitstatus_to_exitcode(status)
        if code:
            failures.append(f"{job[0]}: its process ended with status {code}")
    _write_all(reply_fd, b"0" + "; ".join(failures).encode() if failures else b"1")
    return not failures


class FigureProcess:
    """A forked figure-drawing process (see the module docstring); a context manager.

    >>> with FigureProcess() as figures:                       # doctest: +SKIP
    ...     m = cor_map(assembly)                              # matplotlib imports meanwhile
    ...     if not figures.draw([("plot_sphere", (sphere_points(m),), {}, "sphere.png")]):
    ...         save_figure(plot_sphere(sphere_points(m)), "sphere.png")
    """

    def __init__(self, module: str = "stable_transport.plotting", *, enabled: bool = True):
        self.pid: int | None = None
        self.error: str | None = None
        """What went wrong in the figure processes, after :meth:`draw` returned False."""
        self._jobs_fd = self._reply_fd = -1
        if not (enabled and parallel_figures_available()):
            return
        jobs_r, jobs_w = os.pipe()
        reply_r, reply_w = os.pipe()
        pid = _fork()
        if pid == 0:  # the child
            code = 1
            try:
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                for sig in _HANGUP:
                    signal.signal(sig, signal.SIG_DFL)
                os.close(jobs_w)
                os.close(reply_r)
                code = 0 if _child(jobs_r, reply_w, module) else 1
            except BaseException:  # noqa: BLE001 - the parent sees the missing reply
                code = 1
            finally:
                os._exit(code)
        os.close(jobs_r)
        os.close(reply_w)
        self.pid, self._jobs_fd, self._reply_fd = pid, jobs_w, reply_r

    @property
    def active(self) -> bool:
        """Whether a drawing process is running and waiting for jobs."""
        return self.pid is not None

    def draw(self, jobs: Sequence[Job]) -> bool:
        """Draw ``jobs`` in the child (the first there, each other one in a process of its
        own); True when every PNG was written, False when nothing was drawn or something
        failed (then draw them in process; :attr:`error` says what failed). However it ends
        (also by a signal's exception), no figure process is left running."""
        if self.pid is None or not jobs:
            return False
        reply = b""
        try:
            payload = pickle.dumps(list(jobs), protocol=pickle.HIGHEST_PROTOCOL)
            _write_all(self._jobs_fd, _HEADER.pack(len(payload)) + payload)
            os.close(self._jobs_fd)
            self._jobs_fd = -1
            while chunk := os.read(self._reply_fd, 4096):  # until the child closes it
                reply += chunk
        except OSError as exc:  # the child is gone (a broken pipe)
            self.error = f"the figure process is gone ({exc})"
        finally:
            self.close(wait=bool(reply))
        if reply[:1] == b"0":
            self.error = reply[1:].decode(errors="replace") or "a figure failed"
        elif not reply and self.error is None:
            self.error = "the figure process ended without a reply"
        return reply == b"1"

    def close(self, *, wait: bool = False) -> None:
        """Reap the child: after waiting for it to leave with ``wait`` (it has replied), or
        after stopping it if it still runs (it kills its own children first)."""
        for fd in (self._jobs_fd, self._reply_fd):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._jobs_fd = self._reply_fd = -1
        pid, self.pid = self.pid, None
        if pid is None:
            return
        with contextlib.suppress(ChildProcessError):
            if wait or os.waitpid(pid, os.WNOHANG)[0] == 0:
                if not wait:
                    os.kill(pid, signal.SIGTERM)  # not reaped yet, so the pid is still ours
                os.waitpid(pid, 0)

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
