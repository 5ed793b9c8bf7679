"""Sweep variants: the scenario's raw YAML mapping with values substituted at key paths.

The variants are the Cartesian product of the ``sweep.vary`` axes, in row-major order (the
first axis varies slowest); variant ``i`` has the id ``v{i:04d}``. Each variant's data is the
scenario mapping without its ``sweep:`` section (a variant is one scenario) with every axis's
value put at its key path (a whole value replaced: a number, a polygon, a part). Its
``content`` hash (sha256 of the canonical JSON of the data and the evaluation settings) keys
``--resume``: a row is reused only while the variant's id and content are both unchanged.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from ..scenario import Scenario, SweepSpec

EVALUATION_VERSION = "sweep1"
"""Bump when a metric's definition changes: it is part of every variant's hash."""


@dataclass(frozen=True)
class Variant:
    """One scenario of a sweep: ``index`` in the product, ``id`` (``v0007``), the swept
    ``values`` (one per ``sweep.vary`` axis, in order), the complete scenario ``data``
    (plain YAML types) and the ``content`` hash."""

    index: int
    id: str
    values: tuple
    data: dict
    content: str


def substitute(data: Mapping, path: tuple, value) -> dict:
    """A deep copy of ``data`` with ``value`` at ``path`` (names and list indices; the path
    was checked against the scenario by :mod:`stable_transport.scenario`).

    >>> substitute({"parts": [{"mass": 1}, {"mass": 2}]}, ("parts", 1, "mass"), 5)
    {'parts': [{'mass': 1}, {'mass': 5}]}
    """
    out = copy.deepcopy(dict(data))
    node = out
    for step in path[:-1]:
        node = node[step]
    node[path[-1]] = copy.deepcopy(value)
    return out


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=repr)


def variant_hash(data: Mapping, spec: SweepSpec) -> str:
    """sha256 (16 hex digits) of a variant's data and what its row depends on besides it."""
    doc = {"data": data, "metrics": list(spec.metrics), "plan_steps": spec.plan_steps,
           "version": EVALUATION_VERSION}
    return hashlib.sha256(_canonical(doc).encode()).hexdigest()[:16]


def variant_id(index: int) -> str:
    return f"v{index:04d}"


def _put(node, path: tuple, value):
    """``node`` with ``value`` at ``path``, copying only the containers on the path (the rest
    is shared with ``node``, which is left as it was)."""
    if not path:
        return value
    head, rest = path[0], path[1:]
    out = list(node) if isinstance(node, list) else dict(node)
    out[head] = _put(node[head], rest, value)
    return out


def variant_data(base: Mapping, spec: SweepSpec, values) -> dict:
    """The data of the variant with these axis ``values``: ``base`` (the scenario without its
    ``sweep:`` section) with each value at its axis's key path. Shares every untouched value
    with ``base`` and the values themselves: copy it before changing anything."""
    data = dict(base)
    for axis, value in zip(spec.vary, values, strict=True):
        data = _put(data, axis.path, value)
    return data


def base_data(scenario: Scenario) -> dict:
    """The scenario's mapping without its ``sweep:`` section (what every variant starts from)."""
    return {k: v for k, v in scenario.raw.items() if k != "sweep"}


def count_variants(spec: SweepSpec) -> int:
    n = 1
    for axis in spec.vary:
        n *= len(axis.values)
    return n


def iter_variants(scenario: Scenario) -> Iterator[Variant]:
    """Every variant of the scenario's ``sweep:`` section, in product order, one at a time (a
    sweep of 100 000 variants never holds them all). Each variant's ``data`` shares its
    untouched values with the scenario's and the other variants' (:func:`variant_data`): read
    it, or copy it first (:func:`expand_variants` gives independent copies)."""
    spec = scenario.sweep
    if spec is None:
        raise ValueError("the scenario has no sweep: section")
    base = base_data(scenario)
    for i, values in enumerate(itertools.product(*(v.values for v in spec.vary))):
        data = variant_data(base, spec, values)
        yield Variant(index=i, id=variant_id(i), values=tuple(values), data=data,
                      content=variant_hash(data, spec))


def expand_variants(scenario: Scenario) -> list[Variant]:
    """Every variant of the scenario's ``sweep:`` section, in product order, each with data
    of its own (a deep copy)."""
    return [Variant(index=v.index, id=v.id, values=v.values, data=copy.deepcopy(v.data),
                    content=v.content) for v in iter_variants(scenario)]
