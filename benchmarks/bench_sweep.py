"""Benchmark of sweeps on Dask (issue 10): speed-up of 2 worker processes over one process on
the bundled fixture-design sweep (scenarios/sweep_fixture_fig9.yaml), and the per-variant cost.

Run: ``python benchmarks/bench_sweep.py [--scenario FILE ...] [--repeat N] [--stock-dask]``
(prints figures and ratios; not a test). ``--whole`` times what a user sees instead: the
whole ``stable-transport sweep`` command in a fresh process with ``--workers 1``, ``2`` and
``auto``, on a 6-variant cut of the study and on the study (:func:`whole_command`).
Otherwise every configuration evaluates the same variants under the same conditions, and its
set-up is timed apart from the variants:

* one process (no Dask): a fresh process (spawned, like a Dask worker), which imports the
  evaluation and runs ``metrics.warm_up`` before the clock starts (the same warm-up as a
  worker's), then evaluates every variant in turn. Twice: with the BLAS library's default
  threads (OpenBLAS: one per core, unless the environment says otherwise) and with one
  BLAS thread (threadpoolctl), the setting of every Dask worker and of the CLI;
* Dask: the embedded cluster of ``sweep`` (``engine.dask_client``) with 1 and 2 worker
  processes; the cluster start-up (worker processes, imports, the warm-up plugin) is
  printed apart from the variants' wall time.

Each configuration starts from an empty on-disk cache and a fresh process (no in-memory
memo survives from an earlier run), and the best of ``--repeat`` runs is kept. The headline
ratio is the wall time of the FASTER of the two single-process configurations over that of
2 workers (target >= 1.7 on a 2-core machine). The CPU critical path (the busiest
process's CPU seconds) is what a quiet machine's wall-clock figures approach; the load
average is printed because other processes depress wall-clock speed-ups.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from distributed import get_task_stream  # noqa: E402

from stable_transport.scenario import load_scenario  # noqa: E402
from stable_transport.sweep import engine, evaluate, expand_variants  # noqa: E402
from stable_transport.sweep.runner import tasks_for  # noqa: E402

ENV = dict(os.environ)
"""The environment this benchmark started with: a LocalCluster's nannies write Dask's
``pre-spawn-environ`` into this process's environment, which the next single-process child
would inherit; it is restored before every child starts."""


def _fresh_cache() -> None:
    os.environ["STABLE_TRANSPORT_CACHE"] = tempfile.mkdtemp(prefix="bench-sweep-cache-")


def _blas_threads() -> int:
    from threadpoolctl import threadpool_info

    return max((i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"),
               default=0)


def _serial_child(tasks, one_thread: bool, metrics) -> dict:
    """In a fresh process: warm up, then every variant in turn on the clock."""
    import contextlib

    from threadpoolctl import threadpool_limits

    from stable_transport.sweep.metrics import warm_up

    limit = threadpool_limits(1, user_api="blas") if one_thread else contextlib.nullcontext()
    with limit:
        warm_up(metrics)
        threads = _blas_threads()
        started = time.perf_counter()  # CLOCK_MONOTONIC: comparable with the parent's
        c = time.process_time()
        results = [evaluate(t) for t in tasks]
        wall, cpu = time.perf_counter() - started, time.process_time() - c
    return {"started": started, "wall": wall, "cpu": cpu, "results": results,
            "threads": threads}


def serial(tasks, one_thread: bool, metrics) -> dict:
    """Every variant in one fresh process, one after the other: start-up (spawn, imports,
    warm-up) s, wall s, CPU s of the variants, results, BLAS threads."""
    os.environ.clear()
    os.environ.update(ENV)
    _fresh_cache()
    t0 = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=ctx) as pool:
        out = pool.submit(_serial_child, tasks, one_thread, metrics).result()
    out["startup"] = out["started"] - t0
    return out


def on_dask(tasks, workers: int, metrics, stock: bool = False) -> dict:
    """The same tasks on the embedded cluster of ``workers`` processes: start-up s (cluster,
    imports, warm-up plugin), wall s of the variants, CPU s of the busiest worker during
    them, results. ``stock``: with Dask's own nanny environment (MALLOC_TRIM_THRESHOLD_)."""
    os.environ.clear()
    os.environ.update(ENV)
    _fresh_cache()
    t0 = time.perf_counter()
    results = []
    config = engine.EMBEDDED_CONFIG
    if stock:  # Dask's default pre-spawn-environ (engine.EMBEDDED_CONFIG unsets one entry)
        engine.EMBEDDED_CONFIG = {k: v for k, v in config.items() if "pre-spawn" not in k}
    try:
        with engine.dask_client(None, workers, metrics) as client:
            trim = set(client.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_").values())
            cpu0 = client.run(time.process_time)
            started = time.perf_counter()
            with get_task_stream(client) as stream:
                engine.run_tasks(client, tasks, lambda task, r: results.append(r))
            wall = time.perf_counter() - started
            cpu1 = client.run(time.process_time)
    finally:
        engine.EMBEDDED_CONFIG = config
    busiest = max(cpu1[w] - cpu0[w] for w in cpu0)
    per = {w: [0, 0.0] for w in cpu0}  # tasks, seconds computing (task stream)
    for rec in stream.data:
        for ss in rec.get("startstops", ()):
            if ss["action"] == "compute":
                per.setdefault(rec["worker"], [0, 0.0])
                per[rec["worker"]][0] += 1
                per[rec["worker"]][1] += ss["stop"] - ss["start"]
    workers_line = "; ".join(f"{n} variants in {sec:.2f} s, {cpu1[w] - cpu0[w]:.2f} s CPU"
                             for w, (n, sec) in sorted(per.items(), key=lambda x: -x[1][1]))
    return {"startup": started - t0, "wall": wall, "cpu": busiest, "results": results,
            "trim": trim, "workers": workers_line}


def _load() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg())


def bench(path: str, repeat: int, stock: bool) -> None:
    sc = load_scenario(path)
    variants = expand_variants(sc)
    tasks = tasks_for(sc, variants)
    metrics = sc.sweep.metrics
    print(f"{sc.name} ({Path(path).name}): {len(variants)} variants, {os.cpu_count()} cores; "
          f"load average before: {_load()}")
    # configurations in rounds (a slow spell of the machine hits every one alike); the best
    # (least wall time) of each is kept
    configs = [("one", False), ("one", True), ("dask", (1, False)), ("dask", (2, False))]
    configs += [("dask", (2, True))] if stock else []
    runs: dict = {c: [] for c in configs}
    for _ in range(repeat):
        for kind, arg in configs:
            runs[kind, arg].append(serial(tasks, arg, metrics) if kind == "one" else
                                   on_dask(tasks, *arg[:1], metrics, arg[1]))
    best = {c: min(rs, key=lambda r: r["wall"]) for c, rs in runs.items()}
    single = {one: best["one", one] for one in (False, True)}
    reference = {x["id"]: x["values"] for x in single[True]["results"]}
    for one in (False, True):
        r = single[one]
        times = sorted(x["eval_time"] for x in r["results"])
        ok = sum(x["status"] == "ok" for x in r["results"])
        what = ("1 BLAS thread" if one else
                f"default BLAS threads ({r['threads']}: "
                f"{'OPENBLAS_NUM_THREADS' if 'OPENBLAS_NUM_THREADS' in ENV else 'one per core'})")
        print(f"one process (no Dask), {what}: {r['wall']:.2f} s wall, {r['cpu']:.2f} s CPU "
              f"for the variants (+ {r['startup']:.2f} s start-up: spawn, imports, warm-up); "
              f"per variant {r['wall'] / len(tasks):.3f} s wall on average (median "
              f"{statistics.median(times):.3f} s, max {times[-1]:.3f} s; {ok} ok, "
              f"{len(tasks) - ok} invalid or failed)")
    same_blas = {x["id"]: x["values"] for x in single[False]["results"]} == reference
    print(f"  metrics identical with default and one BLAS thread: {same_blas}")
    for kind, arg in configs[2:]:
        n, st = arg
        r = best[kind, arg]
        assert sorted(x["id"] for x in r["results"]) == sorted(t.id for t in tasks)
        same = {x["id"]: x["values"] for x in r["results"]} == reference
        trim = ", ".join(sorted(str(t) for t in r["trim"]))
        label = (f" with Dask's stock nanny environment (MALLOC_TRIM_THRESHOLD_={trim})"
                 if st else "")
        print(f"Dask, {n} worker process{'es' if n > 1 else ''}{label}: {r['wall']:.2f} s wall "
              f"for the variants (+ {r['startup']:.2f} s cluster start-up: worker processes, "
              f"imports, warm-up), busiest worker {r['cpu']:.2f} s CPU; metrics identical to "
              f"one process: {same}\n  per worker: {r['workers']}")
    two, one_worker = best["dask", (2, False)], best["dask", (1, False)]
    faster = min(single, key=lambda one: single[one]["wall"])
    name = {True: "1 BLAS thread", False: "default BLAS threads"}
    print(f"speed-up of 2 workers over one process: {single[faster]['wall'] / two['wall']:.2f}x "
          f"wall (target >= 1.7x), against the faster of the two single-process "
          f"configurations ({name[faster]}, {single[faster]['wall']:.2f} s); against "
          f"{name[not faster]} {single[not faster]['wall'] / two['wall']:.2f}x; over 1 Dask "
          f"worker {one_worker['wall'] / two['wall']:.2f}x")
    print(f"CPU critical path (what a quiet machine's wall-clock speed-up approaches): one "
          f"process with 1 BLAS thread {single[True]['cpu']:.2f} s / busiest of 2 workers "
          f"{two['cpu']:.2f} s = {single[True]['cpu'] / two['cpu']:.2f}x (default BLAS "
          f"threads: {single[False]['cpu']:.2f} s of CPU for the same variants)")
    print(f"load average after: {_load()}")


def six_variants(directory: Path) -> Path:
    """The Fig. 9 study cut to 6 variants: its first two pushers (the paper's L, a short
    floor) at its three pushing frictions."""
    import yaml

    data = yaml.safe_load((ROOT / "scenarios" / "sweep_fixture_fig9.yaml").read_text())
    for axis in data["sweep"]["vary"]:
        if axis["key"] == "pusher.polygon":
            axis["values"] = axis["values"][:2]
    path = directory / "sweep_six.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def whole_command(paths, repeat: int, configs=("1", "2", "auto")) -> None:
    """``stable-transport sweep`` as a user runs it: a fresh process per run, from an empty
    cache, timed from before the process starts to its end (``--workers 1``, ``2`` and
    ``auto``), interleaved in rounds; prints every run, the median and best per
    configuration and the load average."""
    import subprocess

    exe = Path(sys.executable).with_name("stable-transport")
    for path in paths:
        sc = load_scenario(path)
        n = len(expand_variants(sc))
        times: dict = {c: [] for c in configs}
        chosen: dict = {c: set() for c in configs}
        loads = [_load()]
        for _ in range(repeat):
            for c in configs:
                with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
                    env = dict(ENV, STABLE_TRANSPORT_CACHE=str(Path(tmp) / "cache"))
                    t0 = time.perf_counter()
                    r = subprocess.run([str(exe), "sweep", str(path), "--out",
                                        str(Path(tmp) / "out"), "--workers", c], env=env,
                                       capture_output=True, text=True)
                    dt = time.perf_counter() - t0
                    assert r.returncode in (0, 1), r.stderr
                    times[c].append(dt)
                    first = r.stdout.splitlines()[0]
                    what = first.split(" s ", 1)[1] if " s " in first else first
                    chosen[c].add(what.split(". The whole command")[0])
            loads.append(_load())
        print(f"{sc.name} ({Path(path).name}): {n} variants, whole command (fresh process, "
              f"empty cache), {repeat} runs each; load average {' / '.join(loads)}")
        for c in configs:
            ts = times[c]
            print(f"  --workers {c}: median {statistics.median(ts):.2f} s, best {min(ts):.2f} s "
                  f"(runs: {', '.join(f'{t:.2f}' for t in ts)}); engine: "
                  f"{'; '.join(sorted(chosen[c]))}")
        one = statistics.median(times["1"])
        print("  speed-up over --workers 1 (medians): " + ", ".join(
            f"--workers {c} {one / statistics.median(times[c]):.2f}x" for c in configs[1:]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--whole", action="store_true",
                    help="time the whole command instead (fresh stable-transport processes, "
                         "--workers 1, 2 and auto) on a 6-variant cut of the Fig. 9 study and "
                         "on the study itself")
    ap.add_argument("--scenario", nargs="+",
                    default=[str(ROOT / "scenarios" / "sweep_fixture_fig9.yaml")])
    ap.add_argument("--repeat", type=int, default=1, help="runs per configuration (best kept)")
    ap.add_argument("--stock-dask", action="store_true",
                    help="also run 2 workers with Dask's own nanny environment "
                         "(MALLOC_TRIM_THRESHOLD_=65536), which sweep's cluster drops")
    args = ap.parse_args()
    if args.whole:
        with tempfile.TemporaryDirectory() as tmp:
            whole_command([six_variants(Path(tmp)), *args.scenario], args.repeat)
        return
    for i, path in enumerate(args.scenario):
        if i:
            print()
        bench(path, args.repeat, args.stock_dask)


if __name__ == "__main__":
    main()
