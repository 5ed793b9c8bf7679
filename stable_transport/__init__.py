"""stable-transport: which pushing motions keep a planar assembly together (P, I, U),
twist-space maps, and stable-push path planning.

The public API is what the command line computes about pushing motions, and nothing more:
the model (:class:`Part`, :class:`Pusher`, :class:`Contact`, :class:`Assembly`), twists
(:func:`cor_twist`, :func:`translation_twist`, :func:`twist_cor`), scenario files
(:func:`load_scenario`), the labels of ``classify`` and ``map`` (:func:`classify`,
:func:`analyze`, :func:`margin`, :func:`stable_translations`), the independent re-check that
certifies a planned path's pushes (:func:`certify`, the "certificate" line of ``plan``) and
whether a P push is the only consistent contact mode (:func:`uniqueness`, ``unique`` in
``classify --json``), and the errors; from Python and notebooks, planning
(:func:`plan`, a ``PlanResult`` whose :class:`Trajectory` gives numpy columns with
``sample()`` or a pandas ``DataFrame`` with ``to_pandas()``), the figures as matplotlib
``Figure`` objects (:func:`path_figure`, :func:`map_figures`), the standard-library
:data:`logger` (``"stable_transport"``) and :data:`__version__`. Maps
(:mod:`stable_transport.twist_map`), control sets (:mod:`stable_transport.control_set`), the
planner's internals (:mod:`stable_transport.planners`) and simulation
(:mod:`stable_transport.simulation`) are imported from their modules.

The names are imported when first used (PEP 562), so ``import stable_transport`` and the
command line's start-up stay cheap (``map`` forks its figure process before numpy is loaded,
:mod:`stable_transport.figure_process`); ``from stable_transport import classify`` works as
usual.
"""

from __future__ import annotations

import importlib
import sys
import types

TYPE_CHECKING = False  # (typing.TYPE_CHECKING without importing typing: the entry point,
# stable_transport._start, installs its signal handlers right after this module runs)

__version__ = "0.2.0"
"""The package's version (``stable-transport --version``; pyproject.toml reads it from here)."""

_EXPORTS = {
    "errors": ("ModelError", "PlanningFailed", "ScenarioError", "SolverError",
               "StableTransportError"),
    "labels": ("Certificate", "Classification", "Label", "TranslationSet", "analyze", "certify",
               "classify", "margin", "stable_translations"),
    "model": ("PUSHER", "Assembly", "Contact", "Part", "Pusher"),
    "notebook": ("logger", "map_figures", "path_figure", "plan"),
    "scenario": ("Scenario", "load_scenario"),
    "trajectory": ("Trajectory",),
    "twist": ("cor_twist", "translation_twist", "twist_cor"),
    "uniqueness": ("Uniqueness", "uniqueness"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # the next lookup is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """``stable_transport.uniqueness`` is the function, as with an eager ``from .uniqueness
    import uniqueness``, also after its submodule is first imported (the import system then
    binds the package attribute to the submodule: that one binding is ignored). Any other
    value assigned (``monkeypatch.setattr``, ``mock.patch``) is kept until deleted."""

    @property
    def uniqueness(self):
        override = self.__dict__.get("_uniqueness_override")
        if override is not None:
            return override
        return importlib.import_module(".uniqueness", __name__).uniqueness

    @uniqueness.setter
    def uniqueness(self, value) -> None:
        if isinstance(value, types.ModuleType) and value.__name__ == f"{__name__}.uniqueness":
            return  # the import system binding the submodule
        self.__dict__["_uniqueness_override"] = value

    @uniqueness.deleter
    def uniqueness(self) -> None:
        self.__dict__.pop("_uniqueness_override", None)


sys.modules[__name__].__class__ = _Package


if TYPE_CHECKING:  # the same names, for type checkers (F401 is off for this file)
    from .errors import (
        ModelError,
        PlanningFailed,
        ScenarioError,
        SolverError,
        StableTransportError,
    )
    from .labels import (
        Certificate,
        Classification,
        Label,
        TranslationSet,
        analyze,
        certify,
        classify,
        margin,
        stable_translations,
    )
    from .model import PUSHER, Assembly, Contact, Part, Pusher
    from .notebook import logger, map_figures, path_figure, plan
    from .scenario import Scenario, load_scenario
    from .trajectory import Trajectory
    from .twist import cor_twist, translation_twist, twist_cor
    from .uniqueness import Uniqueness, uniqueness
