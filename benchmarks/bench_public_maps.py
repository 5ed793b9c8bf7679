"""Benchmark of the planner on public maps (issue 22): ``benchmarks/maps/*.yaml``.

Each map (converted by ``benchmarks/maps/convert.py`` from OMPL.app, Bench-MR and MovingAI; the
sources are cited in each file's header) is planned with each planner the ``plan`` command
offers (its ``--planner`` choices, read from the command line's parser) and each seed, as a
user would: ``stable-transport plan MAP --planner P --seed S --time-limit L --json --out DIR``
in a fresh process (``python -m stable_transport``), one at a time by default (``--jobs 1``:
parallel runs would share the two cores and spoil the timing). Every trajectory found is
checked by the independent checker (``benchmarks/check_trajectory.py``: swept polygons at
<= 0.25 length units against the obstacles and the workspace, twists in the certified cone,
turn radii).

Per run: found, checker verdict, the reported ratio to the lower bound, the first-solution
time, the timed part as the program reports it (``planning_time``: the part ``--time-limit``
bounds) and the whole command's wall time, and the heading range of the path. A **loop** is a
path whose unwrapped heading ``theta_0 + integral of w dt`` spans more than 360 degrees
(a full turn). For a map whose header says ``# Expect: no plan.``, success is the answer "no
plan" (exit status 1), and its time is the whole command's.

Per map and planner the table gives: runs, success (found and passed the checker; for the
no-plan map: answered no plan), median ratio, median first-solution time, median and maximum
timed part over the limit (and how many runs exceeded it), median whole-command time, loops,
checker failures. The load average is printed at the start and the end (and written with
the table). Runs are appended to a JSON-lines file as they finish (``--runs``), and
``--report FILE`` rebuilds the table from such a file without running anything.

    nice python benchmarks/bench_public_maps.py --quick            # seeds 1-3, 5 s
    nice python benchmarks/bench_public_maps.py --seeds 1-5 --time-limit 10 \\
        --maps bugtrap,maze --planners sst,kpiece1 --runs runs.jsonl --out table.md
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import datetime as dt
import json
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAPS = ROOT / "benchmarks" / "maps"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import check_trajectory as ct  # noqa: E402

QUICK_SEEDS = "1-3"
QUICK_LIMIT = 5.0


def suite_maps(folder: Path = MAPS) -> list[Path]:
    """The suite's scenario files (or another folder's), sorted by name."""
    return sorted(folder.glob("*.yaml"))


def expects_plan(path: Path) -> bool:
    """False for a map whose header says ``# Expect: no plan.``."""
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        if line.lower().startswith("# expect:"):
            return "no plan" not in line.lower()
    return True


def cli_planners() -> tuple[str, ...]:
    """The ``plan --planner`` choices of the command line (whatever the code offers now)."""
    from stable_transport.cli import build_parser  # noqa: PLC0415

    parser = build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices["plan"]._actions:
                if "--planner" in sub.option_strings:
                    return tuple(sub.choices)
    raise RuntimeError("the plan command has no --planner option")


def parse_seeds(text: str) -> list[int]:
    """``"1-20"``, ``"1,4,7"`` or a count ``"5"`` (seeds 1-5)."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if "-" in part:
            a, b = part.split("-", 1)
            seeds.extend(range(int(a), int(b) + 1))
        elif "," not in text and part.isdigit():
            seeds.extend(range(1, int(part) + 1))
        else:
            seeds.append(int(part))
    return seeds


def run_one(scenario: Path, planner: str, seed: int, limit: float) -> dict:
    """One ``plan`` command in a fresh process; its JSON, wall time and the checker's verdict."""
    rec = {"map": scenario.stem, "planner": planner, "seed": seed, "limit": limit,
           "expect_plan": expects_plan(scenario)}
    with tempfile.TemporaryDirectory(prefix="bench-maps-") as d:
        cmd = [sys.executable, "-m", "stable_transport", "plan", str(scenario), "--planner",
               planner, "--seed", str(seed), "--time-limit", f"{limit:g}", "--json",
               "--out", str(Path(d) / "out")]
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT,
                                  timeout=max(120.0, 4 * limit + 120.0))
            rec["status"] = proc.returncode
            out, err = proc.stdout, proc.stderr
        except subprocess.TimeoutExpired:
            rec["status"] = "timeout"
            out, err = "", "killed after the benchmark's timeout"
        rec["wall"] = time.perf_counter() - t0
        js = next((json.loads(ln) for ln in reversed(out.splitlines())
                   if ln.startswith("{")), None)
        rec["found"] = bool(js and js.get("found"))
        if js and not js.get("found"):
            rec["fail_status"], rec["message"] = js.get("status"), js.get("message")
        elif not js:
            rec["message"] = (err.strip().splitlines() or ["(no output)"])[-1][:300]
        if js:  # a failure's JSON may carry timing too (then it is used)
            for k in ("duration", "lower_bound", "ratio", "planning_time", "search_time",
                      "first_solution_time", "propagations", "moves", "loops", "stopped_by",
                      "startup_time", "control_set_time", "segments", "stage_times"):
                if k in js:
                    rec[k] = js[k]
        if js and js.get("found"):
            csv = Path(d) / "out" / "trajectory.csv"
            if csv.exists():
                c = ct.check_file(scenario, csv)
                rec["check_ok"] = c.ok
                rec["check"] = c.summary().splitlines()[0]
                rec["check_problems"] = c.problems
                rec["collisions"] = c.collisions
                rec["heading_range_deg"] = math.degrees(c.heading_range)
                rec["min_radius"] = list(c.min_radius)
            else:  # a zero-length plan has no CSV
                rec["check_ok"] = True
                rec["heading_range_deg"] = 0.0
        rec["load"] = os.getloadavg()[0]
    return rec


def _median(xs):
    xs = [x for x in xs if x is not None and isinstance(x, (int, float)) and math.isfinite(x)]
    return statistics.median(xs) if xs else math.nan


def _f(x, fmt="{:.2f}"):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def _steps(rec: dict) -> int | None:
    """Propagation steps of a run: its JSON's, else the count its failure message gives."""
    if rec.get("propagations") is not None:
        return int(rec["propagations"])
    m = re.search(r"(\d+) propagation steps", rec.get("message") or "")
    return int(m.group(1)) if m else None


def table(records: list[dict]) -> str:
    """The markdown table per map and planner (module docstring)."""
    head = ("| map | planner | runs | success | median ratio | first solution, median s | "
            "timed / limit, median | timed / limit, max | over limit | whole command, "
            "median s | loops | checker failures | failed runs with 0 search steps |")
    lines = [head, "|" + "---|" * 13]
    keys = sorted({(r["map"], r["planner"]) for r in records})
    for m, p in keys:
        rs = [r for r in records if r["map"] == m and r["planner"] == p]
        n = len(rs)
        if rs[0]["expect_plan"]:
            ok = sum(1 for r in rs if r.get("found") and r.get("check_ok"))
        else:
            ok = sum(1 for r in rs if not r.get("found") and r.get("status") == 1)
        found = [r for r in rs if r.get("found")]
        timed = [r["planning_time"] / r["limit"] for r in found
                 if r.get("planning_time") is not None]
        over = sum(1 for x in timed if x > 1.0)
        loops = sum(1 for r in found if (r.get("heading_range_deg") or 0.0) > 360.0)
        bad = sum(1 for r in found if r.get("check_ok") is False)
        first = _median([r.get("first_solution_time") for r in found])
        zero = sum(1 for r in rs if not r.get("found") and _steps(r) == 0)
        lines.append(
            f"| {m}{'' if rs[0]['expect_plan'] else ' (no plan)'} | {p} | {n} | "
            f"{ok}/{n} | {_f(_median([r.get('ratio') for r in found]), '{:.3f}')} | "
            f"{_f(first)} | {_f(_median(timed))} | {_f(max(timed) if timed else None)} | "
            f"{over}/{len(timed)} | {_f(_median([r['wall'] for r in rs]), '{:.1f}')} | "
            f"{loops} | {bad} | {zero} |")
    return "\n".join(lines)


def measured_commit() -> str:
    try:
        sha = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, cwd=ROOT).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, cwd=ROOT).stdout.strip()
        return sha + (" (with uncommitted changes)" if dirty else "")
    except OSError:
        return "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", help="comma-separated map names (default: every "
                                   "benchmarks/maps/*.yaml)")
    ap.add_argument("--dir", type=Path, default=MAPS,
                    help="folder of map scenarios (default benchmarks/maps; the held-out maps: "
                         "benchmarks/maps/holdout; the sources' other queries: "
                         "benchmarks/maps/cfg)")
    ap.add_argument("--planners", help="comma-separated planners (default: every --planner "
                                       "choice of the plan command)")
    ap.add_argument("--seeds", default=None, help="'1-20' (default), '1,4,7' or a count '5'")
    ap.add_argument("--time-limit", type=float, default=None, help="seconds (default 10)")
    ap.add_argument("--quick", action="store_true",
                    help=f"seeds {QUICK_SEEDS} and a {QUICK_LIMIT:g} s limit (unless given)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="runs at a time (default 1: more spoil the timing)")
    ap.add_argument("--runs", type=Path, help="append every run to this JSON-lines file")
    ap.add_argument("--out", type=Path, help="write the markdown table to this file")
    ap.add_argument("--report", type=Path,
                    help="only rebuild the table from a JSON-lines file of runs")
    args = ap.parse_args(argv)
    if args.report:
        recs = [json.loads(ln) for ln in args.report.read_text().splitlines() if ln.strip()]
        text = table(recs)
        print(text)
        if args.out:
            args.out.write_text(text + "\n")
        return 0
    seeds = parse_seeds(args.seeds or (QUICK_SEEDS if args.quick else "1-20"))
    limit = args.time_limit or (QUICK_LIMIT if args.quick else 10.0)
    maps = suite_maps(args.dir)
    if args.maps:
        want = args.maps.split(",")
        maps = [m for m in maps if m.stem in want]
        missing = set(want) - {m.stem for m in maps}
        if missing:
            ap.error(f"unknown maps {sorted(missing)}; the suite has "
                     f"{', '.join(m.stem for m in suite_maps(args.dir))}")
    planners = args.planners.split(",") if args.planners else list(cli_planners())
    start_load = os.getloadavg()
    started = dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    print(f"{started}; commit {measured_commit()}; {len(maps)} maps x {len(planners)} planners "
          f"({', '.join(planners)}) x seeds {seeds[0]}..{seeds[-1]} ({len(seeds)}), limit "
          f"{limit:g} s, jobs {args.jobs}; load average {start_load[0]:.2f} {start_load[1]:.2f} "
          f"{start_load[2]:.2f} on {os.cpu_count()} cores", flush=True)
    if args.jobs > 1:
        print("warning: --jobs > 1: runs share the cores, timing figures are not clean",
              flush=True)
    jobs = [(m, p, s) for m in maps for p in planners for s in seeds]
    records = []

    def done(rec):
        records.append(rec)
        if args.runs:
            with args.runs.open("a") as f:
                f.write(json.dumps(rec) + "\n")
        what = ("found" if rec.get("found") else
                f"no plan ({rec.get('fail_status') or rec.get('status')})")
        extra = ""
        if rec.get("found"):
            extra = (f" ratio {_f(rec.get('ratio'), '{:.3f}')}, first "
                     f"{_f(rec.get('first_solution_time'))} s, timed "
                     f"{_f(rec.get('planning_time'))} s, heading range "
                     f"{_f(rec.get('heading_range_deg'), '{:.0f}')} deg, check "
                     f"{'ok' if rec.get('check_ok') else 'FAILED'}")
        print(f"{rec['map']:<16} {rec['planner']:<8} seed {rec['seed']:>3}: {what};{extra} "
              f"wall {rec['wall']:.1f} s (load {rec['load']:.1f})", flush=True)

    if args.jobs <= 1:
        for m, p, s in jobs:
            done(run_one(m, p, s, limit))
    else:
        with cf.ThreadPoolExecutor(args.jobs) as ex:
            for fut in cf.as_completed([ex.submit(run_one, m, p, s, limit)
                                        for m, p, s in jobs]):
                done(fut.result())
    end_load = os.getloadavg()
    text = (f"Measured {started} on commit {measured_commit()}: seeds {seeds[0]}..{seeds[-1]}, "
            f"--time-limit {limit:g}, jobs {args.jobs}, load average at start "
            f"{start_load[0]:.2f} / end {end_load[0]:.2f} on {os.cpu_count()} cores "
            f"(median load over runs {_median([r['load'] for r in records]):.1f}).\n\n"
            + table(records))
    print()
    print(text)
    if args.out:
        args.out.write_text(text + "\n")
    failures = [r for r in records if r.get("found") and r.get("check_ok") is False]
    for r in failures:
        print(f"checker FAILED: {r['map']} {r['planner']} seed {r['seed']}: "
              f"{r.get('check_problems')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
