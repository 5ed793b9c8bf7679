"""Open a benchmark database with Planner Arena's own code (the ``plannerarena`` package from
PyPI, 1.0) and do what its Performance and Progress tabs do with the widgets' default
choices, for every experiment, attribute and progress attribute: the data frames of
``performance.py`` / ``progress.py`` (their expressions, verbatim), the plotnine figures drawn,
and the data tables serialised as strict JSON (what Shiny sends the browser).

``python tests/plannerarena_check.py benchmark.db`` prints one JSON line with what it checked
and exits 0, or exits 1 with the failure; tests/test_benchmark.py runs it with an interpreter
that has ``plannerarena`` (this one, or ``$PLANNERARENA_PYTHON``).
"""

from __future__ import annotations

import json
import sys
import warnings

LOESS_POINTS = 150
"""Fewest samples per planner for which the Progress tab's curve is drawn here: its
``geom_smooth(method="loess", span=0.1)`` (scikit-misc 0.5) ends the process with a
segmentation fault on a handful of points (7) and raises "Extrapolation not allowed" at about
a hundred, whatever the database; three runs of 3 s at OMPL's 0.05 s interval (about 180
samples) are drawn."""


def _strict_json(df) -> None:
    json.dumps(df.to_dicts(), allow_nan=False, default=str)


def check(db: str) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import polars as pl
    from plannerarena.database import load_database
    from plannerarena.performance import boxplot, enums_plot
    from plannerarena.widgets import problem_parameter_filter

    raw = load_database(db)
    done = {"experiments": 0, "performance": 0, "progress": 0, "progress_drawn": 0,
            "parameters": raw["parameters"]}
    _strict_json(raw["experiments"].transpose(include_header=True))  # "Benchmark setup" tab
    for problem in raw["problem_names"]:
        exp_data = raw["runs"].filter(pl.col("experiment") == problem)
        version = exp_data["version"].unique().to_list()[-1]
        planners = exp_data["planner"].unique().to_list()[:4]
        # problem_parameter_widget: a select (first value chosen) for each parameter that has
        # a value in this experiment; problem_parameter_values: the chosen ones
        exps = raw["experiments"].filter((pl.col("experiment") == problem)
                                         & (pl.col("version") == version))
        param_values = {}
        for p in raw["parameters"]:
            values = exps[p].unique().drop_nulls().to_list()
            if values:
                param_values[p] = str(values[0])
        grouping = []
        # performance.py, data()
        df = problem_parameter_filter(
            exp_data.filter((pl.col("version") == version)
                            & (pl.col("planner").is_in(planners))), param_values)
        for attr in raw["attributes"]:
            enums = raw["enums"].filter(pl.col("name") == attr)
            if len(enums) > 0:
                plot = enums_plot(df, enums, grouping)
            else:
                plot = boxplot(df, attr, grouping, "o", False)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # plotnine: rows with missing values removed
                plot.draw()
            _strict_json(df.with_columns(pl.col(attr).is_null().alias("missing"))
                         .group_by(["planner"]).agg(pl.col("missing").sum(),
                                                    pl.len().alias("total")).sort(["planner"]))
            done["performance"] += 1
        # progress.py, data()
        if not raw["progress"].is_empty():
            import plotnine as p9

            pdf = problem_parameter_filter(
                raw["progress"].join(
                    exp_data.filter((pl.col("version") == version)
                                    & (pl.col("planner").is_in(planners)))
                    .select(["id", "planner", grouping]),
                    left_on="runid", right_on="id"),
                param_values)
            for attr in raw["progress"].columns[2:]:
                done["progress"] += 1  # the tab's data frame (its query failed before)
                points = pdf.filter(pl.col(attr).is_not_null()).group_by("planner").len()
                if points.is_empty() or points["len"].min() < LOESS_POINTS:
                    continue  # scikit-misc's loess crashes the process on a few points
                plot = (p9.ggplot(pdf, p9.aes(x="time", y=attr, color="planner",
                                              fill="planner"))
                        + p9.geom_smooth(na_rm=True, method="loess", span=0.1, se=False))
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    plot.draw()
                done["progress_drawn"] += 1
        done["experiments"] += 1
    return done


if __name__ == "__main__":
    try:
        print(json.dumps(check(sys.argv[1])))
    except Exception as exc:  # noqa: BLE001 - reported to the test
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        sys.exit(1)
