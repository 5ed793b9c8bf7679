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
from .variants import Variant, expand_variants

FINAL_FILES = ("sweep.png", "best.yaml")


@dataclass(frozen=True)
class SweepResult:
    """Every row (variant order), the best row and its variant (None when no variant has the
    objective), the number of variants evaluated by this run and of workers, and the files
    written."""

    rows: list[Row]
    best: Row | None
    best_variant: Variant | None
    evaluated: int
    workers: int
    files: tuple[Path, ...]


class SweepInterrupted(Exception):
    """Ctrl-C: ``done`` of ``total`` variants have their rows in ``csv``."""

    def __init__(self, done: int, total: int, csv: Path):
        self.done, self.total, self.csv = done, total, csv
        super().__init__(f"sweep interrupted: {done} of {total} variants are in {csv}; run "
                         "again with --resume to finish")


def tasks_for(scenario: Scenario, variants: list[Variant]) -> list[Task]:
    file = str(scenario.path) if scenario.path else "<sweep>"
    spec = scenario.sweep
    return [Task(id=v.id, content=v.content, data=v.data, file=f"{file} variant {v.id}",
                 metrics=spec.metrics, plan_steps=spec.plan_steps) for v in variants]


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

    def close(self) -> None:
        self.bar.close()


def run_sweep(scenario: Scenario, out, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True,
              on_row=None, dashboard: bool = False) -> SweepResult:
    """Evaluate every variant of ``scenario.sweep`` on Dask and write ``out``'s files (module
    docstring). ``on_row(row)`` is called for each new row (tests). ``dashboard``: the
    embedded cluster gets Dask's dashboard on 127.0.0.1 (its address on stderr). Raises
    :class:`SweepInterrupted` on Ctrl-C, after closing the cluster."""
    spec = scenario.sweep
    if spec is None:
        raise ScenarioError("this scenario has no sweep: section (vary, metrics, objective; "
                            "see docs/sweeps.md)", file=str(scenario.path or "<sweep>"),
                            key="sweep")
    if workers is not None and (scheduler or workers < 1):
        raise UsageError("give a number of workers >= 1 for the embedded cluster (an existing "
                         "--scheduler has its own workers)", argument="--workers")
    variants = expand_variants(scenario)
    columns = header(spec)
    with output_dir_lock(out) as out_dir:
        csv_path = out_dir / CSV_NAME
        kept = read_rows(csv_path, spec, variants) if resume and csv_path.exists() else []
        write_rows(csv_path, columns, kept)  # drops failed and torn rows; new file otherwise
        for name in FINAL_FILES:  # an older run's must not sit beside a partial sweep.csv
            (out_dir / name).unlink(missing_ok=True)
        done = {r.id for r in kept}
        todo = [v for v in variants if v.id not in done]
        rows = {r.id: r for r in kept}
        by_id = {v.id: v for v in variants}
        n_workers = 0
        if todo:
            from . import engine

            bar = _Progress(len(variants), len(kept), spec, progress)
            try:
                with Appender(csv_path, columns) as csv_out, \
                        engine.dask_client(scheduler, workers, spec.metrics,
                                           dashboard=dashboard) as client:
                    n_workers = engine.n_workers(client)
                    if dashboard and not scheduler:
                        print(f"dashboard: {client.dashboard_link}", file=sys.stderr)

                    def on_result(task: Task, result: dict) -> None:
                        row = make_row(by_id[task.id], result, spec)
                        csv_out.write(row.cells)
                        rows[row.id] = row
                        bar.add(row)
                        if on_row is not None:
                            on_row(row)

                    engine.run_tasks(client, tasks_for(scenario, todo), on_result)
            except KeyboardInterrupt:
                bar.close()
                raise SweepInterrupted(len(rows), len(variants), csv_path) from None
            bar.close()
        ordered = sorted(rows.values(), key=lambda r: r.index)
        write_rows(csv_path, columns, ordered)
        ranked = rank(ordered, spec)
        best = ranked[0] if ranked else None
        files = [csv_path]
        from ..plotting import save_figure
        from .best import write_best
        from .figure import plot_sweep

        name = scenario.name
        with output_set(out_dir, FINAL_FILES) as stage:
            save_figure(plot_sweep(spec, variants, ordered, best, title=name,
                                   length_unit=scenario.units.get("length")),
                        stage / "sweep.png")
            if best is not None:
                write_best(stage / "best.yaml", spec, by_id[best.id], best,
                           source=str(scenario.path or "<sweep>"), default_name=name)
        files += [out_dir / n for n in FINAL_FILES if (out_dir / n).exists()]
    return SweepResult(rows=ordered, best=best, best_variant=by_id[best.id] if best else None,
                       evaluated=len(todo), workers=n_workers, files=tuple(files))


def _fmt(v) -> str:
    if v is None:
        return "none"
    return "inf" if math.isinf(v) else f"{v:.4g}"


def summary(scenario: Scenario, result: SweepResult, elapsed: float) -> str:
    spec = scenario.sweep
    counts = {s: sum(r.status == s for r in result.rows) for s in ("ok", "invalid", "failed")}
    where = (f" on {result.workers} worker{'s' if result.workers > 1 else ''}"
             if result.workers else "")
    lines = [f"{scenario.name}: {len(result.rows)} variants ({counts['ok']} ok, "
             f"{counts['invalid']} invalid, {counts['failed']} failed); evaluated "
             f"{result.evaluated} in {elapsed:.1f} s{where}."]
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


def run_sweep_cli(args) -> int:
    """The ``sweep`` command (see :func:`stable_transport.cli.cmd_sweep`)."""
    scenario = load_scenario(args.scenario)
    if scenario.sweep is None:
        raise ScenarioError("this scenario has no sweep: section (vary, metrics, objective; "
                            "see docs/sweeps.md)", file=args.scenario, key="sweep")
    t0 = time.perf_counter()
    try:
        result = run_sweep(scenario, args.out, scheduler=args.scheduler, workers=args.workers,
                           resume=args.resume, dashboard=getattr(args, "dashboard", False))
    except SweepInterrupted as exc:
        handled()  # reported here, with what the CSV keeps: the CLI adds no second line
        print(str(exc), file=sys.stderr)
        return 130
    except KeyboardInterrupt:  # before or after the variants ran: sweep.csv is whole
        handled()
        print(f"sweep interrupted; {Path(args.out) / CSV_NAME} keeps every finished row (run "
              "again with --resume to finish)", file=sys.stderr)
        return 130
    print(summary(scenario, result, time.perf_counter() - t0))
    return 0 if result.best is not None else 1
