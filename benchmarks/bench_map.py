"""Whole-process benchmark of ``stable-transport map`` (issue 13: under 1 s warm).

Runs the real command as a fresh process ``--runs`` times with the wrench cone already on
disk (a private cache directory, warmed by one untimed run), and prints the median and
minimum wall time and the CPU time (user + sys of the process and its figure processes),
interleaved with the same command drawing its figures in process
(``STABLE_TRANSPORT_SERIAL_FIGURES=1``), and their ratio. Then runs an instrumented child
the same number of times to split the work of one process (figures drawn in process) into
interpreter start-up, imports, labelling (scenario, cached cone, adaptive COR grid, sphere
points) and figures (CSV, both PNGs), and reports which heavy modules that imported. Prints
the machine's load average: wall times on a loaded machine are inflated; compare CPU times
or re-run on a quiet machine.

    python benchmarks/bench_map.py [--scenario scenarios/paper_fig9.yaml] [--runs 7]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from stable_transport.cli import MAP_FILES, map_settings, write_map_csv, _load_with_cone
from stable_transport.plotting import plot_cor_map, plot_sphere, save_figure
from stable_transport.twist_map import cor_map, sphere_points
import tqdm  # noqa: F401  (cmd_map's progress bar)
t1 = time.perf_counter()
scenario = _load_with_cone(sys.argv[1])
s = map_settings(scenario)
m = cor_map(scenario.assembly, region=s.get("region"), resolution=s.get("resolution"))
sphere = sphere_points(m, s.get("length_scale"))
t2 = time.perf_counter()
out = sys.argv[2]
write_map_csv(m, f"{out}/map.csv")
save_figure(plot_cor_map(m, scenario.assembly, units="units", title=scenario.name),
            f"{out}/cor_map.png")
save_figure(plot_sphere(sphere, title=scenario.name), f"{out}/sphere.png")
t3 = time.perf_counter()
heavy = sorted({k.split(".")[0] + ("." + k.split(".")[1] if k.startswith("scipy.") else "")
                for k in sys.modules
                if k.startswith(("scipy.", "mujoco", "ompl", "cdd", "highspy", "mpl_toolkits"))})
print(json.dumps({"imports": t1 - t0, "labelling": t2 - t1, "figures": t3 - t2,
                  "cors": int(len(m.label)), "heavy": heavy}))
"""


def _env(cache: str) -> dict:
    env = dict(os.environ, STABLE_TRANSPORT_CACHE=cache, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _timed(cmd: list[str], env: dict) -> tuple[float, float, str]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, res.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper_fig9.yaml"))
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        env = _env(str(Path(tmp) / "cache"))
        cli = [py, "-m", "stable_transport", "map", args.scenario, "--out"]
        print(f"load average before: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} CPUs")
        _timed(cli + [str(Path(tmp) / "warm")], env)  # computes and caches the cone
        start = [_timed([py, "-c", "pass"], env)[:2] for _ in range(args.runs)]
        serial_env = dict(env, STABLE_TRANSPORT_SERIAL_FIGURES="1")
        runs, serial = [], []
        for k in range(args.runs):  # interleaved, so that both see the same machine
            runs.append(_timed(cli + [str(Path(tmp) / f"run{k}")], env)[:2])
            serial.append(_timed(cli + [str(Path(tmp) / f"serial{k}")], serial_env)[:2])
        parts = []
        for k in range(args.runs):
            out = Path(tmp) / f"split{k}"
            out.mkdir()
            wall, cpu, text = _timed([py, "-c", CHILD, args.scenario, str(out)], env)
            parts.append(json.loads(text.strip().splitlines()[-1]) | {"wall": wall})
        med = statistics.median
        print(f"scenario {Path(args.scenario).name}: {parts[0]['cors']} CORs, "
              f"{args.runs} runs, cone cached on disk")
        for label, rows in (("whole command", runs), ("  figures in process", serial)):
            print(f"  {label:<21} wall median {med(w for w, _ in rows):.3f} s "
                  f"(min {min(w for w, _ in rows):.3f}), CPU median "
                  f"{med(c for _, c in rows):.3f} s")
        print(f"  speed-up of the figure processes: "
              f"{med(w for w, _ in serial) / med(w for w, _ in runs):.2f}x (medians)")
        print("split of one process, figures drawn in process:")
        print(f"  python start-up     wall median {med(w for w, _ in start):.3f} s")
        for key in ("imports", "labelling", "figures"):
            print(f"  {key:<19} wall median {med(p[key] for p in parts):.3f} s")
        print(f"  heavy modules imported: {', '.join(parts[0]['heavy']) or 'none'}")
        print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")


if __name__ == "__main__":
    main()
