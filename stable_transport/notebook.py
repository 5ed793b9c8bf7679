"""The package's front door from Python (a script or a notebook): plan a scenario, draw its
figures as matplotlib ``Figure`` objects (a notebook shows them as they are), and log through
the standard :mod:`logging` module (logger ``"stable_transport"``, silent unless configured).

.. code-block:: python

    import stable_transport as st
    result = st.plan("scenarios/open_floor.yaml", seed=1, steps=2000)
    rows = result.trajectory.sample()        # numpy arrays: t, x, y, theta, vx, vy, w, ...
    fig = st.path_figure(result, "scenarios/open_floor.yaml")  # a matplotlib Figure
    cor, sphere = st.map_figures("scenarios/paper_fig9.yaml")

These wrap the command line's own functions (:func:`stable_transport.planners.plan.plan`,
:func:`stable_transport.twist_map.cor_map`, :mod:`stable_transport.plotting`); everything is
imported when first called.
"""

from __future__ import annotations

import logging
from pathlib import Path

logger = logging.getLogger("stable_transport")
"""The package's logger: ``logging.basicConfig(level=logging.INFO)`` shows what it says."""
logger.addHandler(logging.NullHandler())


def _scenario(scenario):
    """A :class:`~stable_transport.scenario.Scenario`, or the path of its YAML file."""
    if isinstance(scenario, (str, Path)):
        from .scenario import load_scenario

        return load_scenario(scenario)
    return scenario


def plan(scenario, *, planner: str | None = None, time_limit: float | None = None,
         seed: int | None = None, steps: int | None = None, out_dir=None):
    """Plan the scenario's ``planning:`` query (a :class:`~stable_transport.scenario.Scenario`
    or the path of its YAML file), as ``stable-transport plan`` does: returns the
    ``PlanResult`` (``.trajectory``, ``.duration`` in seconds, ``.lower_bound``,
    ``.certificate``...); raises :class:`~stable_transport.errors.PlanningFailed` when no
    certified path is found. ``steps`` makes the run repeat exactly (a budget of propagation
    steps); ``out_dir`` also writes ``trajectory.csv`` and ``path.png`` there."""
    from .planners.plan import plan as _plan

    sc = _scenario(scenario)
    logger.info("planning %s (planner %s, time limit %s s, seed %s, steps %s)",
                getattr(sc, "name", "?"), planner or "default", time_limit, seed, steps)
    result = _plan(sc, planner=planner, time_limit=time_limit, seed=seed, steps=steps,
                   out_dir=out_dir)
    logger.info("planned %s: %.6g s in %d segments", getattr(sc, "name", "?"),
                result.trajectory.duration, result.trajectory.n_segments)
    return result


def path_figure(result, scenario):
    """The figure ``plan`` writes as ``path.png`` (a matplotlib ``Figure``) of ``result``, a
    plan of ``scenario`` (or its file): the workspace, obstacles, the path of the assembly
    frame and the assembly at each segment's start."""
    import numpy as np

    from .planners.collision import assembly_bodies
    from .planners.plotting import path_figure as _figure

    sc = _scenario(scenario)
    spec, traj = sc.planning, result.trajectory
    if traj.n_segments:
        rows = traj.sample()
        poses = np.column_stack([rows["x"], rows["y"], rows["theta"]])
    else:
        poses = np.asarray(traj.start, float)[None]
    return _figure(workspace=spec.workspace, obstacles=spec.obstacles,
                   bodies=assembly_bodies(sc.assembly), start=spec.start, goal=spec.goal,
                   poses=poses, footprints=traj.segment_starts(),
                   title=f"{sc.name}: {result.planner}, {traj.duration:.1f} s",
                   goal_tolerance=spec.goal_tolerance_position)


def map_figures(scenario, *, region=None, resolution: float | None = None,
                margin: bool = False):
    """The two figures of ``stable-transport map`` (matplotlib ``Figure`` objects): the COR
    map (P/I/U regions, both senses) and the P twists on the velocity sphere."""
    from .cli import map_settings
    from .plotting import plot_cor_map, plot_sphere
    from .twist_map import cor_map, sphere_points

    sc = _scenario(scenario)
    settings = map_settings(sc)
    m = cor_map(sc.assembly, region=region if region is not None else settings.get("region"),
                resolution=resolution or settings.get("resolution"))
    name = getattr(sc, "name", None)
    cor = plot_cor_map(m, sc.assembly, margin=margin, units=sc.units.get("length"), title=name)
    sphere = plot_sphere(sphere_points(m, settings.get("length_scale")), title=name)
    return cor, sphere


__all__ = ["logger", "map_figures", "path_figure", "plan"]
