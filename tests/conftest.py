"""Shared fixtures: paths of the shipped scenarios in ``scenarios/``."""

from __future__ import annotations

from pathlib import Path

import pytest

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
SHIPPED = tuple(sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml")))


def shipped_path(name: str) -> Path:
    """Path of the shipped scenario ``scenarios/<name>.yaml`` (fails the test if missing)."""
    path = SCENARIO_DIR / f"{name}.yaml"
    if not path.is_file():
        pytest.fail(f"no shipped scenario {name!r} (have: {', '.join(SHIPPED)})")
    return path


@pytest.fixture
def scenario_path():
    """``scenario_path("paper_fig9")`` -> Path of ``scenarios/paper_fig9.yaml``."""
    return shipped_path


@pytest.fixture(params=SHIPPED)
def shipped_scenario_path(request) -> Path:
    """Every shipped scenario, one test per file."""
    return shipped_path(request.param)


@pytest.fixture
def block_frictionless_path() -> Path:
    return shipped_path("block_frictionless")


@pytest.fixture
def block_friction_path() -> Path:
    return shipped_path("block_friction")


@pytest.fixture
def paper_fig9_path() -> Path:
    return shipped_path("paper_fig9")


@pytest.fixture
def paper_fig11_path() -> Path:
    return shipped_path("paper_fig11")


@pytest.fixture
def experiment_path() -> Path:
    return shipped_path("experiment")


@pytest.fixture
def corridor_path() -> Path:
    return shipped_path("corridor")


@pytest.fixture
def warehouse_path() -> Path:
    return shipped_path("warehouse")


@pytest.fixture
def blocked_goal_path() -> Path:
    return shipped_path("blocked_goal")


@pytest.fixture(autouse=True, scope="session")
def _private_cache(tmp_path_factory):
    """Keep the on-disk caches (wrench cones, control sets) of the tests out of ~/.cache."""
    import os

    old = os.environ.get("STABLE_TRANSPORT_CACHE")
    os.environ["STABLE_TRANSPORT_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("STABLE_TRANSPORT_CACHE", None)
    else:
        os.environ["STABLE_TRANSPORT_CACHE"] = old
