"""One small exception tree. Every error carries its data (the pink way)."""

from __future__ import annotations


def quoted(text) -> str:
    """A file name, key or value for a one-line message: as it is when every character is
    printable, else as a Python string literal (``'a\\nb.yaml'``), so a newline cannot split
    the line and an escape sequence (``\\x1b[2J``) never reaches the terminal."""
    text = str(text)
    return text if text.isprintable() else repr(text)


def one_line(text) -> str:
    """``text`` with every non-printable character (newline, tab, escape) written as its
    escape: what the command line prints is one line and sends no control sequence."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


class StableTransportError(Exception):
    """Base class of every error this package raises on purpose."""


class ScenarioError(StableTransportError, ValueError):
    """Bad user input: carries the file, the key path and what to fix.

    ``str(err)`` is the one line the CLI prints, e.g.
    ``scenarios/x.yaml: parts[1].mass: must be positive, got -1``.
    """

    def __init__(self, message: str, *, file: str | None = None, key: str | None = None):
        self.file = file
        self.key = key
        self.message = message
        where = ": ".join(quoted(x) for x in (file, key) if x)
        message = one_line(message)
        super().__init__(f"{where}: {message}" if where else message)


class UsageError(StableTransportError, ValueError):
    """A bad command-line argument (or output directory): carries the argument's name.

    ``str(err)`` is the one line the CLI prints, e.g. ``--out: out.txt exists and is not a
    directory; choose a directory``. Exit status 2, like a bad scenario file.
    """

    def __init__(self, message: str, *, argument: str | None = None):
        self.argument = argument
        self.message = message
        message = one_line(message)
        super().__init__(f"{quoted(argument)}: {message}" if argument else message)


class ModelError(StableTransportError, ValueError):
    """An inconsistent model built directly from Python (not from a scenario file)."""


class SolverError(StableTransportError, RuntimeError):
    """A solver failed; never read as a label. Carries the solver's status."""

    def __init__(self, message: str, *, solver: str, status: object = None):
        self.solver = solver
        self.status = status
        super().__init__(f"{solver}: {message} (status: {status})")


class PlanningFailed(StableTransportError):
    """No path was found (a normal outcome); carries the planner's status."""

    def __init__(self, message: str, *, status: object = None):
        self.status = status
        super().__init__(message)


class CtrlC(KeyboardInterrupt):
    """SIGINT inside the command line: a ``KeyboardInterrupt`` (caught as one everywhere) of
    its own class. CPython marks a ``KeyboardInterrupt`` of exactly the built-in class that
    ends a string ``exec`` or ``eval`` (``collections.namedtuple``'s, numba's while it loads its
    kernels) as unhandled even when it is caught afterwards, and under ``python -m`` it then
    ends the process by SIGINT after the run has reported (exit -2 instead of 130: 3 of 200
    ``plan`` runs interrupted 0.27-0.37 s after their control set was cached). The flag is
    set only for the built-in class itself, not for a subclass."""


class Interrupted(BaseException):
    """The run was stopped by a signal (SIGINT or SIGTERM): a ``BaseException`` like
    ``KeyboardInterrupt``, so ``finally`` blocks (output sets, cache writes) clean up on the way
    out and no ``except Exception`` swallows it. Exit status 128 + the signal number."""

    def __init__(self, signum: int):
        import signal

        self.signum = int(signum)
        try:
            self.name = signal.Signals(self.signum).name
        except ValueError:
            self.name = f"signal {self.signum}"
        super().__init__(f"interrupted ({self.name})")


def exit_status(err: BaseException) -> tuple[int, str]:
    """The command line's exit status and one-line message for an error: bad input (a
    ``ScenarioError`` or ``UsageError``) exits 2, a failed plan or solver 1, a signal
    128 + its number (130 for Ctrl-C, 143 for SIGTERM)."""
    if isinstance(err, KeyboardInterrupt):
        return 130, "interrupted"
    if isinstance(err, Interrupted):
        return 128 + err.signum, f"interrupted ({err.name})"
    if isinstance(err, (ScenarioError, UsageError)):
        return 2, str(err)
    if isinstance(err, PlanningFailed):
        return 1, f"planning failed: {err}"
    return 1, f"{type(err).__name__}: {err}"
