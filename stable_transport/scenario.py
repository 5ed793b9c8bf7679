"""Scenario files: YAML to model (the only module that knows the file format).

A scenario is a YAML mapping; every coordinate is in the assembly frame fixed to the pusher::

    name: block against a flat fence          # default: the file name without .yaml
    description: free text                    # optional
    units: {length: mm, mass: kg}             # optional strings, reported back as-is
    gravity: 9810                             # default 9.81 / 981 / 9810 for length m / cm / mm
    pusher: {polygon: [[x, y], ...]}          # may be non-convex
    parts:
      - {name: block, polygon: [[x, y], ...], mass: 1.0, mu_support: 0.3,
         cm: [x, y],                          # default: polygon centroid; must lie in the part
         support_radius: 206.2,               # default: farthest vertex from the CM (Sec. IV r)
         support_model: footprint,            # default: the top-level support_model
         support_area: [[x, y], ...]}         # footprint: default the part's polygon; or disk
    support_model: paper                      # paper (Sec. IV, default) or footprint
    contact_mu: 0.0                           # pushing friction of auto contacts (default 0)
    # mass, mu_support, contact_mu and a contact's mu may be intervals [lo, hi]: labels then
    # hold for every value in the box (P for all, I for all, else U; derivations.md Sec. 5)
    contact_tolerance: 1.0e-3                 # default 1e-6 x assembly size (bounding box diag.)
    contacts: auto                            # default; or a list of
      # - {part: block, other: pusher, point: [x, y], normal: [nx, ny], mu: 0.0}
    planning: {...}                           # optional, see PlanningSpec
    map: {region: [[x0, y0], [x1, y1]], resolution: 25, length_scale: 188}   # optional
    sweep: {...}                              # optional, see SweepSpec (docs/sweeps.md)

Rules the paper leaves open, decided here:

* ``gravity`` has a default only for the length units m, cm and mm; otherwise it is required.
  Labels do not depend on it.
* ``contacts: auto`` applies Section III to every part-part and part-pusher pair (see
  :func:`stable_transport.geometry.find_contacts`); a part-part contact takes ``part`` = the part
  listed first. Two convex corners touching with no common edge have no unique normal: an error
  (list those contacts explicitly).
* Every part must touch something, and every part must be joined to the pusher by a chain of
  contacts (a loose group could never be pushed): both are errors, for auto and listed contacts.
* Parts may touch each other and the pusher, never overlap (common area above
  ``contact_tolerance`` x assembly size).
* Planning: ``obstacles`` default to none, ``planner`` to ``lattice``, ``time_limit`` to 10 s and
  ``seed`` to 0, ``min_margin`` (the robustness margin every control twist keeps) to 0.25,
  ``require_unique`` (control twists must be unique P pushes, uniqueness.py) to false,
  ``steps`` (a deterministic work budget in propagation steps) to none, ``loops`` (``allow``:
  a full turn that makes the path faster is kept; ``avoid``: no full turn) to ``allow``;
  tolerances, speeds, the margin and the time limit must be positive. The assembly (pusher and
  parts) placed at ``start`` and at ``goal`` must lie inside the workspace and touch no obstacle.
  Angles are typed in degrees and stored in radians.

Every problem raises :class:`~stable_transport.errors.ScenarioError` naming the file, the key path
(e.g. ``parts[1].mass``) and what to fix.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from decimal import Decimal
from pathlib import Path

import numpy as np
import yaml
from shapely.geometry import Point, Polygon, box

from . import geometry, limits
from .errors import ModelError, ScenarioError
from .model import (
    PUSHER,
    SUPPORT_MODELS,
    Assembly,
    Contact,
    Part,
    Pusher,
    assembly_key,
    polygon_centroid,
)

PLANNERS = ("rrt", "kpiece1", "est", "sst", "lead", "legs", "lattice")
METRES_PER_UNIT = {"m": 1.0, "cm": 0.01, "mm": 0.001}
"""The length units (``units.length``) whose size in metres is known."""
GRAVITY_BY_LENGTH = {"m": 9.81, "cm": 981.0, "mm": 9810.0}
DEFAULT_RELATIVE_TOLERANCE = 1e-6

_TOP = ("name", "description", "units", "gravity", "pusher", "parts", "contact_mu",
        "contact_tolerance", "contacts", "planning", "map", "sweep", "support_model")
_PART = ("name", "polygon", "mass", "mu_support", "cm", "support_radius", "support_model",
         "support_area")
_CONTACT = ("part", "other", "point", "normal", "mu")
_PLANNING = ("workspace", "obstacles", "start", "goal", "goal_tolerance", "speed", "planner",
             "time_limit", "seed", "min_margin", "require_unique", "steps", "loops")
LOOPS = ("allow", "avoid")
"""``planning.loops``: ``allow`` keeps a full turn of the frame that makes the path faster;
``avoid`` plans without any (a tethered tool, a cable that must not wind up)."""
DEFAULT_MIN_MARGIN = 0.25
"""Default ``planning.min_margin``: the robustness margin (labels.py) every twist of the
control set must keep. In MuJoCo, frictional P pushes with margins below ~0.2 crept along
the pusher while those above ~0.25 held (benchmarks/sim_agreement.py)."""
_MAP = ("region", "resolution", "length_scale")
_SWEEP = ("vary", "metrics", "objective", "plan_steps")
_VARY = ("key", "values", "range")
SWEEP_METRICS = ("translation_width", "sphere_coverage", "turning_radius", "plan_duration")
"""Metrics a ``sweep:`` may ask for (computed by :mod:`stable_transport.sweep.metrics`)."""
SWEEP_OBJECTIVES = {"translation_width": "max", "sphere_coverage": "max",
                    "turning_radius": "min", "turning_radius_cw": "min",
                    "turning_radius_ccw": "min", "plan_duration": "min", "min_margin": "max"}
"""What ``sweep.objective`` may rank by, and its sense (``turning_radius``: the larger of the
clockwise and counter-clockwise radii, i.e. the worse sense)."""
MAX_SWEEP_VARIANTS = 100_000
DEFAULT_PLAN_STEPS = 6000
"""Propagation steps of the planner per variant (``sweep.plan_steps``): a step budget, not a
time limit, so a row repeats exactly on any machine (docs/sweeps.md: the planner's wall-clock
guard)."""


@dataclass(frozen=True)
class PlanningSpec:
    """The ``planning:`` section (issue 4). Poses are ``(x, y, theta)`` with theta in radians."""

    workspace: np.ndarray  # (2, 2): min corner, max corner
    obstacles: tuple[np.ndarray, ...]  # (k, 2) polygons
    start: np.ndarray  # (3,)
    goal: np.ndarray  # (3,)
    goal_tolerance_position: float
    goal_tolerance_angle: float  # radians
    speed_linear: float
    speed_angular: float  # rad/s
    planner: str  # one of PLANNERS, lower case
    time_limit: float  # seconds
    seed: int
    min_margin: float = DEFAULT_MIN_MARGIN  # least margin of every control-set twist
    require_unique: bool = False  # control twists must be unique P pushes (uniqueness.py)
    steps: int | None = None  # deterministic work budget in propagation steps (issue 8)
    loops: str = "allow"  # one of LOOPS: whether a path may make a full turn (issue 22)


@dataclass(frozen=True)
class MapSpec:
    """The ``map:`` section: the box of CORs to map, grid resolution, sphere length scale ell."""

    region: np.ndarray | None  # (2, 2): min corner, max corner
    resolution: float | None
    length_scale: float | None


@dataclass(frozen=True)
class SweepVary:
    """One axis of a sweep: the values substituted at one key path. ``path`` is the parsed
    ``key`` (names and list indices, e.g. ``('parts', 1, 'mass')``); ``values`` are plain YAML
    data (a ``range: [start, stop, count]`` is expanded to its evenly spaced numbers)."""

    key: str
    path: tuple
    values: tuple


@dataclass(frozen=True)
class SweepSpec:
    """The ``sweep:`` section (issue 10): the Cartesian product of every ``vary`` axis, the
    metrics computed per variant, the one that ranks them (``SWEEP_OBJECTIVES`` gives its
    sense), and the planner's step budget for ``plan_duration`` (its seed is the variant's
    ``planning.seed``, so a sweep may vary it)."""

    vary: tuple[SweepVary, ...]
    metrics: tuple[str, ...]
    objective: str
    plan_steps: int

    @property
    def n_variants(self) -> int:
        return math.prod(len(v.values) for v in self.vary)


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario. ``content_hash`` is the assembly's content key
    (:func:`~stable_transport.model.assembly_key`: parts, pusher, contacts, gravity): name,
    comments, planning and map do not change it."""

    name: str
    path: Path | None
    assembly: Assembly
    units: dict
    planning: PlanningSpec | None
    map: MapSpec | None
    raw: dict
    contact_tolerance: float
    sweep: SweepSpec | None = None

    @property
    def content_hash(self) -> str:
        return assembly_key(self.assembly)


# --------------------------------------------------------------------------- entry points


def load_scenario(path) -> Scenario:
    """Read and validate a scenario YAML file (at most ``limits.MAX_SCENARIO_BYTES`` bytes,
    nested at most ``limits.MAX_YAML_DEPTH`` levels)."""
    path = Path(path)
    file = str(path)
    text = _read_text(path, file)
    data = _parse_yaml(text, file)
    if data is None:
        raise ScenarioError("the file is empty; a scenario is a mapping with at least "
                            "'pusher' and 'parts'", file=file)
    return _build(data, file=file, path=path)


def _read_text(path: Path, file: str) -> str:
    """The file as text: a regular file (or a pipe) of at most MAX_SCENARIO_BYTES, UTF-8."""
    limit = limits.MAX_SCENARIO_BYTES
    try:
        if path.is_dir():
            raise ScenarioError("is a directory; give a scenario YAML file", file=file)
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ScenarioError(f"cannot read the scenario file ({exc.__class__.__name__}: "
                            f"{exc.strerror or exc})", file=file) from None
    if len(data) > limit:
        raise ScenarioError(f"the file is larger than {limit} bytes (limits.MAX_SCENARIO_BYTES);"
                            " a scenario is a few kB: remove the bulk (e.g. simplify polygons)",
                            file=file)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"is not UTF-8 text (byte {exc.start}: {data[exc.start]:#04x}); save "
                            "it as UTF-8", file=file) from None


def _parse_yaml(text: str, file: str):
    """Parse YAML with the duplicate-key-checking loader: the nesting depth is checked on the
    event stream, then the composed node graph is checked with its aliases expanded (size and
    depth, :func:`_check_graph`) before any Python object is built."""
    try:
        aliases = _check_depth(text, file)
        loader = _Loader(text)
        try:
            node = loader.get_single_node()
            if node is None:
                return None
            if aliases:  # without aliases the event stream's depth and the size limit suffice
                _check_graph(node, file)
            return loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = " ".join(x for x in (exc.context, exc.problem) if x)
        kind = "YAML error" if isinstance(exc, yaml.constructor.ConstructorError) else \
            "YAML syntax error"
        raise ScenarioError(f"{kind}{where}: {what}; fix the YAML", file=file) from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"YAML error: {' '.join(str(exc).split())}", file=file) from None
    except RecursionError:  # a safety net: _check_depth should have refused it
        raise ScenarioError(f"YAML nested too deeply (at most {limits.MAX_YAML_DEPTH} levels)",
                            file=file) from None


def _check_depth(text: str, file: str) -> bool:
    """Refuse YAML nested deeper than MAX_YAML_DEPTH before composing it (composition is
    recursive). The event stream is flat, so this cannot overflow any stack. Returns whether
    the text has aliases (then :func:`_check_graph` checks it expanded)."""
    depth, limit, aliases = 0, limits.MAX_YAML_DEPTH, False
    starts = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
    ends = (yaml.MappingEndEvent, yaml.SequenceEndEvent)
    for event in yaml.parse(text, Loader=_Loader):
        if isinstance(event, yaml.AliasEvent):
            aliases = True
        elif isinstance(event, starts):
            depth += 1
            if depth > limit:
                line = event.start_mark.line + 1 if event.start_mark else "?"
                raise ScenarioError(f"YAML nested more than {limit} levels deep at line {line} "
                                    "(limits.MAX_YAML_DEPTH; a scenario needs 5); flatten it",
                                    file=file)
        elif isinstance(event, ends):
            depth -= 1
    return aliases


def _check_graph(root, file: str) -> None:
    """Refuse a composed YAML document whose aliases, expanded, would make it larger than
    ``limits.MAX_YAML_NODES`` nodes or deeper than ``limits.MAX_YAML_DEPTH`` levels, or that
    refers to itself. Anchored nodes are shared in the graph, so this costs one visit per
    distinct node (iterative: no stack to overflow); the expanded size and depth of each node
    are memoized: size(n) = 1 + sum of its children's, depth(n) = 1 + the deepest child's. A
    billion-laughs document is refused here, before anything (a sweep's hash, a message
    quoting a value) could walk it expanded."""
    size_limit, depth_limit = limits.MAX_YAML_NODES, limits.MAX_YAML_DEPTH
    scalar, mapping = yaml.ScalarNode, yaml.MappingNode
    if isinstance(root, scalar):
        return
    done: dict[int, tuple[int, int]] = {}
    open_ids: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        nid = id(node)
        kids = ([x for pair in node.value for x in pair] if isinstance(node, mapping)
                else node.value)
        if not children_done:
            if nid in done:
                continue
            if nid in open_ids:
                raise _graph_error(file, root, node, "an alias refers to a node that contains it "
                                               "(a recursive structure); remove the alias")
            open_ids.add(nid)
            stack.append((node, True))
            stack.extend((k, False) for k in kids
                         if not isinstance(k, scalar) and id(k) not in done)
            continue
        open_ids.discard(nid)
        size = depth = 1
        for k in kids:
            if isinstance(k, scalar):
                size += 1
            else:
                ks, kd = done[id(k)]
                size += ks
                depth = max(depth, kd + 1)
        if size > size_limit:
            raise _graph_error(file, root, node, "with its aliases expanded this YAML value has "
                               f"more than {size_limit} nodes (limits.MAX_YAML_NODES: an alias "
                               "bomb?); write the values out or use fewer aliases")
        if depth > depth_limit:
            raise _graph_error(file, root, node, "with its aliases expanded the YAML is nested "
                               f"more than {depth_limit} levels deep (limits.MAX_YAML_DEPTH; a "
                               "scenario needs 5); flatten it")
        done[nid] = (size, depth)


def _graph_error(file: str, root, node, message: str) -> ScenarioError:
    """The error at ``node``, keyed by its first key path from ``root`` (e.g.
    ``sweep.vary[0].values[3]``) and its line."""
    mark = node.start_mark
    where = f"at line {mark.line + 1}: " if mark is not None else ""
    return ScenarioError(where + message, file=file, key=_node_key(root, node))


def _node_key(root, target) -> str | None:
    """The first key path from ``root`` to ``target`` in a composed YAML graph (each distinct
    node visited once, iteratively)."""
    seen: set[int] = set()
    stack: list[tuple[object, str]] = [(root, "")]
    while stack:
        node, key = stack.pop()
        if node is target:
            return key or None
        if id(node) in seen or isinstance(node, yaml.ScalarNode):
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            kids = [(v, _join(key, str(k.value) if isinstance(k, yaml.ScalarNode) else "?"))
                    for k, v in node.value]
        else:
            kids = [(v, f"{key}[{i}]") for i, v in enumerate(node.value)]
        stack.extend(reversed(kids))
    return None


def scenario_from_dict(data, *, file: str = "<dict>") -> Scenario:
    """Validate an already parsed scenario mapping (same rules as :func:`load_scenario`)."""
    return _build(data, file=file, path=None)


# --------------------------------------------------------------------------- YAML loader


_BaseLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: ~5x faster


class _Loader(_BaseLoader):
    """SafeLoader (libyaml when available) that rejects duplicate keys instead of silently
    keeping the last one (a key overriding one merged in with ``<<: *anchor`` is not a
    duplicate), and reads YAML 1.2 floats such as ``1e9`` as numbers, not text."""

    yaml_implicit_resolvers = {k: list(v) for k, v in
                               yaml.SafeLoader.yaml_implicit_resolvers.items()}

    def flatten_mapping(self, node):
        checked = self.__dict__.setdefault("_checked", set())
        if id(node) not in checked:  # each mapping's own keys, before merged keys join them
            checked.add(id(node))
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=False)
                try:
                    dup = key in seen
                    seen.add(key)
                except TypeError:
                    raise yaml.constructor.ConstructorError(
                        None, None, "a mapping key must be a plain value",
                        key_node.start_mark) from None
                if dup:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r}", key_node.start_mark)
        super().flatten_mapping(node)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."))


MAX_INT_LITERAL = 1000
"""Most digits of an integer literal (decimal, hex, octal, binary or sexagesimal): longer ones
are refused where they are read, before Python converts them (a 5,000-digit decimal exceeds
Python's int conversion limit; a hex literal of any length converts, but its value cannot
be printed). Shorter ones too large for a float are refused with their key path."""


def _construct_int(loader, node):
    text = str(node.value).lstrip("+-").lower()
    if text[:2] in ("0x", "0o", "0b"):
        text = text[2:]
    digits = sum(c.isalnum() for c in text)
    if digits > MAX_INT_LITERAL:
        raise yaml.constructor.ConstructorError(
            None, None, f"an integer literal of {digits} digits (at most {MAX_INT_LITERAL}); "
                        "write a number below 1e300", node.start_mark)
    return loader.construct_yaml_int(node)


_Loader.add_constructor("tag:yaml.org,2002:int", _construct_int)


def _construct_mapping(loader, node, deep=False):
    loader.flatten_mapping(node)  # checks duplicate keys
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


# --------------------------------------------------------------------------- typed reading


class _Reader:
    """Typed access to parsed YAML values; every failure names the file and key path."""

    def __init__(self, file: str):
        self.file = file

    def error(self, key: str | None, message: str) -> ScenarioError:
        return ScenarioError(message, file=self.file, key=key or None)

    def mapping(self, value, key: str, allowed, required=()) -> Mapping:
        if not isinstance(value, Mapping):
            what = "the file" if not key else "this key"
            raise self.error(key, f"{what} must be a mapping of 'key: value' lines, "
                                  f"got {_kind(value)}")
        for k in value:
            sub = _join(key, str(k))
            if not isinstance(k, str):
                raise self.error(sub, f"keys must be names, got {_kind(k)}")
            if k not in allowed:
                close = difflib.get_close_matches(k, allowed, n=1, cutoff=0.6)
                hint = (f"did you mean {close[0]!r}?" if close
                        else f"allowed keys: {', '.join(allowed)}")
                raise self.error(sub, f"unknown key {k!r} ({hint})")
        for k in required:
            if k not in value:
                raise self.error(_join(key, k), f"missing required key {k!r}")
        return value

    def number(self, value, key: str, *, positive=False, nonneg=False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            hint = ""
            if isinstance(value, str) and _is_float(value):
                hint = f" (YAML reads this as text; write {float(value)!r})"
            raise self.error(key, f"must be a number, got {_kind(value)}{hint}")
        try:
            x = float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise self.error(key, f"is too large ({_digits(value)} digits); write a "
                                  "number below 1e300") from None
        if not math.isfinite(x):
            raise self.error(key, f"must be a finite number, got {value}")
        if positive and not x > 0:
            raise self.error(key, f"must be positive, got {_fmt(x)}")
        if nonneg and not x >= 0:
            raise self.error(key, f"must be zero or positive, got {_fmt(x)}")
        return x

    def string(self, value, key: str) -> str:
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"must be a non-empty text, got {_kind(value)}")
        return value

    def vector(self, value, key: str, n: int, what: str = "") -> np.ndarray:
        what = what or "[" + ", ".join("xyz"[:n]) + "]"
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise self.error(key, f"must be a list of {n} numbers {what}, got {_kind(value)}")
        v = np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])
        big = np.flatnonzero(np.abs(v) > limits.MAX_ABS_COORDINATE)
        if big.size:
            raise self.error(f"{key}[{big[0]}]", f"{_fmt(v[big[0]])} is beyond "
                                                 f"{limits.MAX_ABS_COORDINATE:g} "
                                                 "(limits.MAX_ABS_COORDINATE); use a larger "
                                                 "length unit or move the origin")
        return v

    def points(self, value, key: str) -> np.ndarray:
        if not isinstance(value, (list, tuple)) or not value:
            raise self.error(key, f"must be a list of [x, y] points, got {_kind(value)}")
        if len(value) > limits.MAX_POLYGON_VERTICES:
            raise self.error(key, f"has {len(value)} vertices, more than "
                                  f"{limits.MAX_POLYGON_VERTICES} (limits.MAX_POLYGON_VERTICES)"
                                  "; simplify the polygon")
        return np.array([self.vector(p, f"{key}[{i}]", 2) for i, p in enumerate(value)])

    def within(self, x: float, key: str, lo: float, hi: float, limit: str, todo: str) -> None:
        """Refuse ``x`` outside ``[lo, hi]`` naming the limit and what to do."""
        if not lo <= x <= hi:
            raise self.error(key, f"{_fmt(x)} is outside [{_fmt(lo)}, {_fmt(hi)}] ({limit}); "
                                  f"{todo}")

    def polygon(self, value, key: str) -> np.ndarray:
        p = self.points(value, key)
        if len(p) > 3 and np.array_equal(p[0], p[-1]):
            p = p[:-1]  # a closed ring: drop the repeated first vertex
        problem = geometry.polygon_problem(p)
        if problem:
            raise self.error(key, f"polygon {problem}")
        return p

    def box(self, value, key: str) -> np.ndarray:
        b = self.points(value, key)
        if len(b) != 2 or not np.all(b[0] < b[1]):
            raise self.error(key, "must be [[xmin, ymin], [xmax, ymax]] with xmin < xmax and "
                                  f"ymin < ymax, got {value}")
        return b


def _digits(n: int) -> str:
    """How many decimal digits ``n`` has, without converting a huge one to text (Python
    refuses to above 4300 digits)."""
    bits = abs(int(n)).bit_length()
    if bits < 10_000:
        return str(len(str(abs(int(n)))))
    return f"about {int(bits * math.log10(2)) + 1}"


def _join(key: str, sub: str) -> str:
    return f"{key}.{sub}" if key else sub


def _kind(v) -> str:
    if v is None:
        return "nothing (null)"
    if isinstance(v, bool):
        return f"a boolean ({v})"
    if isinstance(v, Mapping):
        return "a mapping"
    if isinstance(v, (list, tuple)):
        return f"a list of {len(v)} items"
    if isinstance(v, str):
        return f"text {v!r}" if len(v) <= 60 else f"text {v[:50]!r}... ({len(v)} characters)"
    return f"{type(v).__name__} {v!r}"


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _fmt(x: float) -> str:
    return f"{x:g}"


def _pt(p) -> str:
    return "(" + ", ".join(_fmt(float(v)) for v in p) + ")"


# --------------------------------------------------------------------------- building


def _build(data, *, file: str, path: Path | None) -> Scenario:
    rd = _Reader(file)
    top = rd.mapping(data, "", _TOP, required=("pusher", "parts"))
    _check_counts(rd, top)
    default_name = path.stem if path is not None else "scenario"
    name = rd.string(top["name"], "name") if "name" in top else default_name
    if "description" in top:
        rd.string(top["description"], "description")
    units = _units(rd, top.get("units"))
    gravity = _gravity(rd, top, units)

    pusher_map = rd.mapping(top["pusher"], "pusher", ("polygon",), required=("polygon",))
    pusher_poly = rd.polygon(pusher_map["polygon"], "pusher.polygon")
    parts_raw = top["parts"]
    if not isinstance(parts_raw, list) or not parts_raw:
        raise rd.error("parts", f"must be a non-empty list of parts, got {_kind(parts_raw)}")
    polys = [rd.polygon(rd.mapping(p, f"parts[{i}]", _PART, required=_PART[:4])["polygon"],
                        f"parts[{i}].polygon") for i, p in enumerate(parts_raw)]

    size = geometry.size_of([pusher_poly, *polys])
    if "contact_tolerance" in top:
        tol = rd.number(top["contact_tolerance"], "contact_tolerance", positive=True)
    else:
        tol = DEFAULT_RELATIVE_TOLERANCE * size
    contact_mu = (_interval(rd, top["contact_mu"], "contact_mu", positive=False)
                  if "contact_mu" in top else 0.0)

    model = (_support_model(rd, top["support_model"], "support_model")
             if "support_model" in top else "paper")
    parts = _parts(rd, parts_raw, polys, tol, model)
    _check_assembly_limits(rd, top, pusher_poly, parts, size, tol, gravity)
    pusher = Pusher(pusher_poly)
    _check_overlaps(rd, parts, pusher, tol * size)
    contacts = _contacts(rd, top.get("contacts", "auto"), parts, pusher, contact_mu, tol)
    _check_contact_limits(rd, top, contacts)
    _check_connected(rd, parts, contacts, "contacts")
    try:
        assembly = Assembly(tuple(parts), pusher, tuple(contacts), gravity)
    except ModelError as exc:
        raise rd.error(None, str(exc)) from None

    planning = _planning(rd, top["planning"], assembly) if top.get("planning") is not None else None
    map_spec = _map(rd, top["map"]) if top.get("map") is not None else None
    _check_planning_limits(rd, planning, size)
    _check_map_limits(rd, map_spec, size)
    sweep = _sweep(rd, top["sweep"], top) if top.get("sweep") is not None else None
    return Scenario(name=name, path=path, assembly=assembly, units=units, planning=planning,
                    map=map_spec, raw=dict(top),
                    contact_tolerance=tol, sweep=sweep)


def _units(rd: _Reader, value) -> dict:
    if value is None:
        return {}
    u = rd.mapping(value, "units", ("length", "mass", "time"))
    return {k: rd.string(v, f"units.{k}") for k, v in u.items()}


def _gravity(rd: _Reader, top: Mapping, units: dict) -> float:
    if "gravity" in top:
        return rd.number(top["gravity"], "gravity", positive=True)
    length = units.get("length")
    if length in GRAVITY_BY_LENGTH:
        return GRAVITY_BY_LENGTH[length]
    raise rd.error("gravity", "missing required key 'gravity' (there is a default only for "
                              f"units.length m, cm or mm; got {length!r})")


def _support_model(rd: _Reader, value, key: str) -> str:
    if value not in SUPPORT_MODELS:
        raise rd.error(key, f"must be one of {', '.join(SUPPORT_MODELS)}, got {_kind(value)}")
    return value


def _support_area(rd: _Reader, value, key: str, poly: np.ndarray, cm, tol: float):
    """``disk`` or a simple polygon inside the part's polygon that contains the CM."""
    if isinstance(value, str):
        if value != "disk":
            raise rd.error(key, f"must be 'disk' or a polygon [[x, y], ...], got {value!r}")
        return "disk"
    area = rd.polygon(value, key)
    outside = Polygon(area).difference(Polygon(poly).buffer(tol)).area
    if outside > tol * Polygon(poly).length:
        raise rd.error(key, f"support area reaches outside the part's polygon (by area "
                            f"{_fmt(outside)}); keep it within the part")
    c = polygon_centroid(poly) if cm is None else cm
    if geometry.inside_distance(area, c) > tol:
        raise rd.error(key, f"support area does not contain the centre of mass {_pt(c)}; "
                            "pressure with its centre at the CM needs the CM inside it")
    return area


def _parts(rd: _Reader, parts_raw: list, polys: list, tol: float,
           model: str = "paper") -> list[Part]:
    parts, seen = [], {}
    for i, (raw, poly) in enumerate(zip(parts_raw, polys, strict=True)):
        key = f"parts[{i}]"
        name = rd.string(raw["name"], f"{key}.name")
        if name == "pusher":
            raise rd.error(f"{key}.name", "'pusher' names the pusher; choose another part name")
        if name in seen:
            raise rd.error(f"{key}.name",
                           f"duplicate part name {name!r} (also parts[{seen[name]}])")
        seen[name] = i
        mass = _interval(rd, raw["mass"], f"{key}.mass", positive=True)
        mu_s = _interval(rd, raw["mu_support"], f"{key}.mu_support", positive=True)
        ranges = {"mass_range": mass[1] if isinstance(mass, tuple) else None,
                  "mu_support_range": mu_s[1] if isinstance(mu_s, tuple) else None}
        mass, mu_s = _nominal(mass), _nominal(mu_s)
        cm = rd.vector(raw["cm"], f"{key}.cm", 2) if "cm" in raw else None
        r = (rd.number(raw["support_radius"], f"{key}.support_radius", positive=True)
             if "support_radius" in raw else None)
        if cm is not None and geometry.inside_distance(poly, cm) > tol:
            raise rd.error(f"{key}.cm", f"centre of mass {_pt(cm)} lies outside the part's "
                                        "polygon; move it inside")
        pm = (_support_model(rd, raw["support_model"], f"{key}.support_model")
              if "support_model" in raw else model)
        area = (_support_area(rd, raw["support_area"], f"{key}.support_area", poly, cm, tol)
                if "support_area" in raw else None)
        try:
            parts.append(Part(name, poly, mass, mu_s, cm=cm, support_radius=r,
                              support_model=pm, support_area=area, **ranges))
        except ModelError as exc:
            raise rd.error(key, str(exc)) from None
    return parts


def _check_overlaps(rd: _Reader, parts: list[Part], pusher: Pusher, area_tol: float) -> None:
    for i, p in enumerate(parts):
        a = geometry.overlap_area(p.polygon, pusher.polygon)
        if a > area_tol:
            raise rd.error(f"parts[{i}].polygon", f"part {p.name!r} overlaps the pusher (common "
                                                  f"area {_fmt(a)}); parts may touch, not overlap")
        for j in range(i):
            a = geometry.overlap_area(p.polygon, parts[j].polygon)
            if a > area_tol:
                raise rd.error(f"parts[{i}].polygon",
                               f"part {p.name!r} overlaps part {parts[j].name!r} (common area "
                               f"{_fmt(a)}); parts may touch, not overlap")


def _contacts(rd: _Reader, value, parts: list[Part], pusher: Pusher, contact_mu: float,
              tol: float) -> list[Contact]:
    if value == "auto":
        return _auto_contacts(rd, parts, pusher, contact_mu, tol)
    if not isinstance(value, list) or not value:
        raise rd.error("contacts", f"must be 'auto' or a non-empty list of contacts "
                                   f"{{part, other, point, normal, mu}}, got {_kind(value)}")
    index = {p.name: i for i, p in enumerate(parts)}
    polys = {**{i: p.polygon for i, p in enumerate(parts)}, PUSHER: pusher.polygon}
    out = []
    for k, raw in enumerate(value):
        key = f"contacts[{k}]"
        c = rd.mapping(raw, key, _CONTACT, required=_CONTACT[:4])
        part_name = rd.string(c["part"], f"{key}.part")
        if part_name not in index:
            raise rd.error(f"{key}.part", _unknown_part(part_name, index, allow_pusher=False))
        other_name = rd.string(c["other"], f"{key}.other")
        if other_name != "pusher" and other_name not in index:
            raise rd.error(f"{key}.other", _unknown_part(other_name, index, allow_pusher=True))
        i, j = index[part_name], index.get(other_name, PUSHER)
        if i == j:
            raise rd.error(f"{key}.other", f"a contact joins two different bodies; got "
                                           f"{part_name!r} twice")
        point = rd.vector(c["point"], f"{key}.point", 2)
        normal = rd.vector(c["normal"], f"{key}.normal", 2, "[nx, ny]")
        if not np.linalg.norm(normal) > 1e-12:
            raise rd.error(f"{key}.normal", "normal has zero length; give the direction "
                                            f"pointing into part {part_name!r}")
        mu = (_interval(rd, c["mu"], f"{key}.mu", positive=False) if "mu" in c
              else contact_mu)
        for body, label in ((i, f"part {part_name!r}"), (j, _body_label(other_name))):
            d = geometry.boundary_distance(polys[body], point)
            if d > tol:
                raise rd.error(f"{key}.point", f"point {_pt(point)} is not on the boundary of "
                                               f"{label} (distance {_fmt(d)} > tolerance "
                                               f"{_fmt(tol)})")
        # The normal must point into `part` (Section III): the part's material within a small
        # disk around the point lies on the normal's side (its centroid has n . (c - p) > 0).
        unit = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        step = 10.0 * tol
        local = Point(*point).buffer(step).intersection(Polygon(polys[i]))
        inward = (np.dot(np.asarray(local.centroid.coords[0]) - point, unit)
                  if not local.is_empty else 0.0)
        if inward < -0.05 * step:
            raise rd.error(f"{key}.normal", f"normal {_pt(normal)} points out of part "
                                            f"{part_name!r}; the normal points into 'part' "
                                            f"(flip its sign)")
        out.append(Contact(i, j, point, normal, **_mu_args(mu)))
    return out


def _auto_contacts(rd: _Reader, parts: list[Part], pusher: Pusher, mu: float,
                   tol: float) -> list[Contact]:
    bodies = [p.polygon for p in parts] + [pusher.polygon]
    n = len(parts)
    found, degenerate = geometry.find_contacts(bodies, tol)
    names = [p.name for p in parts] + ["pusher"]
    if degenerate:
        i, j, pt = degenerate[0]
        raise rd.error("contacts", f"{_body_label(names[i])} and {_body_label(names[j])} touch "
                                   f"corner to convex corner at {_pt(pt)}: no unique contact "
                                   "normal (Section III); list the contacts explicitly")
    touched = {c.body for c in found} | {c.other for c in found}
    for i in range(n):
        if i not in touched:
            raise rd.error("contacts", f"part {names[i]!r} is loose: 'auto' found no contact "
                                       f"within tolerance {_fmt(tol)}; move it against the "
                                       "pusher or another part, or raise contact_tolerance")
    return [Contact(c.body, PUSHER if c.other == n else c.other, c.point, c.normal,
                    **_mu_args(mu)) for c in found]


def _interval(rd: _Reader, value, key: str, *, positive: bool):
    """A number, or an interval ``[lo, hi]`` (0 < lo <= hi; friction: 0 <= lo <= hi) read as
    ``(nominal, (lo, hi))`` with the midpoint as nominal value (docs/derivations.md
    Section 5: labels hold for every value in the box)."""
    if not isinstance(value, (list, tuple)):
        return rd.number(value, key, positive=positive, nonneg=not positive)
    if len(value) != 2:
        raise rd.error(key, f"an interval is [lo, hi] (2 numbers), got {len(value)} items")
    lo = rd.number(value[0], f"{key}[0]", positive=positive, nonneg=not positive)
    hi = rd.number(value[1], f"{key}[1]", positive=positive, nonneg=not positive)
    if lo > hi:
        raise rd.error(key, f"interval [{_fmt(lo)}, {_fmt(hi)}] has lo > hi; write [lo, hi]")
    return (0.5 * (lo + hi), (lo, hi))


def _nominal(x):
    """The nominal value of a number or of an ``_interval`` pair."""
    return x[0] if isinstance(x, tuple) else x


def _mu_args(mu) -> dict:
    return {"mu": mu[0], "mu_range": mu[1]} if isinstance(mu, tuple) else {"mu": mu}


def _check_connected(rd: _Reader, parts: list[Part], contacts: list[Contact], key: str) -> None:
    n = len(parts)
    linked = {i: set() for i in range(-1, n)}
    for c in contacts:
        linked[c.part].add(c.other)
        linked[c.other].add(c.part)
    reached, todo = {PUSHER}, [PUSHER]
    while todo:
        for b in linked[todo.pop()] - reached:
            reached.add(b)
            todo.append(b)
    for i, p in enumerate(parts):
        if not linked[i]:
            raise rd.error(key, f"part {p.name!r} is loose: no contact touches it")
        if i not in reached:
            raise rd.error(key, f"part {p.name!r} is not joined to the pusher by any chain of "
                                "contacts; it could never be pushed")


def _unknown_part(name: str, index: Mapping, *, allow_pusher: bool) -> str:
    names = list(index) + (["pusher"] if allow_pusher else [])
    close = difflib.get_close_matches(name, names, n=1)
    hint = f"did you mean {close[0]!r}?" if close else f"known: {', '.join(names)}"
    return f"unknown part {name!r} ({hint})"


def _body_label(name: str) -> str:
    return "the pusher" if name == "pusher" else f"part {name!r}"


def _planning(rd: _Reader, value, assembly: Assembly) -> PlanningSpec:
    key = "planning"
    pl = rd.mapping(value, key, _PLANNING,
                    required=("workspace", "start", "goal", "goal_tolerance", "speed"))
    ws = rd.box(pl["workspace"], f"{key}.workspace")
    obstacles_raw = pl.get("obstacles") or []
    if not isinstance(obstacles_raw, list):
        raise rd.error(f"{key}.obstacles",
                       f"must be a list of polygons, got {_kind(obstacles_raw)}")
    obstacles = tuple(rd.polygon(o, f"{key}.obstacles[{k}]") for k, o in enumerate(obstacles_raw))
    for o in obstacles:
        o.setflags(write=False)
    start = rd.vector(pl["start"], f"{key}.start", 3, "[x, y, theta_degrees]")
    goal = rd.vector(pl["goal"], f"{key}.goal", 3, "[x, y, theta_degrees]")
    start[2], goal[2] = np.radians(start[2]), np.radians(goal[2])
    tol = rd.mapping(pl["goal_tolerance"], f"{key}.goal_tolerance", ("position", "angle"),
                     required=("position", "angle"))
    tol_pos = rd.number(tol["position"], f"{key}.goal_tolerance.position", positive=True)
    tol_ang = rd.number(tol["angle"], f"{key}.goal_tolerance.angle", positive=True)
    speed = rd.mapping(pl["speed"], f"{key}.speed", ("linear", "angular"),
                       required=("linear", "angular"))
    v = rd.number(speed["linear"], f"{key}.speed.linear", positive=True)
    w = rd.number(speed["angular"], f"{key}.speed.angular", positive=True)
    planner = rd.string(pl["planner"], f"{key}.planner").lower() if "planner" in pl else \
        "lattice"
    if planner not in PLANNERS:
        close = difflib.get_close_matches(planner, PLANNERS, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise rd.error(f"{key}.planner", f"unknown planner {pl['planner']!r} ({hint}choose one "
                                         f"of {', '.join(PLANNERS)})")
    time_limit = (rd.number(pl["time_limit"], f"{key}.time_limit", positive=True)
                  if "time_limit" in pl else 10.0)
    seed = pl.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise rd.error(f"{key}.seed", f"must be a whole number >= 0, got {_kind(seed)}")
    min_margin = (rd.number(pl["min_margin"], f"{key}.min_margin", positive=True)
                  if "min_margin" in pl else DEFAULT_MIN_MARGIN)
    require_unique = pl.get("require_unique", False)
    if not isinstance(require_unique, bool):
        raise rd.error(f"{key}.require_unique",
                       f"must be true or false, got {_kind(require_unique)}")
    steps = pl.get("steps")
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, int)
                              or not 1 <= steps <= limits.MAX_STEPS):
        raise rd.error(f"{key}.steps", f"must be a whole number from 1 to {limits.MAX_STEPS} "
                                       f"(limits.MAX_STEPS), got {_kind(steps)}")

    loops = rd.string(pl["loops"], f"{key}.loops").lower() if "loops" in pl else "allow"
    if loops not in LOOPS:
        raise rd.error(f"{key}.loops", f"must be one of {', '.join(LOOPS)}, got {pl['loops']!r}")

    bodies = [assembly.pusher.polygon, *(p.polygon for p in assembly.parts)]
    floor = box(*ws[0], *ws[1])
    for which, pose in (("start", start), ("goal", goal)):
        k = f"{key}.{which}"
        shape = geometry.footprint(bodies, pose)
        if not floor.covers(Point(pose[:2])):
            if floor.covers(shape):  # CAD-like polygons far from the assembly frame's origin
                far = float(shape.distance(Point(pose[:2])))
                raise rd.error(k, f"position {_pt(pose[:2])} (the assembly frame's origin) is "
                                  f"outside the workspace {_pt(ws[0])}-{_pt(ws[1])}, though "
                                  f"the pusher and parts are inside: the planner keeps the "
                                  f"origin in the workspace, and the polygons are {far:.6g} "
                                  f"from it; give the pusher and part polygons in a frame "
                                  f"whose origin is on or near the pusher")
            raise rd.error(k, f"position {_pt(pose[:2])} is outside the workspace "
                              f"{_pt(ws[0])}-{_pt(ws[1])}")
        if not floor.covers(shape):
            raise rd.error(k, "the pusher and parts at this pose stick out of the workspace; "
                              "move the pose inwards")
        hits = [m for m, o in enumerate(obstacles) if shape.intersects(Polygon(o))]
        if hits:
            raise rd.error(k, f"the pusher and parts at this pose hit {key}.obstacles[{hits[0]}]; "
                              "move the pose or the obstacle")
    for a in (ws, start, goal):
        a.setflags(write=False)
    return PlanningSpec(workspace=ws, obstacles=obstacles, start=start, goal=goal,
                        goal_tolerance_position=tol_pos,
                        goal_tolerance_angle=float(np.radians(tol_ang)), speed_linear=v,
                        speed_angular=float(np.radians(w)), planner=planner,
                        time_limit=time_limit, seed=int(seed), min_margin=float(min_margin),
                        require_unique=require_unique,
                        steps=None if steps is None else int(steps), loops=loops)


def _map(rd: _Reader, value) -> MapSpec:
    m = rd.mapping(value, "map", _MAP)
    region = rd.box(m["region"], "map.region") if m.get("region") is not None else None
    if region is not None:
        region.setflags(write=False)
    res = (rd.number(m["resolution"], "map.resolution", positive=True)
           if m.get("resolution") is not None else None)
    ell = (rd.number(m["length_scale"], "map.length_scale", positive=True)
           if m.get("length_scale") is not None else None)
    return MapSpec(region=region, resolution=res, length_scale=ell)



# --------------------------------------------------------------------------- limits


def _check_counts(rd: _Reader, top: Mapping) -> None:
    """Counts of parts, listed contacts and obstacles (limits.py), before reading any."""
    def count(value, key, limit, name, todo):
        if isinstance(value, list) and len(value) > limit:
            raise rd.error(key, f"has {len(value)} {name}, more than {limit} "
                                f"(limits.{todo[0]}); {todo[1]}")

    count(top.get("parts"), "parts", limits.MAX_PARTS, "parts",
          ("MAX_PARTS", "split the assembly"))
    count(top.get("contacts"), "contacts", limits.MAX_CONTACTS, "contacts",
          ("MAX_CONTACTS", "merge contacts along common edges"))
    pl = top.get("planning")
    if isinstance(pl, Mapping):
        count(pl.get("obstacles"), "planning.obstacles", limits.MAX_OBSTACLES, "obstacles",
              ("MAX_OBSTACLES", "merge neighbouring obstacles"))
    parts = top.get("parts") if isinstance(top.get("parts"), list) else []
    polys = [top.get("pusher", {})] + parts
    total = sum(len(p["polygon"]) for p in polys
                if isinstance(p, Mapping) and isinstance(p.get("polygon"), list))
    if total > limits.MAX_TOTAL_VERTICES:
        raise rd.error("parts", f"the pusher and parts have {total} vertices together, more "
                                f"than {limits.MAX_TOTAL_VERTICES} "
                                "(limits.MAX_TOTAL_VERTICES); simplify the polygons")


def _check_assembly_limits(rd: _Reader, top: Mapping, pusher_poly: np.ndarray,
                           parts: list[Part], size: float, tol: float, gravity: float) -> None:
    """Sizes and physical values against limits.py, relative to the assembly size (the
    diagonal of the bounding box of the pusher and parts)."""
    if not size >= limits.MIN_ASSEMBLY_SIZE:
        raise rd.error("parts", f"the assembly is {_fmt(size)} across, smaller than "
                                f"{limits.MIN_ASSEMBLY_SIZE:g} (limits.MIN_ASSEMBLY_SIZE); use "
                                "a smaller length unit")
    reach = limits.MAX_COORDINATE_RATIO * size
    for key, poly in (("pusher.polygon", pusher_poly),
                      *((f"parts[{i}].polygon", p.polygon) for i, p in enumerate(parts))):
        if np.abs(poly).max() > reach:
            raise rd.error(key, f"lies more than {limits.MAX_COORDINATE_RATIO:g} assembly sizes "
                                f"({_fmt(reach)}) from the origin (limits.MAX_COORDINATE_RATIO);"
                                " put the assembly frame's origin at the pusher")
    for i, p in enumerate(parts):
        side = float(np.ptp(p.polygon, axis=0).max())
        if side < limits.MIN_PART_FRACTION * size:
            raise rd.error(f"parts[{i}].polygon",
                           f"part {p.name!r} is {_fmt(side)} across, less than "
                           f"{limits.MIN_PART_FRACTION:g} of the assembly size {_fmt(size)} "
                           "(limits.MIN_PART_FRACTION); leave it out or merge it into a "
                           "neighbour")
    ratio = limits.LENGTH_RATIO
    if "contact_tolerance" in top:
        rd.within(tol, "contact_tolerance", size / ratio**2,
                  limits.MAX_CONTACT_TOLERANCE_FRACTION * size,
                  "limits.LENGTH_RATIO and MAX_CONTACT_TOLERANCE_FRACTION times the assembly "
                  "size", "leave it out for the default")
    if "gravity" in top:
        rd.within(gravity, "gravity", *limits.GRAVITY_RANGE, "limits.GRAVITY_RANGE",
                  "give gravity in the scenario's length unit per second squared")
    for i, p in enumerate(parts):
        for x in (p.mass, *(p.mass_range or ())):
            rd.within(x, f"parts[{i}].mass", *limits.MASS_RANGE, "limits.MASS_RANGE",
                      "use another mass unit")
        for x in (p.mu_support, *(p.mu_support_range or ())):
            rd.within(x, f"parts[{i}].mu_support", *limits.MU_SUPPORT_RANGE,
                      "limits.MU_SUPPORT_RANGE", "give a friction coefficient")
        if "support_radius" in top["parts"][i]:
            rd.within(p.support_radius, f"parts[{i}].support_radius", size / ratio,
                      size * ratio, "limits.LENGTH_RATIO times the assembly size",
                      "leave it out for the default")
    masses = np.array([p.mass for p in parts])
    if masses.max() > limits.MAX_MASS_RATIO * masses.min():
        i, j = int(masses.argmax()), int(masses.argmin())
        times = _fmt(masses[i] / masses[j])
        raise rd.error(f"parts[{i}].mass", f"part {parts[i].name!r} is {times} times heavier "
                                           f"than part {parts[j].name!r}, more than "
                                           f"{limits.MAX_MASS_RATIO:g} (limits.MAX_MASS_RATIO); "
                                           "leave out the lighter part")


def _check_contact_limits(rd: _Reader, top: Mapping, contacts: list[Contact]) -> None:
    listed = isinstance(top.get("contacts", "auto"), list)
    for k, c in enumerate(contacts):
        key = f"contacts[{k}].mu" if listed and "mu" in top["contacts"][k] else "contact_mu"
        for x in (c.mu, *(c.mu_range or ())):
            rd.within(x, key, 0.0, limits.MAX_CONTACT_MU, "limits.MAX_CONTACT_MU",
                      "give a friction coefficient")


def _check_planning_limits(rd: _Reader, spec: PlanningSpec | None, size: float) -> None:
    if spec is None:
        return
    key = "planning"
    ws = spec.workspace
    reach = limits.MAX_COORDINATE_RATIO * size
    side = float((ws[1] - ws[0]).max())
    if side > limits.MAX_WORKSPACE_RATIO * size:
        raise rd.error(f"{key}.workspace", f"is {_fmt(side)} wide, more than "
                                           f"{limits.MAX_WORKSPACE_RATIO:g} assembly sizes "
                                           f"({_fmt(limits.MAX_WORKSPACE_RATIO * size)}; "
                                           "limits.MAX_WORKSPACE_RATIO); plan in a smaller "
                                           "workspace or in stages")
    if np.abs(ws).max() > reach:
        raise rd.error(f"{key}.workspace", f"lies more than {_fmt(reach)} from the origin "
                                           "(limits.MAX_COORDINATE_RATIO assembly sizes); move "
                                           "the world origin into the workspace")
    for m, o in enumerate(spec.obstacles):
        if np.abs(o).max() > reach:
            raise rd.error(f"{key}.obstacles[{m}]", f"lies more than {_fmt(reach)} from the "
                                                    "origin (limits.MAX_COORDINATE_RATIO "
                                                    "assembly sizes); leave it out")
    diag = float(np.hypot(*(ws[1] - ws[0])))
    rd.within(spec.goal_tolerance_position, f"{key}.goal_tolerance.position",
              limits.MIN_GOAL_TOLERANCE_FRACTION * size, diag,
              "limits.MIN_GOAL_TOLERANCE_FRACTION times the assembly size to the workspace "
              "diagonal", "give a tolerance inside the workspace")
    rd.within(math.degrees(spec.goal_tolerance_angle), f"{key}.goal_tolerance.angle",
              *limits.GOAL_ANGLE_RANGE, "limits.GOAL_ANGLE_RANGE, degrees",
              "give the angle tolerance in degrees")
    lo, hi = limits.CROSSING_TIME_RANGE
    rd.within(spec.speed_linear, f"{key}.speed.linear", size / hi, size / lo,
              f"limits.CROSSING_TIME_RANGE: the assembly moves its own size in {lo:g} to "
              f"{hi:g} s", "give the speed in length units per second")
    lo, hi = limits.TURN_TIME_RANGE
    rd.within(math.degrees(spec.speed_angular), f"{key}.speed.angular", 360.0 / hi, 360.0 / lo,
              f"limits.TURN_TIME_RANGE: a full turn takes {lo:g} to {hi:g} s",
              "give the speed in degrees per second")
    rd.within(spec.time_limit, f"{key}.time_limit", *limits.TIME_LIMIT_RANGE,
              "limits.TIME_LIMIT_RANGE, seconds", "give a time limit in seconds")
    if spec.seed > limits.MAX_SEED:
        raise rd.error(f"{key}.seed", f"{spec.seed} is larger than {limits.MAX_SEED} "
                                      "(limits.MAX_SEED: OMPL takes seed + 1 as a 32-bit "
                                      "integer); choose a smaller seed")
    rd.within(spec.min_margin, f"{key}.min_margin", 0.0, limits.MAX_MARGIN, "limits.MAX_MARGIN",
              "margins are scale-free; useful ones are below 1")


def _check_map_limits(rd: _Reader, spec: MapSpec | None, size: float) -> None:
    if spec is None:
        return
    if spec.region is not None:
        problem = region_problem(spec.region, size)
        if problem:
            raise rd.error("map.region", problem)
    for name, value in (("resolution", spec.resolution), ("length_scale", spec.length_scale)):
        if value is not None:
            rd.within(value, f"map.{name}", size / limits.LENGTH_RATIO,
                      size * limits.LENGTH_RATIO, "limits.LENGTH_RATIO times the assembly size",
                      "leave it out for the default")


def region_problem(region, size: float) -> str | None:
    """Why a map region ``[[xmin, ymin], [xmax, ymax]]`` is outside the limits for an assembly
    of ``size`` (limits.MIN_REGION_FRACTION, MAX_COORDINATE_RATIO), or None."""
    r = np.asarray(region, dtype=float).reshape(2, 2)
    smallest = limits.MIN_REGION_FRACTION * size
    reach = limits.MAX_COORDINATE_RATIO * size
    side = float((r[1] - r[0]).min())
    if side < smallest:
        return (f"a side of {_fmt(side)} is less than {limits.MIN_REGION_FRACTION:g} of the "
                f"assembly size {_fmt(size)} (limits.MIN_REGION_FRACTION); map a larger region")
    if np.abs(r).max() > reach:
        return (f"reaches beyond {_fmt(reach)} ({limits.MAX_COORDINATE_RATIO:g} assembly sizes, "
                "limits.MAX_COORDINATE_RATIO); CORs that far act as translations: map a "
                "smaller region")
    return None
_SCHEMA = {(): tuple(k for k in _TOP if k != "sweep"), ("parts", 0): _PART,
           ("contacts", 0): _CONTACT, ("pusher",): ("polygon",), ("planning",): _PLANNING,
           ("planning", "goal_tolerance"): ("position", "angle"),
           ("planning", "speed"): ("linear", "angular"), ("map",): _MAP,
           ("units",): ("length", "mass", "time")}
"""The keys each mapping of a scenario may have, by key path (list indices as 0): a swept
key path may name a key the file leaves out (it then takes the value given)."""
_KEY_STEP = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def parse_key_path(text: str) -> tuple | None:
    """``'parts[1].mass'`` -> ``('parts', 1, 'mass')``; None when ``text`` is not a key path
    (names joined by dots, each optionally followed by ``[index]`` list indices).

    >>> parse_key_path("planning.obstacles[0][2]")
    ('planning', 'obstacles', 0, 2)
    """
    steps: list = []
    for piece in text.split("."):
        m = _KEY_STEP.fullmatch(piece)
        if not m:
            return None
        steps.append(m.group(1))
        steps.extend(int(i) for i in re.findall(r"\d+", m.group(2)))
    return tuple(steps)


def format_key_path(path) -> str:
    """The inverse of :func:`parse_key_path`."""
    out = ""
    for step in path:
        out += f"[{step}]" if isinstance(step, int) else (f".{step}" if out else step)
    return out


def _resolve_key_path(rd: _Reader, path: tuple, top: Mapping, key: str) -> None:
    """Check that ``path`` names a value of the scenario ``top`` that can be replaced: every
    step but the last exists, and the last exists or is a key the schema allows there."""
    node, where = top, ()
    for n, step in enumerate(path):
        last = n == len(path) - 1
        here = format_key_path(path[:n + 1])
        if isinstance(step, int):
            if not isinstance(node, list):
                raise rd.error(key, f"{format_key_path(where)} is {_kind(node)}, not a list, "
                                    f"so {here!r} names nothing")
            if step >= len(node):
                raise rd.error(key, f"{format_key_path(where)} has {len(node)} items "
                                    f"(indices 0..{len(node) - 1}): no {here!r}")
            node, where = node[step], where + (step,)
            continue
        if not isinstance(node, Mapping):
            raise rd.error(key, f"{format_key_path(where)} is {_kind(node)}, not a mapping, "
                                f"so {here!r} names nothing")
        allowed = _SCHEMA.get(tuple(0 if isinstance(s, int) else s for s in where), ())
        if step == "sweep" and not where:
            raise rd.error(key, "a sweep cannot vary its own 'sweep' section")
        if step not in node and step not in allowed:
            close = difflib.get_close_matches(step, list(node) or list(allowed), n=1,
                                              cutoff=0.6)
            hint = f" (did you mean {format_key_path(where + (close[0],))!r}?)" if close else ""
            raise rd.error(key, f"unknown key path {here!r}{hint}")
        if step not in node:
            if not last:
                raise rd.error(key, f"the scenario has no {here!r} to vary inside; add it to "
                                    "the scenario first")
            return
        node, where = node[step], where + (step,)


def _range_values(rd: _Reader, value, key: str) -> tuple:
    """``[start, stop, count]``: count evenly spaced numbers from start to stop (whole numbers
    when start, stop and the step are whole, e.g. seeds). Spaced in decimal arithmetic on the
    numbers as written, so ``[0.05, 0.2, 4]`` gives 0.05, 0.1, 0.15, 0.2 (the doubles a person
    would type), not ``numpy.linspace``'s 0.15000000000000002."""
    if not isinstance(value, list) or len(value) != 3:
        raise rd.error(key, f"must be [start, stop, count], got {_kind(value)}")
    start = rd.number(value[0], f"{key}[0]")
    stop = rd.number(value[1], f"{key}[1]")
    count = value[2]
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise rd.error(f"{key}[2]", f"the count must be a whole number >= 1, got {_kind(count)}")
    if count > MAX_SWEEP_VARIANTS:
        raise rd.error(f"{key}[2]", f"at most {MAX_SWEEP_VARIANTS} values, got {count}")
    d0, d1 = Decimal(repr(float(start))), Decimal(repr(float(stop)))
    values = [float(d0 if count == 1 else d0 + (d1 - d0) * k / (count - 1))
              for k in range(count)]
    whole = all(isinstance(v, int) and not isinstance(v, bool) for v in value[:2])
    if whole and (count == 1 or (stop - start) % (count - 1) == 0):
        values = [int(round(v)) for v in values]
    return tuple(values)


def _sweep(rd: _Reader, value, top: Mapping) -> SweepSpec:
    key = "sweep"
    sw = rd.mapping(value, key, _SWEEP, required=("vary",))
    vary_raw = sw["vary"]
    if not isinstance(vary_raw, list) or not vary_raw:
        raise rd.error(f"{key}.vary", "must be a non-empty list of {key: PATH, values: [...]} "
                                      f"or {{key: PATH, range: [start, stop, count]}}, got "
                                      f"{_kind(vary_raw)}")
    vary: list[SweepVary] = []
    for i, raw in enumerate(vary_raw):
        k = f"{key}.vary[{i}]"
        v = rd.mapping(raw, k, _VARY, required=("key",))
        text = rd.string(v["key"], f"{k}.key").strip()
        path = parse_key_path(text)
        if path is None:
            raise rd.error(f"{k}.key", f"{text!r} is not a key path; write names joined by dots "
                                       "with list indices in brackets, e.g. parts[1].mass")
        _resolve_key_path(rd, path, top, f"{k}.key")
        for j, other in enumerate(vary):
            n = min(len(path), len(other.path))
            if path[:n] == other.path[:n]:
                raise rd.error(f"{k}.key", f"{text!r} overlaps {other.key!r} ({key}.vary[{j}]."
                                           "key); vary each value once")
        if ("values" in v) == ("range" in v):
            raise rd.error(k, "give exactly one of 'values: [...]' and 'range: [start, stop, "
                              "count]'")
        if "values" in v:
            values = v["values"]
            if not isinstance(values, list) or not values:
                raise rd.error(f"{k}.values", f"must be a non-empty list, got {_kind(values)}")
            values = tuple(values)
        else:
            values = _range_values(rd, v["range"], f"{k}.range")
        vary.append(SweepVary(key=format_key_path(path), path=path, values=values))
    n = math.prod(len(v.values) for v in vary)
    if n > MAX_SWEEP_VARIANTS:
        raise rd.error(f"{key}.vary", f"the product has {n} variants (at most "
                                      f"{MAX_SWEEP_VARIANTS}); vary fewer values")

    planning = top.get("planning") is not None
    if "metrics" in sw:
        m = sw["metrics"]
        if not isinstance(m, list) or not m:
            raise rd.error(f"{key}.metrics", f"must be a non-empty list of metric names "
                                             f"({', '.join(SWEEP_METRICS)}), got {_kind(m)}")
        metrics = []
        for j, name in enumerate(m):
            mk = f"{key}.metrics[{j}]"
            name = rd.string(name, mk)
            if name not in SWEEP_METRICS:
                close = difflib.get_close_matches(name, SWEEP_METRICS, n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                raise rd.error(mk, f"unknown metric {name!r} ({hint}choose from "
                                   f"{', '.join(SWEEP_METRICS)})")
            if name in metrics:
                raise rd.error(mk, f"metric {name!r} is listed twice")
            if name == "plan_duration" and not planning:
                raise rd.error(mk, "plan_duration needs a planning: section in the scenario")
            metrics.append(name)
    else:
        metrics = [x for x in SWEEP_METRICS if planning or x != "plan_duration"]
    choices = [x for x in SWEEP_OBJECTIVES
               if x in metrics or x == "min_margin"
               or (x.startswith("turning_radius_") and "turning_radius" in metrics)]
    if "objective" in sw:
        objective = rd.string(sw["objective"], f"{key}.objective")
        if objective not in choices:
            close = difflib.get_close_matches(objective, choices, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise rd.error(f"{key}.objective", f"cannot rank by {objective!r} ({hint}choose "
                                               f"from {', '.join(choices)}: the listed metrics)")
    else:
        objective = "sphere_coverage" if "sphere_coverage" in metrics else metrics[0]
    steps = sw.get("plan_steps", DEFAULT_PLAN_STEPS)
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise rd.error(f"{key}.plan_steps", f"must be a whole number >= 1, got {_kind(steps)}")
    return SweepSpec(vary=tuple(vary), metrics=tuple(metrics), objective=objective,
                     plan_steps=int(steps))


__all__ = ["METRES_PER_UNIT", "PLANNERS", "MapSpec", "PlanningSpec", "Scenario", "SweepSpec",
           "SweepVary", "format_key_path", "load_scenario", "parse_key_path", "scenario_from_dict"]
