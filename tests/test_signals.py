"""Signals and concurrent runs, with real processes (issue 12): SIGINT and SIGTERM during
``map`` and ``plan`` (while computing and while the output set is written) exit 130 / 143 with
the one line "interrupted", and leave the complete old output set or the complete new one,
never a mix, and no temporary files; a second ``plan`` into the same ``--out`` is refused at
once."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import said

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
MAP_FILES = ("map.csv", "cor_map.png", "sphere.png")
PLAN_FILES = ("trajectory.csv", "path.png")

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")


def _start(argv, cache: Path) -> subprocess.Popen:
    env = dict(os.environ, STABLE_TRANSPORT_CACHE=str(cache), MPLBACKEND="Agg",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "stable_transport", *map(str, argv)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def _wait_for(pred, proc: subprocess.Popen, timeout: float = 60.0) -> bool:
    """Poll ``pred`` every millisecond until it holds (True) or the process ends (False)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.001)
    raise AssertionError("timed out waiting")


def _old_set(out: Path, names) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    old = {n: f"old {n}\n".encode() for n in names}
    for n, data in old.items():
        (out / n).write_bytes(data)
    return old


def _assert_one_set(out: Path, names, old: dict, cache: Path) -> str:
    """The directory holds exactly the old set or a complete new one; no temporary files."""
    present = sorted(p.name for p in out.iterdir())
    assert present == sorted(names), present  # no .staging-*, nothing missing or extra
    is_old = [(out / n).read_bytes() == old[n] for n in names]
    mix = dict(zip(names, is_old, strict=True))
    assert all(is_old) or not any(is_old), f"a mix of two runs: {mix}"
    if cache.exists():
        assert [p.name for p in cache.iterdir() if p.name.startswith(".")] == []
    return "old" if all(is_old) else "new"


def _finish(proc: subprocess.Popen) -> tuple[int, str, str]:
    out, err = proc.communicate(timeout=120)
    return proc.returncode, out, err


def _staging(out: Path):
    return lambda: any(p.name.startswith(".staging-") for p in out.iterdir())


def _cached(cache: Path, prefix: str):
    return lambda: cache.exists() and any(p.name.startswith(prefix) for p in cache.iterdir()
                                          if not p.name.startswith("."))


@pytest.mark.parametrize(("sig", "when"), [(signal.SIGINT, "computing"),
                                           (signal.SIGTERM, "writing")])
def test_map_interrupted(sig, when, tmp_path):
    out, cache = tmp_path / "out", tmp_path / "cache"
    old = _old_set(out, MAP_FILES)
    proc = _start(["map", SCENARIOS / "paper_fig9.yaml", "--out", out], cache)
    ready = _cached(cache, "cone-") if when == "computing" else _staging(out)
    assert _wait_for(ready, proc), said(proc)
    proc.send_signal(sig)
    rc, stdout, err = _finish(proc)
    assert rc == 128 + sig, (rc, err)
    assert err.strip().splitlines() == [f"stable-transport: interrupted{_name(sig)}"], err
    assert _assert_one_set(out, MAP_FILES, old, cache) == "old"


def _cornered(tmp_path: Path) -> Path:
    """A query SST cannot answer: the start faces a corner of the workspace (the footprint
    could back out, so the free-space search finds the goal reachable; every certified motion
    pushes into the walls), so ``--planner sst`` searches the whole limit."""
    maps = str(ROOT / "benchmarks" / "maps")
    if maps not in sys.path:
        sys.path.insert(0, maps)
    import convert

    path = tmp_path / "cornered.yaml"
    path.write_text(convert.ASSEMBLY.format(name="cornered") + (
        "planning:\n  workspace: [[0, 0], [240, 150]]\n  obstacles: []\n"
        "  start: [18, 26, -131]\n  goal: [180, 100, 0]\n"
        "  goal_tolerance: {position: 3, angle: 10}\n  speed: {linear: 7, angular: 20}\n"
        "  time_limit: 60\n  seed: 1\n"))
    return path


@pytest.mark.parametrize(("sig", "when"), [(signal.SIGINT, "planning"),
                                           (signal.SIGTERM, "planning"),
                                           (signal.SIGTERM, "writing")])
def test_plan_interrupted(sig, when, tmp_path):
    """``planning``: signalled once the control set is cached, on a query the run would
    search for the whole limit (it lands in the start-up or the search; the signal inside
    OMPL's own loop is the next test's); ``writing``: while the output set is staged."""
    out, cache = tmp_path / "out", tmp_path / "cache"
    old = _old_set(out, PLAN_FILES)
    if when == "planning":
        argv = ["plan", _cornered(tmp_path), "--planner", "sst", "--out", out,
                "--time-limit", "60"]
        ready = _cached(cache, "control_set-")
    else:
        # a step budget, not a short limit: at load 8 a 0.3 s run sometimes found nothing,
        # and the signal then landed in its own (empty) set, rightly moved in whole
        argv = ["plan", SCENARIOS / "open_floor.yaml", "--out", out, "--seed", "1",
                "--steps", "2000"]
        ready = _staging(out)
    proc = _start(argv, cache)
    assert _wait_for(ready, proc), said(proc)
    proc.send_signal(sig)
    rc, stdout, err = _finish(proc)
    assert rc == 128 + sig, (rc, err)
    assert err.strip().splitlines() == [f"stable-transport: interrupted{_name(sig)}"], err
    assert _assert_one_set(out, PLAN_FILES, old, cache) == "old"


def _name(sig) -> str:
    return "" if sig == signal.SIGINT else f" ({signal.Signals(sig).name})"


def test_second_plan_into_the_same_out_is_refused_at_once(tmp_path):
    """Two real ``plan`` processes, one ``--out``: the second is refused with one line while
    the first still runs (it holds the directory's lock from its start)."""
    out, cache = tmp_path / "out", tmp_path / "cache"
    first = _start(["plan", SCENARIOS / "blocked_goal.yaml", "--out", out, "--time-limit", "30"],
                   cache)

    def locked() -> bool:
        if not out.is_dir():
            return False
        fd = os.open(out, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        finally:
            os.close(fd)  # (releases the lock if we got it)
        return False

    try:
        assert _wait_for(locked, first), said(first)
        t0 = time.monotonic()
        second = _start(["plan", SCENARIOS / "open_floor.yaml", "--out", out], cache)
        rc, stdout, err = _finish(second)
        assert rc == 2 and stdout == ""
        assert len(err.strip().splitlines()) == 1 and "another stable-transport run" in err
        assert "--out" in err
        assert first.poll() is None  # refused while the first one still runs
        assert time.monotonic() - t0 < 60
    finally:
        first.send_signal(signal.SIGTERM)
        rc, _, err = _finish(first)
    assert rc == 143, err
    assert not out.exists() or [p.name for p in out.iterdir()] == []


def test_signals_are_held_back_and_never_lost():
    """In-process: a signal inside ``signals_blocked`` is raised when the block ends (even when
    another thread received it); one whose exception a finalizer swallowed is remembered and
    raised by ``raise_if_interrupted`` (output sets call it before moving files in)."""
    import threading
    import weakref

    from stable_transport import outputs
    from stable_transport.errors import Interrupted

    with outputs.signals_raise():
        done = []
        with pytest.raises(Interrupted) as exc:
            with outputs.signals_blocked():
                t = threading.Thread(target=os.kill, args=(os.getpid(), signal.SIGTERM))
                t.start()
                t.join()
                time.sleep(0.05)  # the handler has run (in the main thread) by now
                done.append(True)
        assert done == [True] and exc.value.signum == signal.SIGTERM
        outputs.handled()

        class Thing:
            pass

        thing = Thing()
        weakref.finalize(thing, os.kill, os.getpid(), signal.SIGINT)
        try:
            del thing  # the handler runs inside the finalizer: its exception is swallowed
            time.sleep(0.05)
            swallowed = True
        except KeyboardInterrupt:  # (or, on some Python versions, it runs just after it)
            swallowed = False
        assert outputs.interrupted() == signal.SIGINT
        if swallowed:
            with pytest.raises(KeyboardInterrupt):
                outputs.raise_if_interrupted()
        outputs.handled()
        assert outputs.interrupted() is None
    assert signal.getsignal(signal.SIGTERM) is not outputs._on_signal


@pytest.mark.parametrize("debug", ["", "1"])
def test_an_interrupted_run_ends_with_one_line_whatever_finalizers_say(debug):
    """A signal may strike inside a library's Python code and leave an object half-built
    (seen once: numba's kernel loading, then llvmlite's ``__del__`` at exit): what finalizers
    say after an interruption is not printed, unless STABLE_TRANSPORT_DEBUG asks for it."""
    code = (
        "import signal, sys\n"
        "from stable_transport import cli\n"
        "from stable_transport.errors import Interrupted\n"
        "class HalfBuilt:\n"
        "    def __del__(self):\n"
        "        raise AttributeError('half-built')\n"
        "keep = HalfBuilt()\n"
        "def interrupted(args):\n"
        "    raise Interrupted(signal.SIGTERM)\n"
        "cli.cmd_classify = interrupted\n"
        f"sys.exit(cli.main(['classify', {str(SCENARIOS / 'paper_fig9.yaml')!r}, "
        "'--translate', '0']))\n")
    env = dict(os.environ, STABLE_TRANSPORT_DEBUG=debug,
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120)
    assert run.returncode == 128 + signal.SIGTERM, run.stderr
    lines = run.stderr.strip().splitlines()
    assert lines[0] == "stable-transport: interrupted (SIGTERM)"
    if debug:
        assert any("half-built" in line for line in lines), lines
    else:
        assert lines == ["stable-transport: interrupted (SIGTERM)"]


# --- issue 20: signals during start-up (Medium-3, Medium-4) and at random times ---------------

def _console(argv, cache: Path) -> subprocess.Popen:
    """The installed ``stable-transport`` script (its entry point is what runs first)."""
    exe = Path(sys.executable).with_name("stable-transport")
    env = dict(os.environ, STABLE_TRANSPORT_CACHE=str(cache), MPLBACKEND="Agg")
    env.pop("STABLE_TRANSPORT_DEBUG", None)
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "stable_transport"]
    return subprocess.Popen([*cmd, *map(str, argv)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


def _caught(pid: int) -> int:
    """The mask of signals the process has handlers for (``SigCgt`` in /proc), 0 if gone."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    line = next((ln for ln in text.splitlines() if ln.startswith("SigCgt:")), "SigCgt: 0")
    return int(line.split()[1], 16)


def _maps(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return ""


def _bit(sig) -> int:
    return 1 << (int(sig) - 1)


_HANDLED = _bit(signal.SIGTERM) | _bit(signal.SIGHUP)
LINUX = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc")


def _until_handlers(proc: subprocess.Popen, check_order: bool = False) -> bool:
    """Poll until the process handles SIGTERM and SIGHUP (True) or ends (False). With
    ``check_order``: fail if numpy's extension was mapped while they were not handled yet (the
    maps are read before the mask, so a numpy seen there was loaded before the handlers).
    False too after 120 s (a runner that started the tests with these signals blocked)."""
    end = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < end:
        maps = _maps(proc.pid) if check_order else ""
        mask = _caught(proc.pid)
        if mask & _HANDLED == _HANDLED:
            return True
        assert "_multiarray_umath" not in maps, (
            "numpy was imported before the SIGTERM/SIGHUP handlers were installed")
        time.sleep(0.0005)
    return False


@LINUX
def test_handlers_are_installed_before_heavy_imports(tmp_path):
    """Medium-3: SIGTERM or SIGHUP in the first ~0.5 s ended the run silently, Ctrl-C printed a
    KeyboardInterrupt traceback: the handlers went in after numpy and the classifier were
    imported. They come first now; a signal right after they are in (while the libraries are
    still being imported) ends the run with the one line."""
    for sig in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):
        proc = _console(["classify", SCENARIOS / "paper_fig9.yaml", "--translate", "90"],
                        tmp_path / "cache")
        try:
            assert _until_handlers(proc, check_order=True), said(proc)
            proc.send_signal(sig)
        finally:
            rc, out, err = _finish(proc)
        if rc == 0:  # finished before the signal landed (a very fast machine)
            assert out.strip() in ("P", "I", "U") and err == "", (out, err)
            continue
        assert rc == 128 + sig, (sig, rc, err)
        assert err.strip().splitlines() == [f"stable-transport: interrupted{_name(sig)}"], err


def test_a_signal_turned_into_another_error_is_reported_as_the_interruption():
    """Medium-4: SIGHUP during ``import mujoco`` came back as ``ImportError: initialization
    failed`` (the library converts the handler's exception): "internal error", exit 1. An error
    after a signal is reported as that signal now."""
    code = (
        "import os, signal, sys\n"
        "from stable_transport import cli\n"
        "def simulate(args):\n"
        "    try:\n"
        "        os.kill(os.getpid(), signal.SIGHUP)\n"
        "        for _ in range(10**7):\n"
        "            pass\n"
        "    except BaseException:\n"
        "        raise ImportError('initialization failed') from None\n"
        "cli.cmd_simulate = simulate\n"
        f"sys.exit(cli.main(['simulate', {str(SCENARIOS / 'open_floor.yaml')!r}, "
        "'--translate', '0']))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("STABLE_TRANSPORT_DEBUG", None)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120)
    assert run.returncode == 128 + signal.SIGHUP, run.stderr
    assert run.stderr.strip().splitlines() == ["stable-transport: interrupted (SIGHUP)"]


@LINUX
@pytest.mark.parametrize("seed", range(6))
def test_signals_at_random_times(seed, tmp_path):
    """The harness: a random signal at a random moment of a random command's run, from just
    after start-up on. Whatever the moment: the one line and 128 + the signal, or a normal
    end; never a traceback, an internal error or a silent death; no staging left behind."""
    import random

    rng = random.Random(seed)
    sig = rng.choice([signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
    out = tmp_path / "out"
    command = rng.choice([
        ["classify", SCENARIOS / "paper_fig9.yaml", "--translate", "90"],
        ["map", SCENARIOS / "block_friction.yaml", "--out", out, "--resolution", "200"],
        ["plan", SCENARIOS / "open_floor.yaml", "--out", out, "--planner", "rrt", "--steps",
         "1000", "--seed", "1", "--time-limit", "60"],
    ])
    proc = _console(command, tmp_path / "cache")
    try:
        handled = _until_handlers(proc)
        if handled:
            delay = rng.uniform(0, 1.5)
            end = time.monotonic() + delay
            while proc.poll() is None and time.monotonic() < end:
                time.sleep(0.001)
            if proc.poll() is None:
                proc.send_signal(sig)
    finally:
        rc, stdout, err = _finish(proc)
    assert rc >= 0, f"killed by signal {-rc} without a word: {err}"
    assert "Traceback" not in err and "internal error" not in err, err
    if rc == 0:
        assert stdout.strip(), err  # a normal end says what it did
    else:
        assert rc == 128 + sig, (rc, err)
        if err == "":  # the signal came after the run had reported (interpreter shutdown)
            assert stdout.strip(), "ended by the signal without a word"
        else:
            assert err.strip().splitlines() == [f"stable-transport: interrupted{_name(sig)}"], err
    if out.exists():
        assert not [p.name for p in out.iterdir() if p.name.startswith(".staging-")]


def test_a_signal_after_the_run_has_reported_ends_with_its_status():
    """After the command has printed its answer, the entry point's handler stays installed:
    a signal during interpreter shutdown ends the process with 128 + n and the output
    flushed, not with Python's default (a traceback or a silent death)."""
    code = ("import os, signal\n"
            "import stable_transport._start as start\n"
            "start._DONE = True\n"
            "signal.signal(signal.SIGTERM, start._raise)\n"
            "print('answer')\n"
            "os.kill(os.getpid(), signal.SIGTERM)\n"
            "print('never')\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         timeout=120)
    assert (run.returncode, run.stdout, run.stderr) == (143, "answer\n", "")


def _classify_through_the_entry_point(prelude: str) -> subprocess.CompletedProcess:
    """``classify paper_fig9.yaml --translate 90`` through ``_start.main`` in a fresh
    interpreter, after ``prelude`` (Python source; ``start`` is the entry point's module)."""
    code = ("import atexit, os, signal, sys, _signal\n"
            "import stable_transport._start as start\n" + prelude +
            "sys.argv = ['stable-transport', 'classify', sys.argv[1], '--translate', '90']\n"
            "sys.exit(start.main())\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("STABLE_TRANSPORT_DEBUG", None)
    return subprocess.run([sys.executable, "-c", code, str(SCENARIOS / "paper_fig9.yaml")],
                          capture_output=True, text=True, env=env, timeout=120)


def test_a_signal_the_moment_the_last_handler_is_in_gives_the_one_line():
    """A SIGHUP delivered right as the entry point's last handler went in (a preemption there
    at load 2.5) escaped as a ``_start._Early`` traceback, exit 1: the handlers were installed
    before the ``try`` that reports the interruption. The signal is sent from inside the
    installing call here, so it lands at that exact moment on every run."""
    run = _classify_through_the_entry_point(
        "class Shim:\n"
        "    def __getattr__(self, name):\n"
        "        return getattr(_signal, name)\n"
        "    def signal(self, sig, handler):\n"
        "        old = _signal.signal(sig, handler)\n"
        "        if sig == _signal.SIGHUP:\n"
        "            os.kill(os.getpid(), sig)\n"
        "        return old\n"
        "start._signal = Shim()\n")
    assert run.returncode == 128 + signal.SIGHUP, run.stderr
    assert run.stderr.strip().splitlines() == ["stable-transport: interrupted (SIGHUP)"]


def test_a_signal_in_the_last_moments_of_shutdown_is_ignored_not_a_silent_death():
    """At load, a SIGHUP during the interpreter's shutdown killed the run without a word (exit
    -1): Python puts its handlers back to the default as it shuts down. The entry point's last
    atexit step ignores the three signals; a signal sent after it (from a callback registered
    before the entry point's, so run after it) changes nothing: the run's status, its output
    whole."""
    run = _classify_through_the_entry_point(
        "def late():\n"
        "    os.kill(os.getpid(), signal.SIGHUP)\n"
        "    print('after the signal', flush=True)\n"
        "atexit.register(late)\n")
    assert (run.returncode, run.stderr) == (0, ""), run
    lines = run.stdout.split()
    assert lines[0] in ("P", "I", "U") and "after the signal" in run.stdout


def test_ctrl_c_inside_a_string_exec_still_exits_130(tmp_path):
    """CPython marks a KeyboardInterrupt of exactly the built-in class that ends a string
    ``exec``/``eval`` (``collections.namedtuple``'s, numba's while it loads kernels) as
    unhandled even when it is caught, and under ``python -m`` then ends the process by SIGINT
    after it reported (exit -2: ``test_plan_interrupted[2-planning]`` in 3 of 200 runs,
    signalled 0.27-0.37 s after the control set was cached). The handlers of
    :func:`stable_transport.outputs.signals_raise` raise their own subclass
    (:class:`stable_transport.errors.CtrlC`), which CPython does not mark."""
    (tmp_path / "ctrl_c_in_exec.py").write_text(
        "import sys\n"
        "from stable_transport.outputs import signals_raise\n"
        "status = 0\n"
        "with signals_raise():\n"
        "    try:\n"
        "        exec('import os, signal\\nos.kill(os.getpid(), signal.SIGINT)\\n'\n"
        "             'for _ in range(10 ** 8):\\n    pass\\n')\n"
        "    except KeyboardInterrupt:\n"
        "        status = 130\n"
        "sys.exit(status)\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "ctrl_c_in_exec"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 130, (proc.returncode, proc.stderr)


OMPL_LOOP = """\
import os, signal, sys, time, traceback
from stable_transport.outputs import signals_raise
from stable_transport.planners.plan import plan
from stable_transport.scenario import load_scenario

scenario = load_scenario(sys.argv[1])
sent = []

def progress(elapsed, limit, best, bound, steps):  # called from OMPL's termination check
    if not sent:
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

with signals_raise():
    try:
        plan(scenario, planner="sst", time_limit=60, seed=1, progress=progress)
    except KeyboardInterrupt as err:
        names = [f.name for f in traceback.extract_tb(err.__traceback__)]
        print(type(err).__name__, time.perf_counter() - sent[0], *names)
        sys.exit(130)
sys.exit(1)
"""


def test_a_signal_inside_ompls_search_stops_it_and_is_raised_once_it_returned(tmp_path):
    """SIGINT while OMPL's C++ loop runs (from its termination check, where the planner's
    progress is reported): the handler only records it (``outputs.signals_deferred``), the
    termination check stops the search at once, and the interruption is raised when OMPL has
    returned (raising inside the loop unwinds through C++ and crashed the process)."""
    script = tmp_path / "ompl_loop.py"
    script.write_text(OMPL_LOOP)
    env = dict(os.environ, STABLE_TRANSPORT_CACHE=str(tmp_path / "cache"), MPLBACKEND="Agg",
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, str(script), str(_cornered(tmp_path))], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 130, (proc.returncode, proc.stdout, proc.stderr)
    kind, seconds, *frames = proc.stdout.split()
    assert kind == "CtrlC" and frames[-1] == "_raise_for", frames
    assert "signals_deferred" in frames and "solve" in frames, frames
    assert float(seconds) < 30, seconds  # stopped by the signal, not by the 60 s limit
