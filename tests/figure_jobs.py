"""A stand-in plotting module for tests/test_figure_process.py: "figures" are text files that
record which process drew them, so the process mechanics are tested without matplotlib."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path


def save_figure(fig: str, path) -> Path:
    path = Path(path)
    path.write_text(fig)
    return path


def pid_figure(text: str = "") -> str:
    return f"{os.getpid()} {os.getppid()} {text}"


def failing_figure() -> str:
    raise ValueError("this figure cannot be drawn")


def crashing_figure() -> str:
    os.kill(os.getpid(), signal.SIGKILL)
    return ""  # pragma: no cover


def slow_figure(pid_file: str, seconds: float = 30.0) -> str:
    Path(pid_file).write_text(str(os.getpid()))
    time.sleep(seconds)
    return "slow"


def noisy_figure(text: str) -> str:
    import sys

    print(text, file=sys.stderr)
    os.write(2, b"and straight to fd 2\n")
    return text


def busy_figure(pid_file: str, seconds: float = 30.0) -> str:
    """Like slow_figure, but busy in long C calls (about 0.5 s each here): a signal's
    handler runs only when the current one returns."""
    Path(pid_file).write_text(str(os.getpid()))
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sum(range(25_000_000))
    return "busy"


def half_line_figure(text: str, mine: str, other: str) -> str:
    """Writes half of ``text`` to standard error, marks ``mine``, waits (at most a minute) for
    ``other``, then writes the rest of the line, without a newline at the end."""
    import sys

    sys.stderr.write(text[:2])
    sys.stderr.flush()
    Path(mine).write_text("")
    end = time.monotonic() + 60
    while not Path(other).exists() and time.monotonic() < end:
        time.sleep(0.001)
    sys.stderr.write(text[2:])
    return text
