"""The public door from Python (issue 19.6): ``stable_transport.plan``, ``__version__`` and
``--version``, the ``logging`` logger, figures as matplotlib Figures, ``Trajectory.to_pandas``,
and the README's notebook example, executed as it is."""

from __future__ import annotations

import logging
import re
import sys
from pathlib import Path

import numpy as np
import pytest

import stable_transport as st
from stable_transport.cli import main

ROOT = Path(__file__).resolve().parents[1]


def _readme_python_block() -> str:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## From Python and notebooks"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_notebook_example_runs_as_it_is(tmp_path, monkeypatch, caplog):
    from matplotlib.figure import Figure

    code = _readme_python_block()
    monkeypatch.chdir(ROOT)  # the example's relative scenario paths
    namespace: dict = {}
    with caplog.at_level(logging.INFO, logger="stable_transport"):
        monkeypatch.setattr(logging, "basicConfig", lambda **kw: None)  # pytest's handlers
        # the figure is saved where the example says, inside the temporary directory
        exec(compile(code.replace('"path.png"', repr(str(tmp_path / "path.png"))),
                     "README.md", "exec"), namespace)
    assert list(namespace["st"].classify(namespace["sc"].assembly, namespace["twists"])) == \
        ["P", "P"]
    result = namespace["result"]
    assert result.trajectory.certified and result.duration >= result.lower_bound.duration
    assert isinstance(namespace["fig"], Figure)
    assert (tmp_path / "path.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = namespace["rows"]
    assert np.isclose(rows["t"][-1], result.duration)
    assert any(r.name == "stable_transport" and r.getMessage().startswith("planning ")
               for r in caplog.records)


def test_version_everywhere(capsys):
    assert re.fullmatch(r"\d+\.\d+\.\d+", st.__version__)
    with pytest.raises(SystemExit) as ex:
        main(["--version"])
    assert ex.value.code == 0
    assert capsys.readouterr().out.strip() == f"stable-transport {st.__version__}"
    try:
        import tomllib
    except ImportError:  # pragma: no cover - Python 3.10
        tomllib = pytest.importorskip("tomli")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" in project["project"]["dynamic"]  # read from stable_transport.__version__
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {
        "attr": "stable_transport.__version__"}


def test_the_logger_is_the_standard_one_and_silent_by_default():
    assert st.logger is logging.getLogger("stable_transport")
    assert any(isinstance(h, logging.NullHandler) for h in st.logger.handlers)


def test_plan_takes_a_scenario_or_its_file_and_matches_the_planner():
    from stable_transport.planners.plan import plan

    path = ROOT / "scenarios" / "open_floor.yaml"
    a = st.plan(str(path), seed=2, steps=1500)
    b = plan(st.load_scenario(path), seed=2, steps=1500)
    assert a.trajectory.duration == b.trajectory.duration
    assert np.array_equal(a.trajectory.twists, b.trajectory.twists)


def test_map_figures_are_matplotlib_figures():
    from matplotlib.figure import Figure

    cor, sphere = st.map_figures(ROOT / "scenarios" / "block_frictionless.yaml")
    assert isinstance(cor, Figure) and isinstance(sphere, Figure)


def test_to_pandas_has_the_csv_columns_or_says_what_to_install(monkeypatch):
    from stable_transport.trajectory import CSV_COLUMNS, Trajectory

    traj = Trajectory(start=np.zeros(3), twists=np.array([[1.0, 0.0, 0.0]]),
                      durations=np.array([1.0]), labels=np.array(["P"]),
                      margins=np.array([0.5]), dt=0.25)
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="pip install pandas"):
            traj.to_pandas()
        monkeypatch.setitem(sys.modules, "pandas", _FakePandas())
    df = traj.to_pandas()
    assert list(df.columns) == list(CSV_COLUMNS)
    assert np.allclose(np.asarray(df["t"]), [0, 0.25, 0.5, 0.75, 1.0])
    assert np.allclose(np.asarray(df["x"]), [0, 0.25, 0.5, 0.75, 1.0])


class _FakePandas:
    """Where pandas is not installed: a DataFrame that keeps what it was given."""

    class DataFrame:
        def __init__(self, data, columns):
            self.columns, self._data = list(columns), dict(data)

        def __getitem__(self, key):
            return self._data[key]


def test_the_build_refuses_an_unsupported_python_early_with_what_to_do():
    """pip 24.2 on Python 3.13 downloaded numpy and scipy, then failed on ompl==1.7.0 (issue
    19.7): the build backend refuses first, saying which Python to use."""
    sys.path.insert(0, str(ROOT / "buildtools"))
    try:
        import stable_transport_build as backend
    finally:
        sys.path.remove(str(ROOT / "buildtools"))
    for ok in ((3, 10), (3, 11), (3, 12)):
        backend.check_python(ok)
    for bad in ((3, 9), (3, 13), (3, 14)):
        with pytest.raises(SystemExit, match=r"CPython 3\.10 to 3\.12.*python3\.12 -m venv"):
            backend.check_python(bad)
    try:
        import tomllib
    except ImportError:  # pragma: no cover - Python 3.10
        tomllib = pytest.importorskip("tomli")
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert project["build-system"]["build-backend"] == "stable_transport_build"
    assert project["project"]["requires-python"] == ">=3.10,<3.13"  # the same bounds
    for hook in ("build_wheel", "build_sdist", "build_editable", "get_requires_for_build_wheel",
                 "prepare_metadata_for_build_wheel"):
        assert callable(getattr(backend, hook)), hook
