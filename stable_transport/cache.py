"""On-disk caches of derived data (I/O layer; mechanics stays pure).

The directory is ``$STABLE_TRANSPORT_CACHE`` or ``~/.cache/stable-transport``. Entries are keyed
by the assembly's content (:func:`stable_transport.control_set.assembly_key`) and a format
version; a broken or stale file is rebuilt, and a cache that cannot be written is skipped.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .cone import WrenchCone, wrench_cone
from .control_set import assembly_key
from .model import Assembly

CONE_VERSION = "cone1"
_CONE_FIELDS = ("T", "G", "U", "N", "A")


def cache_dir() -> Path:
    env = os.environ.get("STABLE_TRANSPORT_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "stable-transport"


def cached_wrench_cone(assembly: Assembly) -> WrenchCone:
    """The assembly's wrench cone with facets, from disk when an earlier run computed it (the
    double description of an 8-part assembly takes up to a minute; reading it, milliseconds).
    The cone is also put in the assembly's in-memory cache, where the classifier finds it."""
    key = ("wrench_cone", True)
    if key in assembly._cache:
        return assembly._cache[key]
    f = cache_dir() / f"{CONE_VERSION}-{assembly_key(assembly)[:40]}.npz"
    if f.exists():
        try:
            with np.load(f, allow_pickle=False) as z:
                cone = WrenchCone(**{k: z[k] for k in _CONE_FIELDS},
                                  n_parts=assembly.n_parts)
            assembly._cache[key] = cone
            return cone
        except (OSError, ValueError, KeyError, TypeError):
            pass  # rebuild below
    cone = wrench_cone(assembly)
    if cone.A is not None:  # a timed-out double description is not worth keeping
        try:
            f.parent.mkdir(parents=True, exist_ok=True)
            tmp = f.with_suffix(".tmp.npz")
            np.savez(tmp, **{k: getattr(cone, k) for k in _CONE_FIELDS})
            os.replace(tmp, f)
        except OSError:
            pass
    return cone
