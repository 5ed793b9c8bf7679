"""Documented limits on every input (docs/limits.md gives the reasons and what to do).

Each limit is enforced where the input is read (:mod:`stable_transport.scenario` for files,
:mod:`stable_transport.cli` for arguments, :mod:`stable_transport.cache` for cache entries);
a violation is one line naming the file and key (or the argument), the limit and what to do,
exit status 2. Lengths are relative to the *assembly size*: the diagonal of the bounding box of
the pusher and the parts (as in :mod:`stable_transport.scenario`), so the limits hold in any unit.
"""

from __future__ import annotations

# --- files ------------------------------------------------------------------------------------

MAX_SCENARIO_BYTES = 1_000_000
"""Largest scenario file (bytes). A 1 MB file parses in ~0.5 s (libyaml); the shipped
scenarios are below 5 kB."""

MAX_YAML_DEPTH = 32
"""Deepest nesting of YAML mappings and lists, aliases expanded (a scenario needs 5)."""

MAX_YAML_NODES = 1_000_000
"""Most YAML nodes (scalars, lists, mappings) of a scenario with its aliases expanded: every
value, however it is built from anchors, is at most this large. A 1 MB file without aliases
has at most ~500,000 nodes, so only an alias bomb reaches it."""

MAX_FACET_MEMORY = 2 * 2**30
"""Address space (bytes) the facet engine's worker process may use (``RLIMIT_AS``, set on it
from outside right after it starts). Normaliz's double description grew ~400 MB/s on a row of
100 blocks until its 60 s time limit; at this limit it fails, and the cone is labelled by
linear programs as after a timeout (docs/limits.md, "What the limits cost")."""

MAX_CACHE_BYTES = 512 * 2**20
"""Largest cache entry read (bytes); a bigger file in the cache is skipped, never loaded."""

# --- geometry ---------------------------------------------------------------------------------

MAX_PARTS = 100
"""Most parts in one assembly."""

MAX_POLYGON_VERTICES = 1_000
"""Most vertices of one polygon (a part, the pusher or an obstacle)."""

MAX_TOTAL_VERTICES = 5_000
"""Most vertices of the pusher and all parts together."""

MAX_OBSTACLES = 1_000
"""Most obstacles of a planning section."""

MAX_CONTACTS = 2_000
"""Most listed contacts."""

MAX_ABS_COORDINATE = 1e12
"""Largest absolute value of a coordinate, length or tolerance (any unit)."""

MIN_ASSEMBLY_SIZE = 1e-9
"""Smallest assembly size (any unit): below it the geometry tolerances underflow."""

MAX_COORDINATE_RATIO = 1e8
"""Every coordinate (parts, pusher, contacts, map region, workspace, obstacles, poses) lies
within this many assembly sizes of the origin of the assembly frame (labels are computed about
local origins and each part's CM, and are checked unchanged up to 1e8 sizes away:
tests/test_exactness_frames.py)."""

MIN_PART_FRACTION = 1e-3
"""The larger side of every part's bounding box is at least this fraction of the assembly size
(smaller parts fall under the overlap tolerance)."""

LENGTH_RATIO = 1e6
"""Other lengths (support radius, contact tolerance, map resolution, sphere length scale) lie
within [size / LENGTH_RATIO, size * LENGTH_RATIO] (the contact tolerance within
[size / LENGTH_RATIO**2, MAX_CONTACT_TOLERANCE_FRACTION * size])."""

MAX_CONTACT_TOLERANCE_FRACTION = 0.1
"""``contact_tolerance`` is at most this fraction of the assembly size."""

MAX_WORKSPACE_RATIO = 1e3
"""The workspace's larger side is at most this many assembly sizes."""

MIN_REGION_FRACTION = 1e-6
"""Each side of a map region is at least this fraction of the assembly size (a 1e-12 box
made the figure take forever)."""

# --- physical values --------------------------------------------------------------------------

MAX_MASS_RATIO = 1e6
"""Largest ratio between the masses of two parts."""

MASS_RANGE = (1e-12, 1e12)
"""Smallest and largest part mass (any unit)."""

GRAVITY_RANGE = (1e-6, 1e12)
"""Smallest and largest gravity (any unit; labels do not depend on it)."""

MU_SUPPORT_RANGE = (1e-6, 1e3)
"""Smallest and largest support friction coefficient."""

MAX_CONTACT_MU = 1e3
"""Largest pushing friction coefficient (above ~10 friction acts as a weld anyway)."""

CROSSING_TIME_RANGE = (1e-3, 1e3)
"""Seconds the assembly takes to move its own size at ``planning.speed.linear``."""

TURN_TIME_RANGE = (1e-3, 1e4)
"""Seconds a full turn takes at ``planning.speed.angular``."""

MAX_MARGIN = 10.0
"""Largest ``planning.min_margin`` (margins are scale-free; useful ones are below 1)."""

MIN_GOAL_TOLERANCE_FRACTION = 1e-6
"""``planning.goal_tolerance.position`` is at least this fraction of the assembly size and at
most the workspace diagonal."""

GOAL_ANGLE_RANGE = (1e-6, 180.0)
"""Smallest and largest ``planning.goal_tolerance.angle`` (degrees)."""

# --- planning ---------------------------------------------------------------------------------

TIME_LIMIT_RANGE = (0.01, 3600.0)
"""Planning time limit, seconds (``--time-limit`` and ``planning.time_limit``)."""

MAX_STEPS = 10**10
"""Largest planning step budget (``plan --steps``, ``planning.steps``): about a day of search."""

MAX_SEED = 2**31 - 2
"""Largest random seed: OMPL takes ``seed + 1`` as a positive signed 32-bit integer."""

__all__ = [name for name in dir() if name.isupper()]
