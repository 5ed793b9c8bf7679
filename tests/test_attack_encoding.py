"""Output encodings (issue 20 Low-3): with ``PYTHONIOENCODING=ascii`` and a non-ASCII scenario
name, ``map`` wrote its files and then exited 1 with an internal error (UnicodeEncodeError on
the summary). Characters the stream cannot encode are escaped instead."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_map_with_an_ascii_terminal_and_a_non_ascii_name(tmp_path):
    text = (ROOT / "scenarios" / "block_friction.yaml").read_text()
    lines = [("name: bl\u00f6ck \u2014 \u00fc" if ln.startswith("name:") else ln)
             for ln in text.splitlines()]
    sc = tmp_path / "uni.yaml"
    sc.write_text("\n".join(lines) + "\n", encoding="utf-8")
    env = dict(os.environ, PYTHONIOENCODING="ascii", MPLBACKEND="Agg",
               STABLE_TRANSPORT_CACHE=str(tmp_path / "cache"))
    env.pop("STABLE_TRANSPORT_DEBUG", None)
    run = subprocess.run([sys.executable, "-m", "stable_transport", "map", str(sc), "--out",
                          str(tmp_path / "out"), "--resolution", "200"], capture_output=True,
                         env=env, timeout=600, cwd=ROOT)
    assert run.returncode == 0, run.stderr.decode("ascii", "replace")
    assert run.stdout.startswith(b"bl\\xf6ck \\u2014 \\xfc: "), run.stdout[:200]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "cor_map.png", "map.csv", "sphere.png"]
