"""The ``stable-transport`` entry point: signal handlers first, then everything else.

Only the interpreter's own start-up (``site``) runs before this module; its first act is to
turn SIGINT, SIGTERM and SIGHUP into exceptions (standard library only), so a signal while
the command line and its libraries are imported ends the run with the one line
``stable-transport: interrupted`` and exit status 128 + the signal number, not a
KeyboardInterrupt traceback or a silent death. :func:`stable_transport.cli.main` then installs
the run's own handlers (:func:`stable_transport.outputs.signals_raise`). Signals ignored by the
caller (``nohup``) stay ignored.

After the run has reported, a signal ends the process at once with 128 + n (the output is
complete). The interpreter's shutdown, though, puts every Python-level handler back to the
system default (CPython's ``_PySignal_Fini``), and a SIGHUP or SIGTERM in that last window
killed the process without a word (exit -1: ``test_signals_at_random_times`` at load, in two
test processes). So the last step before that shutdown (the first ``atexit`` callback
registered, the last to run) ignores the three signals: one arriving then is ignored and the
process ends with the run's own status.
"""

from __future__ import annotations

import _signal  # the built-in module: no import cost (``signal`` imports enum)
import atexit
import os
import sys

_SIGNALS = tuple(getattr(_signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP")
                 if hasattr(_signal, n))


class _Early(BaseException):
    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


_DONE = False  # the run has reported: a signal now only ends the process


def _raise(signum, frame):
    if _DONE:  # after the run (its output is complete): end now, as the signal asks
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError, AttributeError):
                pass
        os._exit(128 + signum)
    raise _Early(signum)


def _ignore_from_now_on() -> None:
    """The last ``atexit`` step (module docstring): the three signals ignored for the rest of
    the interpreter's shutdown, where Python would put their handlers back to the default."""
    for sig in _SIGNALS:
        _signal.signal(sig, _signal.SIG_IGN)


def main() -> int:
    """Install the early handlers, import the command line and run it."""
    global _DONE
    atexit.register(_ignore_from_now_on)  # first registered: runs after every other one
    try:
        try:  # the handlers go in inside the ``try``: a signal that lands the moment the last
            for sig in _SIGNALS:  # one is in is caught here, not raised before it
                if _signal.getsignal(sig) is not _signal.SIG_IGN:
                    _signal.signal(sig, _raise)
            from .cli import main as run

            return run(early=_Early)
        except (_Early, KeyboardInterrupt) as err:
            import signal

            signum = getattr(err, "signum", signal.SIGINT)
            name = "" if signum == signal.SIGINT else f" ({signal.Signals(signum).name})"
            print(f"stable-transport: interrupted{name}", file=sys.stderr)
            return 128 + signum
    finally:  # the run has reported: a signal from now on ends the process (exit 128 + n),
        _DONE = True  # with the handlers kept (no traceback from interpreter shutdown)
