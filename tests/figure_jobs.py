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
