"""Sweeps without a cluster: the sweep: schema and its errors, variants, ranking, CSV
reading for --resume, best.yaml as a scenario, the run's directory lock."""

from __future__ import annotations

import math
import os
import socket

import numpy as np
import pytest
import yaml
from sweep_helpers import BLOCK_PLAN, TWO_PARTS, write_scenario

from stable_transport import cli
from stable_transport.errors import ScenarioError, UsageError
from stable_transport.outputs import hold_output_dir, output_dir_lock, output_set
from stable_transport.planners.plan import MAX_DT
from stable_transport.scenario import load_scenario, scenario_from_dict
from stable_transport.sweep import evaluate, expand_variants, substitute
from stable_transport.sweep.best import write_best
from stable_transport.sweep.figure import pareto_front
from stable_transport.sweep.results import (
    Row,
    header,
    make_row,
    rank,
    read_rows,
    write_rows,
)
from stable_transport.sweep.runner import tasks_for


def _run(argv, capsys):
    status = cli.main(argv)
    out, err = capsys.readouterr()
    return status, out, err


# --------------------------------------------------------------------------- schema errors

BAD = [
    ({"vary": [{"key": "parts[1].mas", "values": [1]}]},
     "sweep.vary[0].key: unknown key path 'parts[1].mas' (did you mean 'parts[1].mass'?)"),
    ({"vary": [{"key": "parts[5].mass", "values": [1]}]},
     "sweep.vary[0].key: parts has 2 items (indices 0..1): no 'parts[5]'"),
    ({"vary": [{"key": "parts..mass", "values": [1]}]}, "sweep.vary[0].key: 'parts..mass' is not"),
    ({"vary": [{"key": "contacts[0].mu", "values": [1]}]}, "contacts is text 'auto', not a list"),
    ({"vary": [{"key": "planning.speed.linear", "values": [1]}]},
     "sweep.vary[0].key: the scenario has no 'planning' to vary inside"),
    ({"vary": [{"key": "contact_mu", "values": [1]}, {"key": "contact_mu", "values": [2]}]},
     "sweep.vary[1].key: 'contact_mu' overlaps 'contact_mu'"),
    ({"vary": [{"key": "contact_mu", "values": []}]}, "sweep.vary[0].values: must be a non-empty"),
    ({"vary": [{"key": "contact_mu", "range": [0, 1]}]},
     "sweep.vary[0].range: must be [start, stop, count]"),
    ({"vary": [{"key": "contact_mu", "range": [0, 1, 2.5]}]},
     "sweep.vary[0].range[2]: the count must be a whole number"),
    ({"vary": [{"key": "contact_mu", "range": [0, "1", 2]}]},
     "sweep.vary[0].range[1]: must be a number, got text '1' (YAML reads this as text"),
    ({"vary": [{"key": "contact_mu", "values": [1], "range": [0, 1, 2]}]},
     "sweep.vary[0]: give exactly one of"),
    ({"vary": [{"key": "contact_mu", "value": [1]}]},
     "sweep.vary[0].value: unknown key 'value' (did you mean 'values'?)"),
    ({"vary": [{"key": "contact_mu", "values": [1]}], "metrics": ["coverage"]},
     "sweep.metrics[0]: unknown metric 'coverage'"),
    ({"vary": [{"key": "contact_mu", "values": [1]}], "metrics": ["plan_duration"]},
     "sweep.metrics[0]: plan_duration needs a planning: section"),
    ({"vary": [{"key": "contact_mu", "values": [1]}], "metrics": ["translation_width"],
      "objective": "sphere_coverage"}, "sweep.objective: cannot rank by 'sphere_coverage'"),
    ({"vary": [{"key": "contact_mu", "values": [1]}], "plan_steps": 0},
     "sweep.plan_steps: must be a whole number >= 1"),
    ({"vary": [{"key": "contact_mu", "values": [1]}], "objectiv": "x"},
     "sweep.objectiv: unknown key 'objectiv' (did you mean 'objective'?)"),
    ({"vary": [{"key": "contact_mu", "range": [0, 1, 400]},
               {"key": "parts[0].mass", "range": [1, 2, 400]}]},
     "sweep.vary: the product has 160000 variants"),
    ({"vary": [{"key": "sweep.objective", "values": ["x"]}]}, "cannot vary its own 'sweep'"),
    ({"vary": "contact_mu"}, "sweep.vary: must be a non-empty list"),
]


@pytest.mark.parametrize(("sweep", "message"), BAD, ids=[m[:40] for _, m in BAD])
def test_bad_sweep_sections_are_one_line_exit_2(tmp_path, capsys, sweep, message):
    data = {k: v for k, v in TWO_PARTS.items() if k != "sweep"}
    data["sweep"] = sweep
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(data))
    status, out, err = _run(["sweep", str(f), "--out", str(tmp_path / "o")], capsys)
    assert status == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"{f}: ")
    assert message in err
    assert not (tmp_path / "o").exists()  # nothing was started or written


def test_bad_arguments_are_one_line_exit_2(tmp_path, capsys, monkeypatch):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS)
    out = str(tmp_path / "o")
    for argv, message in (
            (["--workers", "0"], "--workers: give a number of workers >= 1"),
            (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers: "),
    ):
        status, _, err = _run(["sweep", str(f), "--out", out, *argv], capsys)
        assert status == 2 and err.count("\n") == 1, err
        assert err.startswith("stable-transport sweep: " + message), err
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump({k: v for k, v in TWO_PARTS.items() if k != "sweep"}))
    status, _, err = _run(["sweep", str(plain), "--out", out], capsys)
    assert status == 2 and err == f"{plain}: sweep: this scenario has no sweep: section " \
                                  "(vary, metrics, objective; see docs/sweeps.md)\n"
    (tmp_path / "file").write_text("x")
    with pytest.raises(SystemExit) as exc:  # an argument error: one line, before any work
        cli.main(["sweep", str(f), "--out", str(tmp_path / "file")])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.startswith("stable-transport sweep: --out: ")
    assert err.count("\n") == 1

    from stable_transport.sweep import engine

    monkeypatch.setattr(engine, "CONNECT_TIMEOUT", 1.0)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    status, _, err = _run(["sweep", str(f), "--out", out, "--scheduler",
                           f"tcp://127.0.0.1:{port}"], capsys)
    assert status == 2 and err.count("\n") == 1
    assert err.startswith(f"stable-transport sweep: --scheduler: cannot reach a Dask scheduler at tcp://127.0.0.1:{port}")


def test_resume_refuses_the_csv_of_another_sweep(tmp_path, capsys):
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS)
    out = tmp_path / "o"
    out.mkdir()
    (out / "sweep.csv").write_text("variant,variant_hash,x\nv0000,abc,1\n")
    status, _, err = _run(["sweep", str(f), "--out", str(out), "--resume"], capsys)
    assert status == 2 and err.count("\n") == 1
    assert err.startswith(f"stable-transport sweep: --resume: {out / 'sweep.csv'} has the "
                          "columns of another sweep")
    sc = load_scenario(f)
    cols = header(sc.sweep)
    (out / "sweep.csv").write_text(",".join(cols) + "\n" + ",".join(
        ["v0001", "0123456789abcdef"] + [""] * (len(cols) - 2)) + "\n")
    status, _, err = _run(["sweep", str(f), "--out", str(out), "--resume"], capsys)
    assert status == 2 and "line 2: variant v0001 (0123456789abcdef) is not a variant of " \
                           "this sweep" in err


# --------------------------------------------------------------------------- variants


@pytest.mark.parametrize("rng, expected", [
    ([0.05, 0.2, 4], (0.05, 0.1, 0.15, 0.2)),  # numpy.linspace: 0.15000000000000002
    ([0.1, 0.7, 7], (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7)),
    ([1, 0, 5], (1.0, 0.75, 0.5, 0.25, 0.0)),
    ([0, 9, 10], tuple(range(10))),  # whole numbers stay whole (seeds)
    ([0.3, 0.3, 1], (0.3,)),
])
def test_range_values_are_the_decimals_a_person_types(rng, expected):
    """``range: [start, stop, count]`` is spaced in decimal arithmetic on the numbers as
    written: the CSV and best.yaml show 0.15, not 0.15000000000000002."""
    from stable_transport.scenario import _range_values, _Reader

    got = _range_values(_Reader("s.yaml"), rng, "sweep.vary[0].range")
    assert got == expected and [repr(v) for v in got] == [repr(v) for v in expected]
    assert np.allclose(got, np.linspace(*rng[:2], rng[2]), rtol=1e-15, atol=1e-15)


def test_variants_are_the_cartesian_product_in_order(tmp_path):
    sc = load_scenario(write_scenario(tmp_path / "s.yaml", TWO_PARTS))
    vs = expand_variants(sc)
    assert [v.id for v in vs] == [f"v{i:04d}" for i in range(8)]
    assert [v.values for v in vs][:3] == [(0.0, 0.05, 0.3), (0.0, 0.05, -1), (0.0, 0.2, 0.3)]
    v = vs[5]  # contact_mu 0.3, mass 0.05, mu_support -1
    assert v.values == (0.3, 0.05, -1)
    assert v.data["contact_mu"] == 0.3 and v.data["parts"][1]["mass"] == 0.05
    assert v.data["parts"][0]["mu_support"] == -1 and "sweep" not in v.data
    assert sc.raw["parts"][0]["mu_support"] == 0.3  # the scenario itself is untouched
    assert len({v.content for v in vs}) == 8
    again = expand_variants(load_scenario(tmp_path / "s.yaml"))
    assert [v.content for v in again] == [v.content for v in vs]  # deterministic
    # the hash covers what a row depends on: another step budget is another variant
    other = expand_variants(load_scenario(write_scenario(tmp_path / "t.yaml", TWO_PARTS,
                                                         plan_steps=7)))
    assert other[0].content != vs[0].content


def test_every_schema_metric_has_columns():
    from stable_transport.scenario import SWEEP_METRICS, SWEEP_OBJECTIVES
    from stable_transport.sweep.metrics import METRIC_COLUMNS, metric_columns

    assert set(METRIC_COLUMNS) == set(SWEEP_METRICS)
    assert set(metric_columns(SWEEP_METRICS)) | {"turning_radius"} == set(SWEEP_OBJECTIVES)


def test_range_values_and_whole_numbers():
    data = {k: v for k, v in BLOCK_PLAN.items() if k != "sweep"}
    data["sweep"] = {"vary": [{"key": "planning.seed", "range": [0, 6, 4]},
                              {"key": "parts[0].mass", "range": [0.5, 2, 4]},
                              {"key": "contact_tolerance", "range": [0.001, 0.001, 1]}]}
    spec = scenario_from_dict(data).sweep
    assert spec.vary[0].values == (0, 2, 4, 6) and all(type(x) is int for x in spec.vary[0].values)
    assert spec.vary[1].values == (0.5, 1.0, 1.5, 2.0)
    assert spec.vary[2].values == (0.001,) and spec.n_variants == 16
    assert spec.metrics == ("translation_width", "sphere_coverage", "turning_radius",
                            "plan_duration") and spec.objective == "sphere_coverage"


def test_substitute_replaces_whole_values_and_copies():
    base = {"pusher": {"polygon": [[0, 0], [1, 0], [1, 1]]}, "parts": [{"mass": 1}]}
    new = substitute(base, ("pusher", "polygon"), [[0, 0], [2, 0], [2, 2]])
    assert new["pusher"]["polygon"] == [[0, 0], [2, 0], [2, 2]]
    assert base["pusher"]["polygon"] == [[0, 0], [1, 0], [1, 1]]
    new2 = substitute(base, ("pusher", "polygon", 1, 0), 5)
    assert new2["pusher"]["polygon"][1] == [5, 0] and base["pusher"]["polygon"][1] == [1, 0]
    assert substitute(base, ("contact_mu",), 0.5)["contact_mu"] == 0.5  # a key left out


def test_an_invalid_variant_is_a_row_not_a_crash(tmp_path):
    sc = load_scenario(write_scenario(tmp_path / "s.yaml", TWO_PARTS))
    vs = expand_variants(sc)
    result = evaluate(tasks_for(sc, vs)[1])
    assert result["status"] == "invalid"
    assert result["error"] == (f"{tmp_path / 's.yaml'} variant v0001: parts[0].mu_support: "
                               "must be positive, got -1")
    assert all(v is None for v in result["values"].values())


# --------------------------------------------------------------------------- ranking, CSV


def _row(i, cov, cw=10.0, status="ok"):
    return Row(index=i, id=f"v{i:04d}", values={"translation_width": 90.0,
                                                "sphere_coverage": cov,
                                                "turning_radius_cw": cw,
                                                "turning_radius_ccw": 5.0,
                                                "min_margin": 0.25},
               status=status, error="", eval_time=0.1, cells=())


def test_rank_objective_then_other_metrics_then_order_with_round_off_ties(tmp_path):
    spec = load_scenario(write_scenario(tmp_path / "s.yaml", TWO_PARTS)).sweep
    rows = [_row(0, 0.2), _row(1, 0.3, cw=12.0), _row(2, 0.3 + 1e-15, cw=11.0),
            _row(3, 0.9, status="invalid"), _row(4, None), _row(5, 0.3, cw=11.0)]
    assert [r.id for r in rank(rows, spec)] == ["v0002", "v0005", "v0001", "v0000"]
    rspec = load_scenario(write_scenario(tmp_path / "r.yaml", TWO_PARTS,
                                         objective="turning_radius")).sweep
    rows = [_row(0, 0.1, cw=math.inf), _row(1, 0.1, cw=7.0), _row(2, 0.1, cw=3.0)]
    assert [r.id for r in rank(rows, rspec)] == ["v0002", "v0001", "v0000"]  # max(cw, ccw=5)


def test_pareto_front_senses():
    pts = np.array([[1.0, 5.0], [2.0, 6.0], [3.0, 9.0], [2.5, 4.0]])
    assert pareto_front(pts, ("max", "min")).tolist() == [3, 2]  # (2.5, 4) and (3, 9)
    assert pareto_front(pts, ("min", "min")).tolist() == [0, 3]
    assert pareto_front(pts, ("max", "max")).tolist() == [2]


def test_read_rows_keeps_complete_ok_and_invalid_rows(tmp_path):
    sc = load_scenario(write_scenario(tmp_path / "s.yaml", TWO_PARTS))
    vs = expand_variants(sc)
    cols = header(sc.sweep)
    fake = {"values": {"translation_width": 1.5, "sphere_coverage": 0.25,
                       "turning_radius_cw": math.inf, "turning_radius_ccw": None,
                       "min_margin": 0.3}, "status": "ok", "error": "", "eval_time": 0.5}
    rows = [make_row(vs[0], fake, sc.spec if hasattr(sc, "spec") else sc.sweep),
            make_row(vs[1], {**fake, "status": "invalid", "error": "bad, \"quoted\""},
                     sc.sweep),
            make_row(vs[2], {**fake, "status": "failed", "error": "KilledWorker"}, sc.sweep)]
    f = tmp_path / "sweep.csv"
    write_rows(f, cols, rows)
    with open(f, "a") as fh:
        fh.write("v0003,abc")  # a torn last line
    text = f.read_bytes()
    assert b"\r" not in text and text.count(b"\n") == 4
    back = read_rows(f, sc.sweep, vs)
    assert [r.id for r in back] == ["v0000", "v0001"]  # failed and torn rows are redone
    assert back[0].values == rows[0].values and back[1].error == 'bad, "quoted"'
    assert back[0].cells == rows[0].cells
    assert os.stat(f).st_mode & 0o777 == 0o666 & ~_umask()


def _umask():
    m = os.umask(0o022)
    os.umask(m)
    return m


# --------------------------------------------------------------------------- best.yaml


def test_best_yaml_is_a_scenario_that_plan_and_map_accept(tmp_path, capsys):
    sc = load_scenario(write_scenario(tmp_path / "s.yaml", BLOCK_PLAN))
    vs = expand_variants(sc)
    v = vs[2]  # goal [500, 2000, 0], the whole fence
    result = evaluate(tasks_for(sc, [v])[0])
    duration = result["values"]["plan_duration"]
    assert result["status"] == "ok" and 1500 / 200 <= duration < 1500 / 200 + MAX_DT
    row = make_row(v, result, sc.sweep)
    best = write_best(tmp_path / "best.yaml", sc.sweep, v, row, source="s.yaml",
                      default_name=sc.name)
    text = best.read_text()
    assert text.startswith("# The best variant (v0002) of the sweep in s.yaml")
    assert "sweep" not in yaml.safe_load(text)
    loaded = load_scenario(best)
    assert loaded.sweep is None and loaded.name == "block plan (best of sweep: v0002)"
    assert loaded.content_hash == scenario_from_dict(v.data).content_hash
    assert list(loaded.planning.goal[:2]) == [500, 2000]
    status, out, _ = _run(["plan", str(best), "--out", str(tmp_path / "plan")], capsys)
    assert status == 0 and f"duration: {duration:.3f} s" in out
    status, out, _ = _run(["map", str(best), "--out", str(tmp_path / "map"), "--resolution",
                           "400"], capsys)
    assert status == 0 and (tmp_path / "map" / "map.csv").exists()


def test_every_metric_of_a_line_control_set(tmp_path):
    sc = load_scenario(write_scenario(tmp_path / "s.yaml", BLOCK_PLAN))
    vs = expand_variants(sc)
    values = [evaluate(t)["values"] for t in tasks_for(sc, vs)]
    for v in values:  # a frictionless fence: straight pushes only (Section V-C)
        assert v["turning_radius_cw"] == v["turning_radius_ccw"] == math.inf
        assert v["translation_width"] == pytest.approx(0.0, abs=1e-6)
    d = [v["plan_duration"] for v in values[::2]]  # 200 mm/s, rounded up to the time grid
    assert 2500 / 200 <= d[0] < 2500 / 200 + MAX_DT and 1500 / 200 <= d[1] < 1500 / 200 + MAX_DT
    assert d[2] is None  # the goal is off the only line of P pushes


# --------------------------------------------------------------------------- directory lock


def test_run_lock_admits_one_output_set_and_refuses_other_runs(tmp_path):
    with output_dir_lock(tmp_path / "o") as out:
        with output_dir_lock(out) as again:  # the run's own hold is reused ...
            assert again == out
        with pytest.raises(UsageError, match="another stable-transport run"), \
                hold_output_dir(out):  # ... a second hold is refused
            pass  # noqa: SIM117
        with output_set(out, ("a",)) as stage:
            (stage / "a").write_text("1")
            with pytest.raises(UsageError, match="another"), output_set(out, ("a",)):
                pass
        with output_set(out, ("a",)) as stage:  # a second set after the first is fine
            (stage / "a").write_text("2")
    assert (tmp_path / "o" / "a").read_text() == "2"
    with output_set(tmp_path / "o", ("a",)):  # released
        pass


def test_scenario_error_for_a_sweepless_scenario_in_python(tmp_path):
    from stable_transport.sweep import run_sweep

    sc = scenario_from_dict({k: v for k, v in TWO_PARTS.items() if k != "sweep"})
    with pytest.raises(ScenarioError, match="no sweep: section"):
        run_sweep(sc, tmp_path / "o")


# --------------------------------------------------------------------------- set-up costs


def test_warm_up_leaves_no_trace_in_the_caches(tmp_path, monkeypatch):
    """The workers' warm-up (run at cluster start) writes nothing to the on-disk cache and
    leaves the control-set memo as it found it, so it cannot change any variant's row."""
    from stable_transport import control_set
    from stable_transport.sweep.metrics import warm_up

    monkeypatch.setenv("STABLE_TRANSPORT_CACHE", str(tmp_path / "cache"))
    from collections import OrderedDict

    full = OrderedDict((("filler", k), None) for k in range(control_set._MEMO_SIZE))
    monkeypatch.setattr(control_set, "_MEMO", full)  # a full memo: the warm-up evicts nothing
    before = list(control_set._MEMO)
    seconds = warm_up(("translation_width", "sphere_coverage", "turning_radius"))
    assert seconds >= 0.0 and list(control_set._MEMO) == before
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").rglob("*"))
    import sys

    assert {"highspy", "PyNormaliz", "flint", "scipy.optimize", "scipy.sparse",
            "scipy.spatial", "stable_transport.cache"} <= set(sys.modules)


def test_the_cli_runs_one_blas_thread_unless_the_environment_says(monkeypatch):
    threadpoolctl = pytest.importorskip("threadpoolctl")

    def blas_threads():
        return {i["num_threads"] for i in threadpoolctl.threadpool_info()
                if i["user_api"] == "blas"}

    for name in cli.BLAS_THREAD_VARIABLES:  # recorded, so that the test leaves them as found
        monkeypatch.setenv(name, "")
        monkeypatch.delenv(name)
    limiter = cli.one_blas_thread()
    try:
        assert os.environ["OPENBLAS_NUM_THREADS"] == "1" and blas_threads() <= {1}
    finally:
        limiter.restore_original_limits()
    monkeypatch.setenv("OMP_NUM_THREADS", "2")  # the environment decides
    assert cli.one_blas_thread() is None


def test_bundled_fixture_study_and_its_documented_gain(scenario_path):
    """scenarios/sweep_fixture_fig9.yaml: 36 distinct variants; the paper's L (v0002) and the
    best fixture (v0026, a shelf to x = 550) at contact_mu 0.5 have the metrics that
    docs/sweeps.md quotes (+12.7% sphere coverage, ccw turn 698 -> 462)."""
    sc = load_scenario(scenario_path("sweep_fixture_fig9"))
    vs = expand_variants(sc)
    assert len(vs) == 36 and len({v.content for v in vs}) == 36
    by_id = {v.id: v for v in vs}
    rows = {i: evaluate(t) for i, t in zip(("v0002", "v0026"),
                                           tasks_for(sc, [by_id["v0002"], by_id["v0026"]]),
                                           strict=True)}
    paper, best = rows["v0002"]["values"], rows["v0026"]["values"]
    assert by_id["v0026"].values[0][1] == [550, -20] and by_id["v0026"].values[1] == 0.5
    assert paper["sphere_coverage"] == 0.08875 and best["sphere_coverage"] == 0.1
    assert round(paper["turning_radius_ccw"]) == 698 and round(best["turning_radius_ccw"]) == 462
    assert round(paper["turning_radius_cw"]) == 904 and round(best["turning_radius_cw"]) == 845
    assert best["translation_width"] - paper["translation_width"] == pytest.approx(1.42, abs=0.01)


# --------------------------------------------------------------------------- the engine


def test_workers_is_bounded_and_says_why(tmp_path, capsys):
    from stable_transport.sweep import engine

    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS)
    top = engine.max_workers()
    for n in ("99999999999999999999", str(top + 1)):
        status, _, err = _run(["sweep", str(f), "--out", str(tmp_path / "o"), "--workers", n],
                              capsys)
        assert status == 2 and err.count("\n") == 1, err
        assert err.startswith(f"stable-transport sweep: --workers: give 1 to {top} worker "
                              "processes"), err
        assert "more only add memory and start-up" in err and "--scheduler" in err
    assert not (tmp_path / "o" / "sweep.csv").exists()  # refused before anything ran


def test_auto_engine_pays_for_processes_only_when_the_work_does(monkeypatch):
    from stable_transport.sweep import engine

    monkeypatch.setattr(engine, "default_workers", lambda: 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.0, 0.0, 0.0))
    assert engine.startup_estimate(2) == engine.STARTUP_SECONDS  # a quiet machine
    s = engine.STARTUP_SECONDS
    # 2 workers save half of the remaining work: they pay when that is PAYOFF start-ups
    assert engine.processes_pay(1000, 4 * s / 1000, 2)
    assert not engine.processes_pay(1000, 3.9 * s / 1000, 2)
    assert not engine.processes_pay(3, 100.0, 2)  # too few variants to share out
    assert not engine.processes_pay(1000, 100.0, 1)  # one core: nothing to gain
    monkeypatch.setattr(os, "getloadavg", lambda: (5.0, 0.0, 0.0))  # 4 others on 2 cores
    assert engine.startup_estimate(2) == pytest.approx(3 * s)


def test_auto_engine_runs_a_few_quick_variants_in_this_process(tmp_path, capsys,
                                                             monkeypatch):
    from stable_transport.sweep import engine

    started = []
    monkeypatch.setattr(engine, "dask_client", lambda *a, **k: started.append(a))
    monkeypatch.setattr(engine, "startup_estimate", lambda k: 1e9)  # never pays
    f = write_scenario(tmp_path / "s.yaml", TWO_PARTS)
    status, out, err = _run(["sweep", str(f), "--out", str(tmp_path / "o")], capsys)
    assert status == 0 and err == "", err
    assert "evaluated 8 in " in out and " in this process (8 variants of about " in out
    assert started == []
    rows = (tmp_path / "o" / "sweep.csv").read_text().splitlines()
    assert len(rows) == 9


def test_auto_engine_hands_the_rest_to_processes_when_they_pay(tmp_path, monkeypatch):
    """The decision point, without a cluster: with processes that pay, the remaining tasks go
    to them after two variants here (the first variant, slower than a start-up, would be
    trusted alone), in order, none twice."""
    from stable_transport.sweep import engine
    from stable_transport.sweep.metrics import Task

    monkeypatch.setattr(engine, "default_workers", lambda: 2)
    monkeypatch.setattr(engine, "startup_estimate", lambda k: 60.0)
    monkeypatch.setattr(engine, "processes_pay", lambda remaining, cost, k: True)
    ran_here, handed = [], []
    monkeypatch.setattr(engine, "evaluate", lambda t: ran_here.append(t.id) or {"id": t.id})

    class Client:
        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

    monkeypatch.setattr(engine, "dask_client", lambda *a, **k: Client())
    monkeypatch.setattr(engine, "n_workers", lambda client: 2)
    monkeypatch.setattr(engine, "run_tasks",
                        lambda client, tasks, on_result: handed.extend(t.id for t in tasks))
    tasks = (Task(id=f"v{i:04d}", content="", data={}, file="", metrics=(), plan_steps=1)
             for i in range(10))
    used = engine.run_local(tasks, 10, lambda task, row: None)
    assert ran_here == ["v0000", "v0001"]  # the first one's cost alone is not trusted
    assert handed == [f"v{i:04d}" for i in range(2, 10)]
    assert (used.in_process, used.workers) == (2, 2)


def test_auto_engine_goes_on_in_this_process_when_processes_do_not_start(monkeypatch):
    from stable_transport.errors import StableTransportError
    from stable_transport.sweep import engine
    from stable_transport.sweep.metrics import Task

    monkeypatch.setattr(engine, "default_workers", lambda: 2)
    monkeypatch.setattr(engine, "startup_estimate", lambda k: 60.0)
    monkeypatch.setattr(engine, "processes_pay", lambda remaining, cost, k: True)
    monkeypatch.setattr(engine, "evaluate", lambda t: {"id": t.id})

    def no_cluster(*a, **k):
        raise StableTransportError("the embedded Dask cluster did not start")

    monkeypatch.setattr(engine, "dask_client", no_cluster)
    rows, notes = [], []
    tasks = (Task(id=f"v{i:04d}", content="", data={}, file="", metrics=(), plan_steps=1)
             for i in range(6))
    used = engine.run_local(tasks, 6, lambda task, row: rows.append(row["id"]),
                            note=notes.append)
    assert rows == [f"v{i:04d}" for i in range(6)]  # every variant once, in order
    assert (used.in_process, used.workers) == (6, 0)
    assert len(notes) == 1 and "going on in this process" in notes[0]
