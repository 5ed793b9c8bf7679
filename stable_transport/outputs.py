"""Output directories written as one set: complete new files, or the old ones, never a mix.

Every command that writes files (``map``, ``plan``, ``simulate``, ...) declares the names it may
write and stages them in a hidden directory inside ``--out``; on success the staged files are
renamed into place with SIGINT and SIGTERM blocked (so a signal cannot land between two
renames), and every declared name the run did not produce is removed (an older run's
``path.gif`` must not sit beside a newer ``trajectory.csv``). On any error or signal the staging
directory is removed and the previous set is left as it was. The directory itself is locked
(``flock`` on the directory, no lock file): the CLI holds the lock for the whole run
(:func:`hold_output_dir`, taken before any work), so a second run into the same ``--out`` is
refused at once instead of overwriting the first one's files; the ``output_set`` of that run
uses the run's lock. ``--out`` is checked before any work (:func:`check_output_dir`).

Only SIGKILL or a power cut during the renames (microseconds) can leave a mix.

The staging directory's name is unique to the run (``.staging-<pid>-<random>``, made by
``mkdtemp``) and it holds a marker file naming the run's process; a staging directory left by
a killed run is removed by the next run into the same directory only when it carries that
marker and its process is gone. Nothing else is touched: a user's own ``.staging-*`` file or
directory stays, and an output may be called ``.staging-x.json``.

>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp()) / "out"
>>> with output_set(d, ("a.txt", "b.txt")) as stage:
...     _ = (stage / "a.txt").write_text("new")
>>> sorted(p.name for p in d.iterdir())
['a.txt']
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shutil
import signal
import stat
import sys
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from ._signal_mask import held_back
from .errors import CtrlC, Interrupted, UsageError, quoted

_STAGE_PREFIX = ".staging-"
_STAGE_MARK = ".stable-transport-stage"
"""The marker file in every staging directory: ``stable-transport staging <pid> <uid>``."""


def _stage_owner(stage: Path) -> int | None:
    """The pid of the run that made the staging directory ``stage`` (its marker file), or
    None when ``stage`` is not one of ours (no marker, another user's, or a symbolic link)."""
    try:
        if stage.is_symlink() or not stage.is_dir():
            return None
        fd = os.open(stage / _STAGE_MARK, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW
                     | getattr(os, "O_CLOEXEC", 0))  # a FIFO there is not waited on
        try:
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                return None
            words = os.read(fd, 256).decode("ascii").split()
        finally:
            os.close(fd)
        if len(words) != 4 or words[:2] != ["stable-transport", "staging"]:
            return None
        pid, uid = int(words[2]), int(words[3])
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if hasattr(os, "getuid") and uid != os.getuid():
        return None
    return pid


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's process
        return True
    return True


def _remove_stale_stages(out: Path) -> None:
    """Remove the staging directories in ``out`` that a killed run left: ours (marker) and of
    a process that is gone; anything else named ``.staging-*`` is the user's and stays."""
    for old in out.glob(_STAGE_PREFIX + "*"):
        pid = _stage_owner(old)
        if pid is not None and pid != os.getpid() and not _alive(pid):
            shutil.rmtree(old, ignore_errors=True)


def check_output_dir(path, *, argument: str = "--out") -> Path:
    """Check, without creating anything, that ``path`` is or can become a writable directory
    (the CLI calls this before any work). Raises :class:`~stable_transport.errors.UsageError`
    naming ``argument`` for an existing file, a dangling symbolic link, a read-only directory,
    or a missing directory whose nearest existing parent is not a writable directory."""
    p = Path(path)
    if not str(path).strip():
        raise UsageError("an empty path is not a directory; give a directory", argument=argument)
    if p.is_symlink() and not p.exists():
        raise UsageError(f"{p} is a symbolic link to nothing; remove it or choose another "
                         "directory", argument=argument)
    if p.exists():
        if not p.is_dir():
            raise UsageError(f"{p} exists and is not a directory; choose a directory",
                             argument=argument)
        if not os.access(p, os.W_OK | os.X_OK):
            raise UsageError(f"the directory {p} is not writable; choose another one",
                             argument=argument)
        return p
    parent = p.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise UsageError(f"cannot create the directory {p}: {parent} is not a directory; "
                         "choose another one", argument=argument)
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"cannot create the directory {p}: {parent} is not writable; choose "
                         "another one", argument=argument)
    return p


def prepare_output_dir(path, *, argument: str = "--out") -> Path:
    """Create ``path`` (with parents) and check that it is a writable directory.

    Raises :class:`~stable_transport.errors.UsageError` naming ``argument`` for an existing
    file, a dangling symbolic link, or a directory that cannot be created or written.
    """
    p = check_output_dir(path, argument=argument)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create the directory {p} ({exc.strerror or exc}); choose "
                         "another one", argument=argument) from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise UsageError(f"the directory {p} is not writable; choose another one",
                         argument=argument)
    return p


class _Hold:
    """A directory this process has locked: the open descriptor that holds the ``flock``, and
    whether an output set is being written into it now."""

    def __init__(self, fd: int):
        self.fd = fd
        self.busy = False


_HELD: dict[tuple[int, str], _Hold] = {}
"""Output directories this process holds for a whole run ((pid, real path) -> its hold): the
one ``output_set`` inside :func:`hold_output_dir` uses the run's lock, after checking that the
name still leads to the locked directory (:func:`_check_same`)."""


def _refused(directory: Path, argument: str) -> UsageError:
    return UsageError(f"another stable-transport run is writing to {directory}; wait for it "
                      "to finish or choose another directory", argument=argument)


def _check_same(directory: Path, fd: int, argument: str) -> None:
    """The name ``directory`` still leads to the directory locked through ``fd``: a directory
    renamed away and recreated (perhaps locked by another run) mid-run is refused, so a run
    writes only into what it locked, never into a name (issue 20 Medium-12)."""
    try:
        st = os.stat(directory)
    except OSError:
        st = None
    mine = os.fstat(fd)
    if st is None or (st.st_dev, st.st_ino) != (mine.st_dev, mine.st_ino):
        raise UsageError(f"{directory} was moved or replaced during the run (it is not the "
                         "directory this run locked); nothing was written into it; run again",
                         argument=argument)


def _check_targets(directory: Path, names, fd: int, argument: str) -> None:
    """Every file about to be moved in can replace what is at its name: a directory there
    (``path.gif`` made a directory) would fail its rename after the others had been moved in,
    a mixed set (issue 20 Medium-5); refused before any is moved."""
    for n in names:
        try:
            st = os.lstat(n, dir_fd=fd)
        except FileNotFoundError:
            continue
        if stat.S_ISDIR(st.st_mode):
            raise UsageError(f"{quoted(str(directory / n))} is a directory where the output file "
                             f"{quoted(n)} goes; remove or rename it (nothing was written)",
                             argument=argument)


@contextlib.contextmanager
def _flock(directory: Path, argument: str) -> Iterator[int]:
    """Lock ``directory`` (``flock`` on the directory itself); yields the locked descriptor."""
    fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0)
                 | getattr(os, "O_CLOEXEC", 0))
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _refused(directory, argument) from None
        yield fd
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def _locked(directory: Path, argument: str) -> Iterator[int]:
    """The directory's lock for one output set: the run's (see :func:`hold_output_dir`) or a
    new ``flock``. Yields the locked descriptor."""
    held = (os.getpid(), os.path.realpath(directory))
    hold = _HELD.get(held)
    if hold is None:
        with _flock(directory, argument) as fd:
            yield fd
        return
    _check_same(directory, hold.fd, argument)
    if hold.busy:
        raise _refused(directory, argument)
    hold.busy = True
    try:
        yield hold.fd
    finally:
        hold.busy = False


@contextlib.contextmanager
def hold_output_dir(path, *, argument: str = "--out") -> Iterator[Path]:
    """Create and lock the output directory for a whole run (the CLI wraps every command that
    has ``--out`` in this): a second run into the same directory is refused at once with a
    :class:`~stable_transport.errors.UsageError`, not after its work. A directory this created
    is removed again if the run left it empty (a bad scenario leaves no trace). The lock is on
    the directory itself: if its name is moved away and recreated mid-run, the run's output
    set is refused instead of written into the new directory."""
    existed = os.path.lexists(path)
    out = prepare_output_dir(path, argument=argument)
    held = (os.getpid(), os.path.realpath(out))
    if held in _HELD:
        raise _refused(out, argument)
    ident = None
    try:
        with _flock(out, argument) as fd:
            st = os.fstat(fd)
            ident = (st.st_dev, st.st_ino)
            _HELD[held] = _Hold(fd)
            try:
                yield out
            finally:
                del _HELD[held]
    finally:
        if not existed:
            with contextlib.suppress(OSError):
                st = os.stat(out)
                if ident is None or (st.st_dev, st.st_ino) == ident:  # ours, not a new one
                    out.rmdir()  # only if still empty


def output_dir_lock(path, *, argument: str = "--out"):
    """:func:`hold_output_dir` for a run that also writes files outside an output set (``sweep``
    appends ``sweep.csv`` as results arrive), or, when this process's run already holds
    ``path`` (the CLI holds every command's ``--out``), that hold. Yields the directory."""
    if os.path.lexists(path) and (os.getpid(), os.path.realpath(path)) in _HELD:
        return contextlib.nullcontext(Path(path))
    return hold_output_dir(path, argument=argument)


SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))
"""The signals a run turns into exceptions (:func:`signals_raise`) and holds back
(:func:`signals_blocked`)."""


class _Deferred:
    depth = 0  # nesting of signals_blocked() in the main thread
    pending: int | None = None  # a signal that arrived inside it
    received: int | None = None  # the last signal, until the CLI has reported it


_STATE = _Deferred()


def _raise_for(signum: int):
    if signum == signal.SIGINT:
        raise CtrlC  # (not the built-in class: see its docstring)
    raise Interrupted(signum)


def _on_signal(signum, frame):
    _STATE.received = signum
    if _STATE.depth:
        _STATE.pending = _STATE.pending or signum
        return
    _raise_for(signum)


def interrupted() -> int | None:
    """The signal received inside :func:`signals_raise` that has not been handled yet (its
    exception can be swallowed when the handler happens to run inside a finalizer)."""
    return _STATE.received


def raise_if_interrupted() -> None:
    """Raise for a signal whose exception was swallowed (see :func:`interrupted`)."""
    if _STATE.received is not None:
        _raise_for(_STATE.received)


def handled() -> None:
    """The CLI has reported the interruption: forget it."""
    _STATE.received = _STATE.pending = None


def quiet_finalizers() -> None:
    """The process is ending because of a signal, which may have struck inside a library's
    own Python code (numba's kernel loading, for one) and left an object half-built: what its
    finalizer says at exit ("Exception ignored in ...") is not printed, so an interrupted run
    ends with its one line. ``STABLE_TRANSPORT_DEBUG=1`` keeps those messages."""
    if not os.environ.get("STABLE_TRANSPORT_DEBUG"):
        sys.unraisablehook = lambda unraisable: None


@contextlib.contextmanager
def signals_raise() -> Iterator[None]:
    """Inside the block SIGINT raises KeyboardInterrupt and SIGTERM / SIGHUP raise
    :class:`~stable_transport.errors.Interrupted` (both BaseExceptions: ``finally`` blocks and
    output sets clean up on the way out), except inside :func:`signals_blocked`, which holds
    them until it ends. Ignored signals stay ignored; the old handlers come back afterwards.
    A handler that runs inside a finalizer cannot raise (Python prints "Exception ignored");
    that print is suppressed and the signal is remembered: :func:`output_set` raises it before
    moving a set in, and the CLI reports it (:func:`interrupted`). The CLI runs every command
    inside this."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handled()
    old = {}
    for sig in SIGNALS:
        if signal.getsignal(sig) is not signal.SIG_IGN:
            old[sig] = signal.signal(sig, _on_signal)
    hook = sys.unraisablehook

    def quiet(unraisable):
        if not isinstance(unraisable.exc_value, (KeyboardInterrupt, Interrupted)):
            hook(unraisable)

    sys.unraisablehook = quiet
    try:
        yield
    finally:
        if sys.unraisablehook is quiet:  # (quiet_finalizers may have replaced it for good)
            sys.unraisablehook = hook
        for sig, handler in old.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def signals_blocked() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP back inside the block; one that arrived is raised when
    the block ends. Both the process's signal mask (for the default handlers) and the handlers
    of :func:`signals_raise` (which run in the main thread even when another thread, e.g. a
    progress bar's, received the signal) respect it."""
    main = threading.current_thread() is threading.main_thread()
    counted = False
    try:
        if main:
            _STATE.depth += 1
            counted = True
        with held_back(SIGNALS):
            yield
    finally:
        if counted:
            _STATE.depth -= 1
            if not _STATE.depth and _STATE.pending is not None:
                signum, _STATE.pending = _STATE.pending, None
                _raise_for(signum)


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Inside the block a signal is recorded instead of raised, and raised when the block
    ends: for C++ code that calls back into Python (OMPL's solve loop), where an exception
    raised inside a callback unwinds through C++ and crashes the process. Poll
    :func:`signal_pending` (e.g. from a termination condition) to stop early. Outside
    :func:`signals_raise` (library use) Python's default SIGINT handler is replaced for the
    block; other handlers are left alone."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    own = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    old = signal.signal(signal.SIGINT, _on_signal) if own else None
    _STATE.depth += 1
    try:
        yield
    finally:
        _STATE.depth -= 1
        if own:
            signal.signal(signal.SIGINT, old)
        if not _STATE.depth and _STATE.pending is not None:
            signum, _STATE.pending = _STATE.pending, None
            _raise_for(signum)


def signal_pending() -> bool:
    """A signal arrived inside :func:`signals_deferred` (or :func:`signals_blocked`) and
    waits for the block to end."""
    return _STATE.pending is not None


@contextlib.contextmanager
def output_set(path, names: Iterable[str], *, argument: str = "--out") -> Iterator[Path]:
    """Stage the files of one run and move them into ``path`` as a set (module docstring).

    ``names`` are every file name the command may write (plain names, no directories). Yields
    the staging directory: write the outputs there under those names. Files staged under
    other names are an error (a programming mistake, not user input).
    """
    names = tuple(names)
    for n in names:
        if not n or Path(n).name != n or n in (".", "..", _STAGE_MARK):
            raise ValueError(f"output names are plain file names, got {n!r}")
    out = prepare_output_dir(path, argument=argument)
    with _locked(out, argument) as locked_fd:
        stage = None
        try:
            with signals_blocked():  # no signal between creating the stage and owning it
                _remove_stale_stages(out)  # left by a killed run of ours, nothing else
                stage = Path(tempfile.mkdtemp(prefix=f"{_STAGE_PREFIX}{os.getpid()}-", dir=out))
                uid = os.getuid() if hasattr(os, "getuid") else 0
                (stage / _STAGE_MARK).write_text(
                    f"stable-transport staging {os.getpid()} {uid}\n", encoding="ascii")
            _check_same(out, locked_fd, argument)  # the stage is in the locked directory
            yield stage
            _check_same(out, locked_fd, argument)  # (the stage was written through the name)
            produced = sorted(p for p in os.listdir(os.path.join(out, stage.name))
                              if p != _STAGE_MARK)
            extra = sorted(set(produced) - set(names))
            if extra:
                raise ValueError(f"undeclared output files {extra}; declared: {list(names)}")
            raise_if_interrupted()  # a signal swallowed on the way: stop before moving in
            with signals_blocked():
                _check_same(out, locked_fd, argument)
                _check_targets(out, produced, locked_fd, argument)  # all or nothing moves in
                for n in names:  # into the locked directory itself, whatever its name now
                    if n in produced:
                        os.replace(os.path.join(stage.name, n), n, src_dir_fd=locked_fd,
                                   dst_dir_fd=locked_fd)
                    else:
                        with contextlib.suppress(FileNotFoundError):
                            st = os.lstat(n, dir_fd=locked_fd)
                            if not stat.S_ISDIR(st.st_mode):
                                os.unlink(n, dir_fd=locked_fd)
        finally:
            if stage is not None:  # removed from the locked directory, whatever its name
                try:
                    with signals_blocked():  # a signal now must not leave half a stage behind
                        shutil.rmtree(stage.name, dir_fd=locked_fd, ignore_errors=True)
                finally:  # a signal landed just before the block: remove it anyway
                    shutil.rmtree(stage.name, dir_fd=locked_fd, ignore_errors=True)
