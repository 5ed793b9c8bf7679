"""The facet engine's worker process (issues 10, 12, 13): it runs inside daemonic workers,
and it dies with its parent: no process of a killed command survives, and the command's
stdout reaches EOF at once."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import subprocess
import sys
import time

from conftest import read_to_eof

from stable_transport.cone import _INPROCESS_DIM, wrench_cone
from stable_transport.examples import block_row


def row_yaml(n: int, mu: float = 0.45) -> str:
    """``n`` 400 x 100 blocks in a row on an L fence, ``contacts: auto`` (issue 13)."""
    L = 400 * n
    parts = "\n".join(
        f"  - {{name: b{i}, polygon: [[{400 * i}, 0], [{400 * (i + 1)}, 0], "
        f"[{400 * (i + 1)}, 100], [{400 * i}, 100]], mass: 1.0, mu_support: 0.3}}"
        for i in range(n))
    return (f"name: {n} blocks in a row on an L fence\ngravity: 9810\n"
            f"pusher:\n  polygon: [[-50, -50], [{L + 50}, -50], [{L + 50}, 0], [0, 0], "
            f"[0, 100], [-50, 100]]\nparts:\n{parts}\ncontact_mu: {mu}\ncontacts: auto\n")


def _facets_in_worker(n: int):
    cone = wrench_cone(block_row(n))
    return cone.dim, cone.n_facets, cone.verification.ok, mp.current_process().daemon


def test_facets_inside_a_daemonic_pool_worker():
    """block_row(6) (dim 18) needs the out-of-process engine; a Pool worker is daemonic and
    may not fork multiprocessing children (the old engine failed there)."""
    assert wrench_cone(block_row(6), facets=False).dim > _INPROCESS_DIM
    with mp.get_context("fork").Pool(1) as pool:
        dim, facets, ok, daemon = pool.apply_async(_facets_in_worker, (6,)).get(timeout=300)
    assert daemon and ok and (dim, facets) == (18, 2009)


def _children(pid: int) -> list[int]:
    out = []
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                with open(f"/proc/{d}/stat") as f:
                    stat = f.read()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(d))
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_sigterm_kills_the_facet_worker(tmp_path):
    """``classify`` on 12 blocks in a row (the exact facets take minutes); SIGTERM after
    the worker started: the worker is gone within a second and stdout reaches EOF."""
    f = tmp_path / "row12.yaml"
    f.write_text(row_yaml(12))
    env = dict(os.environ, STABLE_TRANSPORT_CACHE=str(tmp_path / "cache"))
    proc = subprocess.Popen([sys.executable, "-m", "stable_transport", "classify", str(f),
                             "--translate", "60"], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, env=env)
    try:
        worker = None
        t_end = time.monotonic() + 20
        while worker is None and time.monotonic() < t_end and proc.poll() is None:
            for c in _children(proc.pid):
                with open(f"/proc/{c}/cmdline", "rb") as fh:
                    if b"_nmz_worker" in fh.read():
                        worker = c
            time.sleep(0.05)
        assert worker is not None, "the facet worker never started"
        time.sleep(0.5)
        proc.send_signal(signal.SIGTERM)
        t0 = time.monotonic()
        out = read_to_eof(proc.stdout, 30.0)  # EOF: nothing else holds the pipe open
        assert time.monotonic() - t0 < 3.0
        assert out == b""
        proc.wait(timeout=5)
        t_end = time.monotonic() + 3
        while _alive(worker) and time.monotonic() < t_end:
            time.sleep(0.05)
        assert not _alive(worker), "the facet worker survived its parent"
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_eight_part_row_and_chain_have_verified_facets_and_p_labels():
    """Issue 13's targets: 8 blocks in a row on an L fence (float cddlib failed in every row
    order) and the 8-block chain: verified exact facets, and rotations labelled P."""
    import numpy as np

    from stable_transport.cone import check_cone
    from stable_transport.examples import block_stack
    from stable_transport.labels import analyze
    from stable_transport.twist import cor_twist

    rng = np.random.default_rng(8)
    for make in (block_row, block_stack):
        a = make(8, mu=0.45)
        cone = wrench_cone(a)
        v = cone.verification
        assert v.ok and cone.n_facets == 18374 and check_cone(cone) is None, v
        assert v.max_violation <= 1e-9
        c = a.cms.mean(axis=0) + rng.uniform(-3000, 3000, (200, 2))
        res = analyze(a, cor_twist(c, rng.choice([-1.0, 1.0], 200)))
        assert res.note == "" and "P" in res.labels.tolist()
