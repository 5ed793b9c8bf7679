"""Attacks with trajectory "files" that are not files, and files without their metadata
(issue 20: High-4, Medium-11). ``simulate --trajectory`` and ``export`` refuse a FIFO (even one
nobody writes to: it used to hang for ever), a device (``/dev/zero`` and ``/dev/urandom`` were
read without bound: 2.5 GiB in 2 s), a directory or a socket, before reading a byte; every
read is bounded. A CSV without its ``#`` metadata line is refused for an assembly unless
``--force``.

The device and FIFO cases run in a child process with an address-space limit and a timeout, so
that the old behaviour (a hang, gigabytes) fails the test instead of the machine.
"""

from __future__ import annotations

import os
import resource
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from stable_transport.cli import main
from stable_transport.errors import ScenarioError
from stable_transport.trajectory import MAX_CSV_BYTES, read_bounded, read_trajectory

ROOT = Path(__file__).resolve().parents[1]
OPEN_FLOOR = ROOT / "scenarios" / "open_floor.yaml"
FRICTION = ROOT / "scenarios" / "friction_open_floor.yaml"
CHILD_TIMEOUT = 300  # seconds: a guard against the old hang, far above the run's real time


def _limited():  # the child may not allocate gigabytes (the old /dev/zero read)
    resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))


def _child(*argv: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    env.pop("STABLE_TRANSPORT_DEBUG", None)
    try:
        return subprocess.run([sys.executable, "-m", "stable_transport", *argv], env=env,
                              capture_output=True, text=True, timeout=CHILD_TIMEOUT,
                              preexec_fn=_limited, cwd=ROOT, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        pytest.fail(f"stable-transport {' '.join(argv)} did not end in {CHILD_TIMEOUT} s")


@pytest.fixture
def fifo(tmp_path) -> Path:
    p = tmp_path / "t.csv"
    os.mkfifo(p)
    return p


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_read_trajectory_refuses_devices(device):
    """In a child process with a memory limit: the old reader filled all memory."""
    code = ("from stable_transport.errors import ScenarioError\n"
            "from stable_transport.trajectory import read_trajectory\n"
            "try:\n"
            f"    read_trajectory({device!r})\n"
            "except ScenarioError as err:\n"
            "    print(err)\n")
    try:
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=CHILD_TIMEOUT, preexec_fn=_limited, cwd=ROOT)
    except subprocess.TimeoutExpired:
        pytest.fail(f"reading {device} did not end in {CHILD_TIMEOUT} s")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "a device, not a regular file" in r.stdout, r.stdout


def test_read_trajectory_refuses_a_fifo_without_writer(fifo):
    """Opened without blocking and refused on fstat: never waited on."""
    with pytest.raises(ScenarioError, match="FIFO"):
        read_trajectory(fifo)


def test_read_trajectory_refuses_directories_and_sockets(tmp_path):
    with pytest.raises(ScenarioError, match="a directory"):
        read_trajectory(tmp_path)
    path = tmp_path / "s.sock"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        with pytest.raises(ScenarioError, match="cannot read|socket"):
            read_trajectory(path)


def test_reads_are_bounded(tmp_path):
    p = tmp_path / "big.csv"
    with open(p, "wb") as fh:
        fh.truncate(MAX_CSV_BYTES + 1)  # sparse: no disk used
    with pytest.raises(ScenarioError, match="more than"):
        read_trajectory(p)
    q = tmp_path / "small.bin"
    q.write_bytes(b"x" * 100)
    assert read_bounded(str(q), 100) == b"x" * 100
    with pytest.raises(ScenarioError, match="more than"):
        read_bounded(str(q), 99)


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom", "fifo"])
def test_cli_refuses_non_regular_trajectories(device, fifo, tmp_path):
    path = str(fifo) if device == "fifo" else device
    for argv in (["export", path, "--scenario", str(OPEN_FLOOR), "--format", "tum", "--out",
                  str(tmp_path / "x.tum")],
                 ["simulate", str(OPEN_FLOOR), "--trajectory", path]):
        r = _child(*argv)
        assert r.returncode == 2, (argv, r.stderr[-2000:])
        err = r.stderr.strip()
        assert len(err.splitlines()) == 1 and "Traceback" not in err, err
        assert path in err and "not a regular file" in err, err
    assert not (tmp_path / "x.tum").exists()


def test_no_metadata_no_replay(tmp_path, capsys):
    """Medium-11: a CSV planned for open_floor with its metadata line deleted was replayed on
    friction_open_floor (exit 0, no warning). Now: refused naming --force; with --force it is
    used; with its metadata line it is refused as another assembly's."""
    plan = tmp_path / "plan"
    assert main(["plan", str(OPEN_FLOOR), "--out", str(plan), "--planner", "rrt",
                 "--time-limit", "60", "--seed", "1", "--steps", "1000"]) == 0
    capsys.readouterr()
    tagged = plan / "trajectory.csv"
    bare = tmp_path / "bare.csv"
    bare.write_text("".join(ln for ln in tagged.read_text().splitlines(keepends=True)
                            if not ln.startswith("#")))
    from stable_transport.scenario import load_scenario

    other = load_scenario(FRICTION).assembly
    with pytest.raises(ScenarioError, match="no metadata line.*--force"):
        read_trajectory(bare, assembly=other)
    with pytest.raises(ScenarioError, match="another assembly"):
        read_trajectory(tagged, assembly=other)
    assert read_trajectory(bare, assembly=other, force=True).assembly_hash is None
    assert read_trajectory(bare).assembly_hash is None  # no assembly to check against

    out = tmp_path / "x.json"
    base = ["export", str(bare), "--scenario", str(OPEN_FLOOR), "--format", "json", "--out",
            str(out)]
    assert main(base) == 2
    err = capsys.readouterr().err.strip()
    assert "bare.csv" in err and "--force" in err and len(err.splitlines()) == 1, err
    assert not out.exists()
    assert main([*base, "--force"]) == 0, capsys.readouterr().err
    assert out.is_file()
    # simulate refuses it before any simulation
    assert main(["simulate", str(FRICTION), "--trajectory", str(bare)]) == 2
    err = capsys.readouterr().err.strip()
    assert "no metadata line" in err and len(err.splitlines()) == 1, err
