"""The ``stable-transport`` entry point: signal handlers first, then everything else.

Only the interpreter's own start-up (``site``) runs before this module; its first act is to
turn SIGINT, SIGTERM and SIGHUP into exceptions (standard library only), so a signal while
the command line and its libraries are imported ends the run with the one line
``stable-transport: interrupted`` and exit status 128 + the signal number, not a
KeyboardInterrupt traceback or a silent death. :func:`stable_transport.cli.main` then installs
the run's own handlers (:func:`stable_transport.outputs.signals_raise`). Signals ignored by the
caller (``nohup``) stay ignored.
"""

from __future__ import annotations

import _signal  # the built-in module: no import cost (``signal`` imports enum)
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


def main() -> int:
    """Install the early handlers, import the command line and run it."""
    global _DONE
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
