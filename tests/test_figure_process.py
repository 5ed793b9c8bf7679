"""The forked figure processes of ``map`` (issue 13, one-second maps): figures drawn in parallel
in other processes, byte-identical PNGs to drawing in process, failures reported and drawn
again in process, and no process left behind however the parent's drawing ends."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import said

from stable_transport import figure_process
from stable_transport.figure_process import FigureProcess, parallel_figures_available

ROOT = Path(__file__).resolve().parents[1]
JOBS = "figure_jobs"  # tests/figure_jobs.py: text "figures" that record who drew them

def _stop_tqdm_monitor() -> None:
    """An earlier test's progress bar may have left tqdm's monitor thread running in this
    process; with another thread running, no figure process is forked (by design)."""
    tqdm = sys.modules.get("tqdm")
    monitor = getattr(getattr(tqdm, "tqdm", None), "monitor", None)
    if monitor is not None:
        monitor.exit()
        tqdm.tqdm.monitor = None


@pytest.fixture
def forks():
    _stop_tqdm_monitor()
    if not parallel_figures_available():
        threads = sorted(t.name for t in threading.enumerate())
        pytest.skip(f"figures are drawn in process here (platform {sys.platform}, "
                    f"threads {threads})")


needs_fork = pytest.mark.usefixtures("forks")


def _env(base=None, **extra) -> dict:
    """The environment of a child Python that imports this checkout."""
    env = dict(os.environ if base is None else base, **extra)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    return env


def _python(code: str) -> str:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=_env(), check=True, timeout=300).stdout


def _gone(pid: int) -> bool:
    """Whether ``pid`` runs no more: ended, or a zombie (killed, waiting to be reaped; an
    orphan's zombie waits for init, however late that comes on a busy machine)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            return f.read().rsplit(b")", 1)[1].split()[0] in (b"Z", b"X")
    except (OSError, IndexError):
        return True  # ended meanwhile


@needs_fork
def test_two_figures_are_drawn_at_once_in_two_other_processes(tmp_path):
    a, b = tmp_path / "a.txt", tmp_path / "b.txt"
    with FigureProcess(JOBS) as figures:
        child = figures.pid
        assert figures.draw([("pid_figure", ("first",), {}, str(a)),
                             ("pid_figure", (), {"text": "second"}, str(b))]), figures.error
        assert not figures.active
    pid_a, parent_a, text_a = a.read_text().split()
    pid_b, parent_b, text_b = b.read_text().split()
    assert (text_a, text_b) == ("first", "second")
    assert int(pid_a) == child and int(parent_a) == os.getpid()
    assert int(parent_b) == child and pid_b != pid_a  # the child's own child drew the second
    assert _gone(child) and _gone(int(pid_b))


@needs_fork
def test_a_failing_figure_is_reported_and_the_caller_can_draw_again(tmp_path):
    with FigureProcess(JOBS) as figures:
        ok = figures.draw([("pid_figure", (), {}, str(tmp_path / "a.txt")),
                           ("failing_figure", (), {}, str(tmp_path / "b.txt"))])
    assert not ok
    assert figures.error == "failing_figure: its process ended with status 1"
    with FigureProcess(JOBS) as figures:
        assert not figures.draw([("failing_figure", (), {}, str(tmp_path / "c.txt"))])
    assert figures.error == "failing_figure: ValueError: this figure cannot be drawn"


@needs_fork
def test_a_crashed_figure_process_is_reported(tmp_path):
    with FigureProcess(JOBS) as figures:
        assert not figures.draw([("pid_figure", (), {}, str(tmp_path / "a.txt")),
                                 ("crashing_figure", (), {}, str(tmp_path / "b.txt"))])
    assert figures.error == f"crashing_figure: its process ended with status -{signal.SIGKILL}"
    with FigureProcess(JOBS) as figures:
        assert not figures.draw([("crashing_figure", (), {}, str(tmp_path / "c.txt"))])
    assert figures.error == "the figure process ended without a reply"


@needs_fork
def test_an_interrupted_draw_leaves_no_figure_process(tmp_path):
    """A signal's exception while the figures are drawn (SIGINT, SIGTERM in the CLI) stops the
    child and the child's own children before draw() returns: nothing writes into the staging
    directory after the parent has removed it."""
    pids = [tmp_path / "a.pid", tmp_path / "b.pid"]

    def interrupt(signum, frame):
        if all(p.exists() and p.read_text() for p in pids):
            signal.setitimer(signal.ITIMER_REAL, 0)  # once
            raise KeyboardInterrupt

    figures = FigureProcess(JOBS)
    child = figures.pid
    assert child is not None
    old = signal.signal(signal.SIGALRM, interrupt)
    try:
        signal.setitimer(signal.ITIMER_REAL, 0.2, 0.2)  # until both figures are being drawn
        with pytest.raises(KeyboardInterrupt):
            figures.draw([("slow_figure", (str(p),), {}, str(tmp_path / f"{p.stem}.txt"))
                          for p in pids])
            pytest.fail("draw() returned")  # pragma: no cover
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert not figures.active and _gone(child)
    assert all(_gone(int(p.read_text())) for p in pids)
    assert not list(tmp_path.glob("*.txt"))


@needs_fork
def test_a_second_ctrl_c_while_stopping_still_leaves_no_process(tmp_path):
    """The first Ctrl-C ends draw(); the second arrives while the figure processes are being
    stopped (they are in a long C call, so they take a moment): it is held back until they
    are reaped, then raised, still inside draw()."""
    pids = [tmp_path / "a.pid", tmp_path / "b.pid"]
    raised = []

    def interrupt(signum, frame):
        raised.append(time.monotonic())
        raise KeyboardInterrupt

    figures = FigureProcess(JOBS)
    child = figures.pid
    old = signal.signal(signal.SIGINT, interrupt)
    sender = threading.Thread(target=_two_interrupts, args=(pids,))
    try:
        sender.start()
        with pytest.raises(KeyboardInterrupt):
            figures.draw([("busy_figure", (str(p),), {}, str(tmp_path / f"{p.stem}.txt"))
                          for p in pids])
        sender.join()
        time.sleep(0.05)  # a signal still pending would be raised here, outside draw()
    finally:
        sender.join()
        signal.signal(signal.SIGINT, old)
    assert len(raised) == 2
    assert not figures.active and _gone(child)
    assert all(_gone(int(p.read_text())) for p in pids)
    assert not list(tmp_path.glob("*.txt"))


def _two_interrupts(pids) -> None:
    end = time.monotonic() + 60
    while time.monotonic() < end and not all(p.exists() and p.read_text() for p in pids):
        time.sleep(0.005)
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)
    os.kill(os.getpid(), signal.SIGINT)


@needs_fork
def test_what_the_figure_processes_say_reaches_stderr_only_when_drawing(tmp_path, capfd):
    with FigureProcess(JOBS) as figures:
        assert figures.draw([("noisy_figure", ("first",), {}, str(tmp_path / "a.txt")),
                             ("noisy_figure", ("second",), {}, str(tmp_path / "b.txt"))])
    err = capfd.readouterr().err
    assert sorted(err.splitlines()) == ["and straight to fd 2", "and straight to fd 2",
                                        "first", "second"]
    FigureProcess(JOBS).close()  # asked for nothing: says nothing
    assert capfd.readouterr().err == ""


@needs_fork
def test_two_figures_writing_at_once_never_mix_within_a_line(tmp_path, capfd):
    """Each figure writes half a line, waits until the other has written its half, then ends
    its line: forwarded line by line, one process's output after the other's, never
    ``fisecrst``."""
    marks = [str(tmp_path / "a.mark"), str(tmp_path / "b.mark")]
    with FigureProcess(JOBS) as figures:
        assert figures.draw([("half_line_figure", ("first", marks[0], marks[1]), {},
                              str(tmp_path / "a.txt")),
                             ("half_line_figure", ("second", marks[1], marks[0]), {},
                              str(tmp_path / "b.txt"))]), figures.error
    assert sorted(capfd.readouterr().err.splitlines()) == ["first", "second"]


@needs_fork
def test_no_fork_or_no_pickle_means_figures_drawn_in_process(tmp_path, monkeypatch):
    with FigureProcess(JOBS) as figures:
        child = figures.pid
        assert not figures.draw([("pid_figure", (lambda: 0,), {}, str(tmp_path / "a.txt"))])
    assert figures.error.startswith("a figure job cannot be sent")
    assert _gone(child) and not figures.active

    def no_fork():
        raise BlockingIOError(11, "Resource temporarily unavailable")

    monkeypatch.setattr(figure_process.os, "fork", no_fork)
    figures = FigureProcess(JOBS)
    assert not figures.active and "Resource temporarily unavailable" in figures.error
    from stable_transport import cli

    out = tmp_path / "out"
    assert cli.main(["map", str(ROOT / "scenarios" / "block_frictionless.yaml"), "--out",
                     str(out)]) == 0  # drawn in process
    assert sorted(p.name for p in out.iterdir()) == ["cor_map.png", "map.csv", "sphere.png"]


@needs_fork
def test_a_figure_process_given_nothing_to_draw_just_ends():
    figures = FigureProcess(JOBS)
    child = figures.pid
    figures.close()
    assert _gone(child) and not figures.active
    assert not figures.draw([("pid_figure", (), {}, "unused.txt")])  # closed: draw in process


def test_where_figures_are_drawn_in_process(monkeypatch):
    monkeypatch.setenv("STABLE_TRANSPORT_SERIAL_FIGURES", "1")
    assert not parallel_figures_available() and not FigureProcess(JOBS).active
    monkeypatch.delenv("STABLE_TRANSPORT_SERIAL_FIGURES")
    monkeypatch.setattr(figure_process.sys, "platform", "darwin")  # fork without exec: unsafe
    assert not parallel_figures_available()
    monkeypatch.undo()
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()  # another Python thread: a fork could copy a lock it holds
    try:
        assert not parallel_figures_available()
    finally:
        stop.set()
        thread.join()


def _map(out: Path, cache: Path, **env) -> subprocess.CompletedProcess:
    environment = _env(STABLE_TRANSPORT_CACHE=str(cache), MPLBACKEND="Agg", **env)
    return subprocess.run([sys.executable, "-m", "stable_transport", "map",
                           str(ROOT / "scenarios" / "paper_fig9.yaml"), "--out", str(out),
                           "--margin"], capture_output=True, text=True, env=environment,
                          check=True, timeout=300)


@needs_fork
def test_bad_input_is_one_line_even_when_matplotlib_has_something_to_say(tmp_path):
    """With no writable home, matplotlib warns on import and makes a temporary config
    directory. A ``map`` that fails on its input prints its one line only (as when the
    figures are drawn in process, which is never reached), and no run leaves the temporary
    directory behind."""
    home, tmp = tmp_path / "home-is-a-file", tmp_path / "tmp"
    home.write_text("")
    tmp.mkdir()
    env = {k: v for k, v in os.environ.items()
           if k not in ("MPLCONFIGDIR", "XDG_CONFIG_HOME", "XDG_CACHE_HOME")}
    env = _env(env, HOME=str(home), TMPDIR=str(tmp), MPLBACKEND="Agg",
               STABLE_TRANSPORT_CACHE=str(tmp_path / "cache"))
    cmd = [sys.executable, "-m", "stable_transport", "map",
           str(ROOT / "scenarios" / "paper_fig9.yaml"), "--out", str(tmp_path / "out")]
    bad = subprocess.run(cmd + ["--resolution", "1e-3"], capture_output=True, text=True,
                         env=env, timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.splitlines()) == 1, bad.stderr
    good = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=300)
    serial = subprocess.run(cmd, capture_output=True, text=True, timeout=300,
                            env=dict(env, STABLE_TRANSPORT_SERIAL_FIGURES="1"))
    assert good.returncode == serial.returncode == 0, good.stderr
    assert "Matplotlib" in serial.stderr  # what it says, said once either way
    assert good.stderr.count("Matplotlib created a temporary") == \
        serial.stderr.count("Matplotlib created a temporary") == 1
    assert [p.name for p in tmp.iterdir() if p.name.startswith("matplotlib-")] == []


def test_map_figures_are_byte_identical_drawn_in_parallel_or_in_process(tmp_path):
    cache = tmp_path / "cache"
    _map(tmp_path / "parallel", cache)
    _map(tmp_path / "serial", cache, STABLE_TRANSPORT_SERIAL_FIGURES="1")
    for name in ("map.csv", "cor_map.png", "sphere.png"):
        assert (tmp_path / "parallel" / name).read_bytes() == \
            (tmp_path / "serial" / name).read_bytes(), name


@needs_fork
@pytest.mark.skipif(not Path("/proc/self/cmdline").exists(), reason="needs /proc")
def test_sigterm_while_drawing_leaves_no_process_of_the_run(tmp_path):
    out, cache = tmp_path / "out", tmp_path / "cache"
    _map(tmp_path / "warm", cache)  # the cone is cached: the run reaches its figures fast
    env = _env(STABLE_TRANSPORT_CACHE=str(cache), MPLBACKEND="Agg")
    proc = subprocess.Popen([sys.executable, "-m", "stable_transport", "map",
                             str(ROOT / "scenarios" / "paper_fig9.yaml"), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    end = time.monotonic() + 60
    while not (out.exists() and any(p.name.startswith(".staging-") for p in out.iterdir())):
        assert proc.poll() is None and time.monotonic() < end, said(proc)
        time.sleep(0.001)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    left = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if str(out).encode() in (entry / "cmdline").read_bytes():
                    left.append(entry.name)
            except OSError:  # the process ended meanwhile
                pass
    assert left == []
    assert not out.exists() or not any(out.iterdir())  # nothing written, no staging left


def test_the_package_imports_nothing_heavy_until_a_name_is_used():
    """``import stable_transport`` and the command line's module load no numpy (``map`` forks
    its figure process first); every exported name still resolves."""
    code = ("import sys, stable_transport, stable_transport.cli; "
            "print(sorted(k for k in ('numpy', 'matplotlib', 'scipy', 'highspy', 'shapely') "
            "if k in sys.modules))")
    assert _python(code).strip() == "[]"
    import stable_transport

    for name in stable_transport.__all__:
        assert getattr(stable_transport, name) is not None, name
    assert set(stable_transport.__all__) <= set(dir(stable_transport))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = stable_transport.nope


def test_uniqueness_can_be_patched_like_any_attribute():
    from unittest import mock

    import stable_transport

    real = stable_transport.uniqueness
    with mock.patch("stable_transport.uniqueness", lambda *args: "patched"):
        assert stable_transport.uniqueness() == "patched"
    assert stable_transport.uniqueness is real


def test_uniqueness_stays_the_function_after_its_submodule_is_imported():
    code = ("import stable_transport.uniqueness, stable_transport as st; "
            "from stable_transport import uniqueness; "
            "from stable_transport.uniqueness import Uniqueness, uniqueness as f; "
            "print(st.uniqueness is f is uniqueness, callable(f), Uniqueness.__name__)")
    assert _python(code).split() == ["True", "True", "Uniqueness"]


def test_a_configuration_directory_made_before_matplotlib_says_where_is_removed(tmp_path):
    """A stop inside matplotlib's ``__init__``, after its ``mkdtemp`` and before it could say
    where the directory is, left it behind (once, in a clean-clone CI at load 2.4). The
    figure process now notes every ``matplotlib-*`` directory as it is made, and removes what
    it noted, whether or not matplotlib got as far as ``get_configdir``."""
    code = (
        "import os, sys, tempfile\n"
        "from stable_transport import figure_process as fp\n"
        "fp._record_matplotlib_temporary_dirs()\n"
        "made = tempfile.mkdtemp(prefix='matplotlib-')\n"
        "other = tempfile.mkdtemp(prefix='someone-else-')\n"
        "assert 'matplotlib' not in sys.modules\n"
        "fp._remove_matplotlib_temporary_dir()\n"
        "print(os.path.exists(made), os.path.exists(other))\n")
    env = _env(dict(os.environ), TMPDIR=str(tmp_path))
    got = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120, check=True)
    assert got.stdout.split() == ["False", "True"], got.stderr
    assert [p.name for p in tmp_path.iterdir()][0].startswith("someone-else-")


def test_a_fork_while_a_figure_process_waits_does_not_hold_its_pipes(tmp_path):
    """A second figure process, or a fork-context pool, forked while the first waited for its
    jobs kept the write end of the first's jobs pipe: the first never saw the end of its jobs
    and ``draw`` waited for its reply forever. Every forked child now closes this process's
    ends of the live figure processes' pipes (``os.register_at_fork``)."""
    code = (
        "import multiprocessing as mp, sys\n"
        "from stable_transport.figure_process import FigureProcess\n"
        "a = FigureProcess('figure_jobs')\n"
        "if not a.active:\n"
        "    print('in-process'); sys.exit()\n"
        "b = FigureProcess('figure_jobs')\n"
        "pool = mp.get_context('fork').Pool(1)\n"
        f"ok = a.draw([('pid_figure', ('first',), {{}}, {str(tmp_path / 'a.txt')!r})])\n"
        f"ok_b = b.draw([('pid_figure', ('second',), {{}}, {str(tmp_path / 'b.txt')!r})])\n"
        "pool.terminate(); pool.join()\n"
        "print(ok, ok_b, a.error, b.error)\n")
    env = _env(dict(os.environ))
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "tests"), env["PYTHONPATH"]])
    got = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120)
    assert got.returncode == 0, got.stderr
    if got.stdout.strip() == "in-process":
        pytest.skip("figures are drawn in process here")
    assert got.stdout.split() == ["True", "True", "None", "None"], got.stderr
    assert (tmp_path / "a.txt").read_text().endswith("first")
    assert (tmp_path / "b.txt").read_text().endswith("second")
