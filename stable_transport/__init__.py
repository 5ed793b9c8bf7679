"""stable-transport: which pushing motions keep a planar assembly together (P, I, U),
twist-space maps, and stable-push path planning."""

from .errors import ModelError, PlanningFailed, ScenarioError, SolverError, StableTransportError
from .labels import (
    Classification,
    Label,
    TranslationSet,
    analyze,
    classify,
    margin,
    stable_translations,
)
from .model import PUSHER, Assembly, Contact, Part, Pusher
from .twist import cor_twist, translation_twist, twist_cor

__all__ = [
    "PUSHER", "Assembly", "Classification", "Contact", "Label", "ModelError", "Part",
    "PlanningFailed", "Pusher", "ScenarioError", "SolverError", "StableTransportError",
    "TranslationSet", "analyze", "classify", "cor_twist", "margin", "stable_translations",
    "translation_twist", "twist_cor",
]

try:  # the scenario loader lands separately; keep the mechanics importable without it
    from .scenario import Scenario, load_scenario  # noqa: F401

    __all__ += ["Scenario", "load_scenario"]
except ImportError:  # pragma: no cover
    pass
