"""``stable-transport sweep SCENARIO --out DIR [--scheduler ADDRESS] [--workers N] [--resume]``.

The run holds ``DIR``'s lock throughout (:func:`stable_transport.outputs.output_dir_lock`):
``sweep.csv`` is appended row by row as results arrive (so it cannot be a staged output set),
then rewritten in variant order when every variant has its row; ``sweep.png`` and ``best.yaml``
are written at the end as one output set. An older run's ``sweep.png`` and ``best.yaml`` are
removed at the start, so they never sit beside a newer, partial ``sweep.csv``. Without
``--resume`` an existing ``sweep.csv`` is replaced.

Exit status: 0 when some variant has the objective (``best.yaml`` written), 1 when none has,
2 for bad input, 130 after Ctrl-C (the CSV keeps every finished row; ``--resume`` goes on).
"""

from __future__ import annotations

import copy
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ..errors import ScenarioError, UsageError
from ..outputs import handled, output_dir_lock, output_set
from ..scenario import Scenario, load_scenario
from .metrics import Task, objective_value
from .results import (
    CSV_NAME,
    Appender,
    Row,
    format_value,
    header,
    make_row,
    rank,
    read_rows,
    write_rows,
)
from .variants import Variant, base_data, count_variants, iter_variants, variant_data

FINAL_FILES = ("sweep.png", "best.yaml")


@dataclass(frozen=True)
class SweepResult:
    """Every row (variant order), the best row and its variant (None when no variant has the
    objective), the number of variants evaluated by this run and of worker processes (0:
    none), the files written, and what ran the variants (``engine``, one phrase)."""

    rows: list[Row]
    best: Row | None
    best_variant: Variant | None
    evaluated: int
    workers: int
    files: tuple[Path, ...]
    engine: str = ""


class SweepInterrupted(Exception):
    """Ctrl-C: ``done`` of ``total`` variants have their rows in ``csv``."""

    def __init__(self, done: int, total: int, csv: Path):
        self.done, self.total, self.csv = done, total, csv
        super().__init__(f"sweep interrupted: {done} of {total} variants are in {csv}; run "
                         "again with --resume to finish")


def tasks_for(scenario: Scenario, variants) -> list[Task]:
    return list(iter_tasks(scenario, variants))


def iter_tasks(scenario: Scenario, variants):
    """The task of each variant, one at a time."""
    file = str(scenario.path) if scenario.path else "<sweep>"
    spec = scenario.sweep
    for v in variants:
        yield Task(id=v.id, content=v.content, data=v.data, file=f"{file} variant {v.id}",
                   metrics=spec.metrics, plan_steps=spec.plan_steps)


def _light(v: Variant) -> Variant:
    """The variant without its data (what the rows, the figure and the ranking need)."""
    return Variant(index=v.index, id=v.id, values=v.values, data=None, content=v.content)


class _Progress:
    """A tqdm bar on a TTY (variants done, failures, best so far); nothing otherwise."""

    def __init__(self, total: int, done: int, spec, enabled: bool):
        from tqdm import tqdm

        self.spec = spec
        self.count = {"invalid": 0, "failed": 0}
        self.best: tuple[float, str] | None = None
        self._best_row: Row | None = None
        self.bar = tqdm(total=total, initial=done, unit="variant", desc="sweep",
                        disable=None if enabled else True, file=sys.stderr, leave=False)

    def add(self, row: Row) -> None:
        if row.status in self.count:
            self.count[row.status] += 1
        v = objective_value(row.values, self.spec.objective) if row.status == "ok" else None
        if v is not None:
            top = rank([row] + ([self._best_row] if self._best_row else []), self.spec)[0]
            if top is row:
                self.best, self._best_row = (v, row.id), row
        post = dict(self.count)
        if self.best:
            post[f"best {self.spec.objective}"] = f"{self.best[0]:.4g} ({self.best[1]})"
        self.bar.set_postfix(post, refresh=False)
        self.bar.update(1)

    def write(self, line: str) -> None:
        """One line on stderr, above the bar when there is one."""
        if self.bar.disable:
            print(line, file=sys.stderr, flush=True)
        else:
            self.bar.write(line, file=sys.stderr)

    def close(self) -> None:
        self.bar.close()


def run_sweep(scenario: Scenario, out, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True,
              on_row=None, dashboard: bool = False,
              worker_timeout: float | None = None) -> SweepResult:
    """Evaluate every variant of ``scenario.sweep`` and write ``out``'s files (module
    docstring): on ``scheduler``'s cluster, on an embedded cluster of ``workers`` processes,
    or (``workers`` None) here or on worker processes as the work decides
    (:func:`stable_transport.sweep.engine.run_local`). Variants are made one at a time and
    handed on a few at a time, so a sweep of any size runs in bounded memory (its rows aside).
    ``on_row(row)`` is called for each new row (tests). ``dashboard``: the embedded cluster
    gets Dask's dashboard on 127.0.0.1 (its address on stderr). ``worker_timeout``: seconds to
    wait while the cluster has no worker (default ``engine.WORKER_LOSS_TIMEOUT``). Raises
    :class:`SweepInterrupted` on Ctrl-C, after closing the cluster."""
    from . import engine

    spec = scenario.sweep
    if spec is None:
        raise ScenarioError("this scenario has no sweep: section (vary, metrics, objective; "
                            "see docs/sweeps.md)", file=str(scenario.path or "<sweep>"),
                            key="sweep")
    if workers is not None and (scheduler or workers < 1):
        raise UsageError("give a number of workers >= 1 for the embedded cluster (an existing "
                         "--scheduler has its own workers)", argument="--workers")
    if workers is not None:
        engine.check_workers(workers)
    if worker_timeout is None:
        worker_timeout = engine.WORKER_LOSS_TIMEOUT
    total = count_variants(spec)
    columns = header(spec)
    light: dict[str, Variant] = {}
    with output_dir_lock(out) as out_dir:
        csv_path = out_dir / CSV_NAME
        kept: list[Row] = []
        if resume and csv_path.exists():  # every variant's id and hash, to check the rows
            light = {v.id: _light(v) for v in iter_variants(scenario)}
            kept = read_rows(csv_path, spec, list(light.values()))
        write_rows(csv_path, columns, kept)  # drops failed and torn rows; new file otherwise
        for name in FINAL_FILES:  # an older run's must not sit beside a partial sweep.csv
            (out_dir / name).unlink(missing_ok=True)
        rows = {r.id: r for r in kept}

        def todo():
            for v in iter_variants(scenario):
                light.setdefault(v.id, _light(v))
                if v.id not in rows:
                    yield v

        n_todo = total - len(rows)
        used = engine.EngineUsed(0, 0, "nothing to evaluate")
        if n_todo:
            bar = _Progress(total, len(kept), spec, progress)

            def note(line: str) -> None:
                bar.write(f"sweep: {line}")

            try:
                with Appender(csv_path, columns) as csv_out:

                    def on_result(task: Task, result: dict) -> None:
                        row = make_row(light[task.id], result, spec)
                        csv_out.write(row.cells)
                        rows[row.id] = row
                        bar.add(row)
                        if on_row is not None:
                            on_row(row)

                    tasks = iter_tasks(scenario, todo())
                    if scheduler:
                        with engine.dask_client(scheduler, None, spec.metrics) as client:
                            engine.run_tasks(client, tasks, on_result,
                                             worker_timeout=worker_timeout, note=note)
                            used = engine.EngineUsed(0, engine.n_workers(client),
                                                     "--scheduler")
                    else:
                        used = engine.run_local(tasks, n_todo, on_result, workers=workers,
                                                metrics=spec.metrics, dashboard=dashboard,
                                                note=note)
            except KeyboardInterrupt:
                bar.close()
                raise SweepInterrupted(len(rows), total, csv_path) from None
            except engine.StableTransportError as exc:  # no workers, scheduler lost
                bar.close()
                if isinstance(exc, (engine.NoWorkers, engine.SchedulerLost)):
                    raise type(exc)(f"{exc} ({len(rows)} of {total} variants are in "
                                    f"{csv_path})") from None
                raise
            bar.close()
        else:
            for _ in todo():  # every variant's values, for the figure
                pass
        ordered = sorted(rows.values(), key=lambda r: r.index)
        write_rows(csv_path, columns, ordered)
        ranked = rank(ordered, spec)
        best = ranked[0] if ranked else None
        best_variant = None
        if best is not None:
            v = light[best.id]
            data = copy.deepcopy(variant_data(base_data(scenario), spec, v.values))
            best_variant = Variant(index=v.index, id=v.id, values=v.values, data=data,
                                   content=v.content)
        files = [csv_path]
        from ..plotting import save_figure
        from .best import write_best
        from .figure import plot_sweep

        name = scenario.name
        variants = sorted(light.values(), key=lambda v: v.index)
        with output_set(out_dir, FINAL_FILES) as stage:
            save_figure(plot_sweep(spec, variants, ordered, best, title=name,
                                   length_unit=scenario.units.get("length")),
                        stage / "sweep.png")
            if best is not None:
                write_best(stage / "best.yaml", spec, best_variant, best,
                           source=str(scenario.path or "<sweep>"), default_name=name)
        files += [out_dir / n for n in FINAL_FILES if (out_dir / n).exists()]
    return SweepResult(rows=ordered, best=best, best_variant=best_variant,
                       evaluated=n_todo, workers=used.workers, files=tuple(files),
                       engine=_engine_phrase(used, scheduler))


def _engine_phrase(used, scheduler: str | None) -> str:
    def on(n: int) -> str:
        return f"on {n} worker{'s' if n != 1 else ''}"

    if scheduler or (used.workers and not used.in_process):
        return on(used.workers)
    if used.workers == 0:
        return f"in this process ({used.reason})" if used.in_process else ""
    return f"({used.in_process} in this process, the rest {on(used.workers)}: {used.reason})"


def _fmt(v) -> str:
    if v is None:
        return "none"
    return "inf" if math.isinf(v) else f"{v:.4g}"


def summary(scenario: Scenario, result: SweepResult, elapsed: float,
            command: float | None = None) -> str:
    """The run's lines: counts, time (``elapsed`` for the variants' part, ``command`` since
    the process started), what ran the variants, the best variant and the files."""
    spec = scenario.sweep
    counts = {s: sum(r.status == s for r in result.rows) for s in ("ok", "invalid", "failed")}
    where = f" {result.engine}" if result.engine else ""
    whole = f" The whole command took {command:.1f} s." if command is not None else ""
    lines = [f"{scenario.name}: {len(result.rows)} variants ({counts['ok']} ok, "
             f"{counts['invalid']} invalid, {counts['failed']} failed); evaluated "
             f"{result.evaluated} in {elapsed:.1f} s{where}.{whole}"]
    if result.best is None:
        lines.append(f"No variant has a value of the objective {spec.objective}; best.yaml "
                     "was not written.")
    else:
        b = result.best
        vals = "; ".join(f"{a.key} = {format_value(v)}"
                         for a, v in zip(spec.vary, result.best_variant.values, strict=True))
        if len(vals) > 200:
            vals = vals[:197] + "..."
        metrics = ", ".join(f"{k} {_fmt(v)}" for k, v in b.values.items())
        lines.append(f"Best by {spec.objective}: {b.id} ({vals}): {metrics}.")
    lines.append("Wrote " + ", ".join(str(f) for f in result.files) + ".")
    return "\n".join(lines)


def _since_start() -> float | None:
    """Seconds since this process started (the whole command, as its user waits for it);
    None when the process is not the command itself (``cli.main`` called from Python)."""
    program = Path(sys.argv[0])
    if program.name != "stable-transport" and (program.name, program.parent.name) != (
            "__main__.py", "stable_transport"):
        return None
    try:
        import psutil

        return time.time() - psutil.Process().create_time()
    except Exception:  # noqa: BLE001 - no psutil, no /proc: the figure is left out
        return None


def run_sweep_cli(args) -> int:
    """The ``sweep`` command (see :func:`stable_transport.cli.cmd_sweep`)."""
    scenario = load_scenario(args.scenario)
    if scenario.sweep is None:
        raise ScenarioError("this scenario has no sweep: section (vary, metrics, objective; "
                            "see docs/sweeps.md)", file=args.scenario, key="sweep")
    t0 = time.perf_counter()
    try:
        result = run_sweep(scenario, args.out, scheduler=args.scheduler,
                           workers=None if args.workers in (None, "auto") else args.workers,
                           resume=args.resume, dashboard=getattr(args, "dashboard", False),
                           worker_timeout=getattr(args, "worker_timeout", None))
    except SweepInterrupted as exc:
        handled()  # reported here, with what the CSV keeps: the CLI adds no second line
        print(str(exc), file=sys.stderr)
        return 130
    except KeyboardInterrupt:  # before or after the variants ran: sweep.csv is whole
        handled()
        print(f"sweep interrupted; {Path(args.out) / CSV_NAME} keeps every finished row (run "
              "again with --resume to finish)", file=sys.stderr)
        return 130
    print(summary(scenario, result, time.perf_counter() - t0, _since_start()))
    return 0 if result.best is not None else 1
