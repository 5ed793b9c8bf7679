"""Signals held back by the kernel for a block (``pthread_sigmask``), the mask restored after.

The mask is read before anything changes and the block is made inside the ``try``: a signal
handler's exception raised right after the block took effect (a signal that was pending) still
restores the mask, so no signal stays blocked for the rest of the process and every child it
starts (children inherit the mask across ``exec``).
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterable, Iterator


@contextlib.contextmanager
def held_back(signals: Iterable[int]) -> Iterator[None]:
    """Inside the block ``signals`` are held back in this thread (delivered when it ends).

    >>> import signal
    >>> with held_back({signal.SIGINT}):
    ...     signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, ())
    True
    >>> signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, ())
    False
    """
    old = signal.pthread_sigmask(signal.SIG_BLOCK, ())  # the mask as it is: nothing changes
    try:
        signal.pthread_sigmask(signal.SIG_BLOCK, signals)
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)
