"""``--out`` renamed and recreated mid-run (issue 20 Medium-12): run A locked its directory,
the name was moved away and a new directory (locked by run B) made under it; A wrote into B's
directory and both reported success. The lock is on the directory, and an output set goes
only into the directory that was locked: A is refused, B's directory untouched."""

from __future__ import annotations

import fcntl
import os

import pytest

from stable_transport.errors import UsageError
from stable_transport.outputs import hold_output_dir, output_set


def test_output_set_refuses_a_recreated_out(tmp_path):
    out = tmp_path / "out"
    with hold_output_dir(out):  # run A's hold, for its whole run
        (out / "a.txt").write_text("A's old file\n")
        os.rename(out, tmp_path / "moved")  # mid-run: the name moved away ...
        out.mkdir()  # ... and a new directory made under it, locked by run B
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            with pytest.raises(UsageError, match="moved or replaced"):
                with output_set(out, ("a.txt", "b.txt")) as stage:
                    (stage / "a.txt").write_text("A's new file\n")
            assert sorted(p.name for p in out.iterdir()) == []  # B's directory untouched
        finally:
            os.close(fd)
    assert (tmp_path / "moved" / "a.txt").read_text() == "A's old file\n"
    assert out.is_dir()  # B's (empty) directory is not removed by A's clean-up


def test_output_set_refuses_an_out_moved_away(tmp_path):
    out = tmp_path / "out"
    with hold_output_dir(out):
        os.rename(out, tmp_path / "moved")
        with pytest.raises(UsageError, match="moved or replaced"):
            with output_set(out, ("a.txt",)) as stage:
                (stage / "a.txt").write_text("new\n")
    assert list((tmp_path / "moved").iterdir()) == []


def test_moved_mid_set_writes_into_the_locked_directory_or_nothing(tmp_path):
    """The name changes while the set is staged: the move-in is refused (nothing lands in the
    new directory under the name), and the stage is removed."""
    out = tmp_path / "out"
    with hold_output_dir(out):
        with pytest.raises(UsageError, match="moved or replaced"):
            with output_set(out, ("a.txt",)) as stage:
                (stage / "a.txt").write_text("new\n")
                os.rename(out, tmp_path / "moved")
                out.mkdir()
        assert list(out.iterdir()) == []
        assert [p.name for p in (tmp_path / "moved").iterdir()] == []


def test_an_unmoved_out_still_gets_its_set(tmp_path):
    out = tmp_path / "out"
    with hold_output_dir(out):
        (out / "b.txt").write_text("stale\n")
        with output_set(out, ("a.txt", "b.txt")) as stage:
            (stage / "a.txt").write_text("new\n")
    assert sorted(p.name for p in out.iterdir()) == ["a.txt"]
    assert (out / "a.txt").read_text() == "new\n"


def test_a_directory_at_an_output_name_moves_nothing_in(tmp_path):
    """Medium-5 at the output set: a directory where one produced file goes refuses the whole
    set before any file is moved in (it used to fail on that rename, after the others)."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a\n")
    (out / "b.gif").mkdir()
    with pytest.raises(UsageError, match=r"b\.gif is a directory"):
        with output_set(out, ("a.txt", "b.gif", "c.html")) as stage:
            (stage / "a.txt").write_text("new a\n")
            (stage / "b.gif").write_text("new b\n")
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.gif"]
    assert (out / "a.txt").read_text() == "old a\n"


def test_plan_animate_with_path_gif_a_directory_leaves_the_old_set(tmp_path, capsys):
    """Medium-5: ``plan --animate`` with ``path.gif`` a directory exited 1 and left new
    ``trajectory.csv`` and ``path.png`` beside the old ``path.html``."""
    from conftest import shipped_path

    from stable_transport.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "path.html").write_text("old html\n")
    (out / "trajectory.csv").write_text("old csv\n")
    (out / "path.gif").mkdir()
    rc = main(["plan", str(shipped_path("open_floor")), "--out", str(out), "--seed", "1",
               "--steps", "1000", "--time-limit", "60", "--animate", "--planner", "rrt"])
    err = capsys.readouterr().err.strip()
    assert rc == 2, err
    assert len(err.splitlines()) == 1 and "path.gif is a directory" in err, err
    assert sorted(p.name for p in out.iterdir()) == ["path.gif", "path.html", "trajectory.csv"]
    assert (out / "trajectory.csv").read_text() == "old csv\n"


@pytest.mark.parametrize("kind", ["fifo", "symlink"])
def test_a_staging_marker_that_is_not_a_file_is_never_waited_on(tmp_path, kind):
    """A ``.staging-*`` directory whose marker is a FIFO made the next run's clean-up of stale
    stages wait for a writer forever (the marker was read like a file); one whose marker is a
    symbolic link was followed. Neither is a stage of ours: it stays, and the set moves in."""
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "out"
    odd = out / ".staging-999999-x"
    odd.mkdir(parents=True)
    mark = odd / ".stable-transport-stage"
    if kind == "fifo":
        os.mkfifo(mark)
    else:
        (tmp_path / "elsewhere").write_text("stable-transport staging 999999 0\n")
        mark.symlink_to(tmp_path / "elsewhere")
    code = ("import sys\nfrom stable_transport.outputs import output_set\n"
            "with output_set(sys.argv[1], ('a.txt',)) as stage:\n"
            "    (stage / 'a.txt').write_text('new')\n")
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [
        str(root), os.environ.get("PYTHONPATH")])))
    run = subprocess.run([sys.executable, "-c", code, str(out)], capture_output=True,
                         text=True, env=env, timeout=120)
    assert run.returncode == 0, run.stderr
    assert (out / "a.txt").read_text() == "new"
    assert odd.is_dir()  # the user's, not ours: left alone
