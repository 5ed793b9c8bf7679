"""``sweep.csv``: one row per variant, appended as results arrive; reading it back (``--resume``)
and ranking the rows.

Columns: ``variant`` (id), ``variant_hash`` (content hash), one column per swept key path (its
value: numbers by ``repr``, other values as compact JSON), the metric columns
(:func:`stable_transport.sweep.metrics.metric_columns`; empty when a metric has no value,
``inf`` for an unbounded radius), ``eval_time`` (seconds), ``status`` (ok, invalid, failed)
and ``error`` (one line). LF line endings; each row is written with one ``write`` and flushed,
so an interrupted run leaves complete rows only.
"""

from __future__ import annotations

import csv
import functools
import io
import json
import math
import os
import signal
import tempfile
import threading
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from .._signal_mask import held_back
from ..errors import UsageError
from ..scenario import SWEEP_OBJECTIVES, SweepSpec
from .metrics import metric_columns, objective_value
from .variants import Variant

CSV_NAME = "sweep.csv"
KEEP_ON_RESUME = ("ok", "invalid")
"""Rows ``--resume`` keeps; ``failed`` rows (a worker lost too often, an unexpected error)
are evaluated again."""


@dataclass(frozen=True)
class Row:
    """A parsed row: the variant's ``index`` and ``id``, its metric ``values`` (float or
    None), ``status``, ``error``, ``eval_time`` and the row's ``cells`` as written."""

    index: int
    id: str
    values: dict
    status: str
    error: str
    eval_time: float | None
    cells: tuple[str, ...]


def header(spec: SweepSpec) -> list[str]:
    return ["variant", "variant_hash", *(v.key for v in spec.vary),
            *metric_columns(spec.metrics), "eval_time", "status", "error"]


def format_value(value) -> str:
    """A CSV cell: '' for None, ``repr`` for numbers, the text itself, else compact JSON."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return json.dumps(value)
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value
    return json.dumps(value, separators=(", ", ": "), default=str)


def _number(text: str) -> float | None:
    return None if text == "" else float(text)


def make_row(variant: Variant, result: dict, spec: SweepSpec) -> Row:
    """The row of a worker's result (:func:`stable_transport.sweep.metrics.evaluate`)."""
    cols = metric_columns(spec.metrics)
    values = {c: result["values"].get(c) for c in cols}
    cells = (variant.id, variant.content, *(format_value(v) for v in variant.values),
             *(format_value(values[c]) for c in cols), format_value(result["eval_time"]),
             result["status"], result["error"])
    return Row(index=variant.index, id=variant.id, values=values, status=result["status"],
               error=result["error"], eval_time=result["eval_time"], cells=cells)


def _line(cells: Iterable[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(list(cells))
    return buf.getvalue()


class Appender:
    """``sweep.csv`` opened for appending rows (the header first when the file is new)."""

    def __init__(self, path: Path, columns: list[str]):
        self.path = path
        new = not path.exists() or path.stat().st_size == 0
        self._fh = open(path, "a", encoding="utf-8", newline="")  # noqa: SIM115
        if new:
            self.write(columns)

    def write(self, cells: Iterable[str]) -> None:
        """One row, written and flushed with SIGINT held off (a Ctrl-C cannot tear it)."""
        line = _line(cells)
        main = threading.current_thread() is threading.main_thread()
        with held_back({signal.SIGINT} if main else ()):
            self._fh.write(line)
            self._fh.flush()

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> Appender:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_rows(path: Path, columns: list[str], rows: Iterable[Row]) -> None:
    """Replace ``path`` by a file of these rows (a temporary file renamed into place)."""
    fd, tmp = tempfile.mkstemp(prefix=".sweep-", suffix=".csv", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp's 0600 is not what a plain open gives
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(_line(columns))
            for r in rows:
                fh.write(_line(r.cells))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def read_rows(path: Path, spec: SweepSpec, variants: list[Variant]) -> list[Row]:
    """The complete rows of an earlier run of this sweep (``--resume``); a torn last line is
    dropped. A file of another sweep, or rows of variants this sweep no longer has, is a
    :class:`~stable_transport.errors.UsageError` (``--resume``)."""
    columns = header(spec)
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            table = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise UsageError(f"cannot read {path} ({exc}); remove it or drop --resume",
                         argument="--resume") from None
    if not table:
        return []
    if table[0] != columns:
        raise UsageError(f"{path} has the columns of another sweep ({', '.join(table[0][:6])}"
                         f"...; this sweep writes {', '.join(columns[:6])}...); choose another "
                         "--out or drop --resume", argument="--resume")
    by_id = {v.id: v for v in variants}
    cols = metric_columns(spec.metrics)
    first = 2 + len(spec.vary)
    rows: dict[str, Row] = {}
    for n, cells in enumerate(table[1:], start=2):
        if len(cells) != len(columns):
            continue  # a torn or damaged line: that variant is evaluated again
        v = by_id.get(cells[0])
        if v is None or v.content != cells[1]:
            raise UsageError(f"{path} line {n}: variant {cells[0]} ({cells[1]}) is not a "
                             "variant of this sweep (the sweep or its scenario changed); "
                             "choose another --out or drop --resume", argument="--resume")
        try:
            values = {c: _number(x) for c, x in zip(cols, cells[first:first + len(cols)],
                                                    strict=True)}
            eval_time = _number(cells[-3])
        except ValueError:
            continue  # damaged numbers: evaluate again
        status = cells[-2]
        if status in KEEP_ON_RESUME:
            rows[v.id] = Row(index=v.index, id=v.id, values=values, status=status,
                             error=cells[-1], eval_time=eval_time, cells=tuple(cells))
    return sorted(rows.values(), key=lambda r: r.index)


REL_TOL = 1e-9
"""Metric values this close (relative) rank as equal: round-off decides nothing."""


def _sort_value(value: float | None, column: str) -> float:
    if value is None or math.isnan(value):
        return math.inf
    return -value if SWEEP_OBJECTIVES.get(column, "max") == "max" else value


def _compare(a: list[float], b: list[float]) -> int:
    for x, y in zip(a, b, strict=True):
        if x == y or (math.isfinite(x) and math.isfinite(y)
                      and abs(x - y) <= REL_TOL * max(abs(x), abs(y))):
            continue
        return -1 if x < y else 1
    return 0


def rank(rows: Iterable[Row], spec: SweepSpec) -> list[Row]:
    """The ``ok`` rows that have the objective, best first: by the objective, then by the other
    metric columns in order (each in its own sense), then by variant order; values within
    ``REL_TOL`` of each other count as equal."""
    cols = [c for c in metric_columns(spec.metrics) if c != spec.objective]

    def key(r: Row) -> list[float]:
        return [_sort_value(objective_value(r.values, spec.objective), spec.objective),
                *(_sort_value(r.values.get(c), c) for c in cols), float(r.index)]

    ok = [r for r in rows if r.status == "ok" and objective_value(r.values, spec.objective)
          is not None]
    return sorted(ok, key=functools.cmp_to_key(lambda a, b: _compare(key(a), key(b))))
