"""What each documented input limit costs (docs/limits.md, "What the limits cost"): an input
at the limit is built in a temporary directory and the command or reader that takes it is run
in a child process; wall time and the peak resident memory of the child's whole process tree
(sampled every 0.2 s from /proc) are printed, with the load average.

    nice .venv/bin/python benchmarks/limits_cost.py [NAME ...]

Each case has a time cap (``timeout``); a capped case prints ``> cap``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXE = [sys.executable, "-m", "stable_transport"]


def _tree_rss(pid: int) -> int:
    """Resident memory (bytes) of ``pid`` and all its descendants."""
    kids: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            statm = (d / "statm").read_text().split()
        except OSError:
            continue
        kids.setdefault(int(fields[1]), []).append(int(d.name))
        rss[int(d.name)] = int(statm[1]) * os.sysconf("SC_PAGE_SIZE")
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss.get(p, 0)
        todo.extend(kids.get(p, ()))
    return total


def measure(argv, cap: float, env=None) -> tuple[float, int, int | None]:
    """Wall seconds, peak tree RSS (bytes) and exit status (None when capped)."""
    t0 = time.monotonic()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, **(env or {})}, cwd=ROOT)
    peak = 0
    while proc.poll() is None:
        peak = max(peak, _tree_rss(proc.pid))
        if time.monotonic() - t0 > cap:
            proc.kill()
            proc.wait()
            return time.monotonic() - t0, peak, None
        time.sleep(0.2)
    return time.monotonic() - t0, peak, proc.returncode


def _blocks(n: int, mu: float, chain: bool) -> str:
    """``n`` 10 x 10 blocks in a row: side by side on a flat fence, or a chain pushed from
    behind (every block leans on the one before it)."""
    w = 10
    pusher = ("[[-5, -5], [0, -5], [0, 15], [-5, 15]]" if chain
              else f"[[-5, -5], [{n * w + 5}, -5], [{n * w + 5}, 0], [-5, 0]]")
    parts = "".join(f"  - {{name: b{i}, polygon: [[{i * w}, 0], [{i * w + w}, 0], "
                    f"[{i * w + w}, 10], [{i * w}, 10]], mass: 1.0, mu_support: 0.3}}\n"
                    for i in range(n))
    return (f"name: {n} blocks\nunits: {{length: mm, mass: kg}}\ngravity: 9810\npusher:\n"
            f"  polygon: {pusher}\nparts:\n{parts}contact_mu: {mu}\ncontacts: auto\n")


def _polygon_part(k: int) -> str:
    """One k-vertex regular polygon part on a flat fence."""
    import math

    pts = ", ".join(f"[{100 * math.cos(2 * math.pi * i / k):.6f}, "
                    f"{100 + 100 * math.sin(2 * math.pi * i / k):.6f}]" for i in range(k))
    return ("name: polygon\nunits: {length: mm, mass: kg}\ngravity: 9810\npusher:\n"
            "  polygon: [[-150, -20], [150, -20], [150, 0], [-150, 0]]\nparts:\n"
            f"  - {{name: p, polygon: [{pts}], mass: 1.0, mu_support: 0.3}}\n"
            "contact_mu: 0.5\ncontacts: auto\n")


def cases(tmp: Path):
    base = (ROOT / "tests" / "scenario_texts.py").read_text()
    ns: dict = {}
    exec(base, ns)  # noqa: S102 - the tests' own scenario texts
    good = ns["BLOCK_ON_FENCE"]
    classify = ["classify", None, "--translate", "90"]

    def write(name, text):
        p = tmp / name
        p.write_text(text)
        return str(p)

    yield ("MAX_SCENARIO_BYTES: a 0.9 MB scenario (a 99,000-value sweep list)", 120,
           [*EXE, *_with(classify, write("big.yaml", good + "sweep:\n  vary:\n    - key: "
                                         "contact_mu\n      values: [" + ",".join(
                                             ["0.123456"] * 99_000) + "]\n"))])
    laughs = ["&a0 [" + ", ".join(["1"] * 15) + "]"]
    laughs += [f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 15) + "]" for i in range(1, 5)]
    yield ("MAX_YAML_NODES: an alias bomb of 813,000 expanded nodes (under the limit)", 120,
           [*EXE, *_with(classify, write("laughs.yaml", good + "description: x\nbomb: [" + ", "
                                         .join(laughs) + "]\n"))])
    for n, mu, chain in ((10, 0.5, False), (30, 0.5, False), (100, 0.0, False),
                         (100, 0.5, False), (30, 0.5, True), (100, 0.0, True),
                         (100, 0.5, True)):
        kind = "chain" if chain else "row"
        yield (f"MAX_PARTS: {n} blocks, {kind}, contact_mu {mu}", 300,
               [*EXE, *_with(classify, write(f"{kind}{n}_{mu}.yaml", _blocks(n, mu, chain)))])
    yield ("MAX_POLYGON_VERTICES: one 1,000-vertex part", 300,
           [*EXE, *_with(classify, write("poly.yaml", _polygon_part(1000)))])
    rows = 500_000
    yield (f"trajectory MAX_CSV_BYTES: a {rows}-row CSV read and checked", 300,
           [sys.executable, "-c", _csv_code(tmp / "t.csv", rows)])


def _with(argv, path):
    return [path if a is None else a for a in argv]


def _csv_code(path: Path, rows: int) -> str:
    return ("import numpy as np\n"
            "from stable_transport.trajectory import Trajectory, read_trajectory\n"
            f"t = Trajectory(start=np.zeros(3), twists=np.array([[1.0, 0, 0]]), "
            f"durations=np.array([{rows - 1} * 0.01]), labels=np.array(['P']), "
            "margins=np.array([1.0]), dt=0.01)\n"
            f"p = t.write_csv({str(path)!r})\n"
            "import os, time\n"
            "print(os.path.getsize(p))\n"
            "read_trajectory(p)\n")


def main(names) -> None:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        env = {"STABLE_TRANSPORT_CACHE": str(tmp / "cache"), "MPLBACKEND": "Agg"}
        for name, cap, argv in cases(tmp):
            if names and not any(n in name for n in names):
                continue
            wall, peak, rc = measure(argv, cap, env)
            load = os.getloadavg()[0]
            took = f"> {cap:.0f} s (capped)" if rc is None else f"{wall:.1f} s, exit {rc}"
            print(f"{name}: {took}, peak {peak / 2**20:.0f} MiB, load {load:.1f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
