"""The build backend: setuptools' own, after one check of the Python that will run the package.

``ompl==1.7.0`` (the release whose SST planner can be built from Python) has wheels for
CPython 3.10-3.12 only. pip 24.2 does not refuse a local project (``pip install .``) on its
``requires-python``: on Python 3.13 it downloaded numpy and scipy and then failed on
``ompl==1.7.0`` (issue 19.7). The build backend runs first, with the Python being installed
for, so it refuses there, in one paragraph that says what to do.
"""

from __future__ import annotations

import sys

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F403 - the PEP 517 hooks, unchanged

SUPPORTED = ((3, 10), (3, 12))
"""Oldest and newest CPython minor versions (pyproject.toml's requires-python)."""


def check_python(version=None) -> None:
    """Raise ``SystemExit`` with what to do unless ``version`` (default: this Python) is
    supported."""
    v = tuple((version or sys.version_info)[:2])
    lo, hi = SUPPORTED
    if lo <= v <= hi:
        return
    raise SystemExit(
        f"stable-transport needs CPython {lo[0]}.{lo[1]} to {hi[0]}.{hi[1]} (this is "
        f"{v[0]}.{v[1]}): its planner needs ompl==1.7.0, which has wheels for those versions "
        "only. Create the environment with a supported Python, e.g. "
        "'python3.12 -m venv .venv' (pyenv install 3.12, or uv venv --python 3.12), "
        "then pip install -e '.[test]' again.")


def get_requires_for_build_wheel(config_settings=None):
    check_python()
    return _setuptools.get_requires_for_build_wheel(config_settings)


def get_requires_for_build_editable(config_settings=None):
    check_python()
    return _setuptools.get_requires_for_build_editable(config_settings)


def prepare_metadata_for_build_wheel(metadata_directory, config_settings=None):
    check_python()
    return _setuptools.prepare_metadata_for_build_wheel(metadata_directory, config_settings)


def prepare_metadata_for_build_editable(metadata_directory, config_settings=None):
    check_python()
    return _setuptools.prepare_metadata_for_build_editable(metadata_directory, config_settings)
